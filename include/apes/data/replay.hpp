// apes::data::EpisodeReplay: a replay of whole episodes (appendix D: "we sample batch size number
// of entire episodes of experience during training"). A ring of fixed capacity: once full, a new
// episode replaces the oldest. Batches are drawn uniformly with replacement.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/data/episode.hpp"

namespace apes::data {

template <Environment E>
class EpisodeReplay {
 public:
  explicit EpisodeReplay(std::size_t capacity) : capacity_(capacity) {
    check(capacity > 0, "EpisodeReplay needs a positive capacity");
    episodes_.reserve(capacity);
  }

  std::size_t size() const { return episodes_.size(); }
  std::size_t capacity() const { return capacity_; }
  bool empty() const { return episodes_.empty(); }
  /// Episodes added so far (including those replaced).
  std::size_t added() const { return added_; }

  /// Adds an episode (it must have one target per action and one more observation).
  void add(Episode<E> episode) {
    if (episode.observations.size() != episode.actions.size() + 1 ||
        episode.targets.size() != episode.actions.size() || episode.actions.empty())
      throw Error("an episode needs T >= 1 actions, T targets and T + 1 observations",
                  "EpisodeReplay::add");
    if ((!episode.rewards.empty() && episode.rewards.size() != episode.actions.size()) ||
        (!episode.log_mu.empty() && episode.log_mu.size() != episode.actions.size()))
      throw Error("an episode's rewards and behaviour densities need one entry per action",
                  "EpisodeReplay::add");
    if (episodes_.size() < capacity_) {
      episodes_.push_back(std::move(episode));
    } else {
      episodes_[next_] = std::move(episode);
      next_ = (next_ + 1) % capacity_;
    }
    ++added_;
  }

  const Episode<E>& operator[](std::size_t i) const { return episodes_[i]; }
  /// The slot the next add() replaces once the replay is full (0 until then).
  std::size_t next_slot() const { return next_; }

  /// Puts back a saved replay (checkpoints): its episodes in slot order (operator[] 0, 1, ...),
  /// its next_slot() and added(). Sampling then draws exactly what the saved replay would have.
  void restore(std::vector<Episode<E>> episodes, std::size_t next, std::size_t added) {
    const bool full = episodes.size() == capacity_;
    if (episodes.size() > capacity_ || added < episodes.size() ||
        (full ? next >= capacity_ : next != 0))
      throw Error("a saved replay does not fit this replay (capacity " + std::to_string(capacity_) +
                      ", saved " + std::to_string(episodes.size()) + " episodes)",
                  "EpisodeReplay::restore");
    episodes_ = std::move(episodes);
    episodes_.reserve(capacity_);
    next_ = next;
    added_ = added;
  }

  /// Fills `out` with episode indices drawn uniformly with replacement.
  void sample(std::span<std::size_t> out, Rng& rng) const {
    if (episodes_.empty()) throw Error("cannot sample from an empty replay", "EpisodeReplay");
    for (auto& i : out) i = static_cast<std::size_t>(rng.below(episodes_.size()));
  }

 private:
  std::size_t capacity_;
  std::size_t next_ = 0;
  std::size_t added_ = 0;
  std::vector<Episode<E>> episodes_;
};

}  // namespace apes::data
