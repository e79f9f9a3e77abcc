// apes::VectorEnv<E>: a batch of environments of one type stepped together (data collection).
//
// Environment i draws from its own stream Rng(seed, i), so a batch is reproducible from one
// seed and its members are independent. Episodes are whole: an environment that finished stays
// finished (step skips it) until it is reset, so a collector can gather B complete episodes and
// then reset the batch. Storage is allocated once, in the constructor; stepping allocates
// nothing. Observations and actions can be exchanged as arrays or as rows of a row-major matrix
// (rows = environments), the layout batched networks use.
#pragma once

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/env/concepts.hpp"

namespace apes {

template <Environment E>
requires std::copy_constructible<E>
class VectorEnv {
 public:
  using Env = E;
  using Observation = typename E::Observation;
  using Action = typename E::Action;
  using Step = StepResult<E::obs_dim>;

  /// n copies of `prototype` (its task and configuration), environment i with Rng(seed, i).
  VectorEnv(std::size_t n, std::uint64_t seed, const E& prototype)
      : envs_(n, prototype), obs_(n), last_(n), returns_(n, 0.0), lengths_(n, 0), done_(n, 1) {
    check(n > 0, "VectorEnv needs at least one environment");
    rngs_.reserve(n);
    for (std::size_t i = 0; i < n; ++i) rngs_.emplace_back(seed, i);
  }
  VectorEnv(std::size_t n, std::uint64_t seed) requires std::default_initializable<E>
      : VectorEnv(n, seed, E{}) {}

  std::size_t size() const { return envs_.size(); }
  E& env(std::size_t i) { return envs_[i]; }
  const E& env(std::size_t i) const { return envs_[i]; }
  /// Environment i's random stream (use it for that environment's policy draws too).
  Rng& rng(std::size_t i) { return rngs_[i]; }

  /// Resets every environment.
  void reset() {
    for (std::size_t i = 0; i < size(); ++i) reset(i);
  }
  /// Resets environment i.
  void reset(std::size_t i) {
    obs_[i] = envs_[i].reset(rngs_[i]);
    last_[i] = Step{obs_[i], 0, false, false};
    returns_[i] = 0;
    lengths_[i] = 0;
    done_[i] = 0;
  }

  /// Steps every environment that is not done with actions[i]; returns how many were stepped.
  std::size_t step(std::span<const Action> actions) {
    if (actions.size() != size())
      throw Error(std::string("VectorEnv::step needs one action per environment (") +
                      std::to_string(size()) + "), got " + std::to_string(actions.size()),
                  "VectorEnv::step");
    std::size_t stepped = 0;
    for (std::size_t i = 0; i < size(); ++i) {
      if (done_[i]) continue;
      step_one(i, actions[i]);
      ++stepped;
    }
    return stepped;
  }

  /// The same, with actions as rows of a matrix (rows = environments, cols = action_dim).
  std::size_t step(const Eigen::Ref<const MatrixR>& actions) {
    if (actions.rows() != static_cast<Index>(size()) ||
        actions.cols() != static_cast<Index>(E::action_dim))
      throw Error(std::string("VectorEnv::step needs a ") + std::to_string(size()) + " x " +
                      std::to_string(E::action_dim) + " action matrix",
                  "VectorEnv::step");
    std::size_t stepped = 0;
    for (std::size_t i = 0; i < size(); ++i) {
      if (done_[i]) continue;
      Action a{};
      for (std::size_t j = 0; j < E::action_dim; ++j) a[j] = actions(static_cast<Index>(i), j);
      step_one(i, a);
      ++stepped;
    }
    return stepped;
  }

  /// The expert's action for every environment, drawn from each one's own stream.
  void expert_actions(std::span<Action> out) requires ExpertEnvironment<E> {
    check(out.size() == size(), "VectorEnv::expert_actions needs one slot per environment");
    for (std::size_t i = 0; i < size(); ++i) out[i] = envs_[i].expert_action(rngs_[i]);
  }

  /// Current observations as rows of `out` (size() x obs_dim).
  void write_observations(Eigen::Ref<MatrixR> out) const {
    if (out.rows() != static_cast<Index>(size()) || out.cols() != static_cast<Index>(E::obs_dim))
      throw Error(std::string("VectorEnv::write_observations needs a ") + std::to_string(size()) +
                      " x " + std::to_string(E::obs_dim) + " matrix",
                  "VectorEnv::write_observations");
    for (std::size_t i = 0; i < size(); ++i)
      for (std::size_t j = 0; j < E::obs_dim; ++j) out(static_cast<Index>(i), j) = obs_[i][j];
  }

  const Observation& observation(std::size_t i) const { return obs_[i]; }
  /// The last step of environment i (after a reset: its first observation, reward 0).
  const Step& last(std::size_t i) const { return last_[i]; }
  bool done(std::size_t i) const { return done_[i] != 0; }
  bool all_done() const {
    for (auto d : done_)
      if (!d) return false;
    return true;
  }
  /// Return and length of environment i's current (or just finished) episode.
  double episode_return(std::size_t i) const { return returns_[i]; }
  std::size_t episode_length(std::size_t i) const { return lengths_[i]; }

 private:
  void step_one(std::size_t i, const Action& a) {
    last_[i] = envs_[i].step(a);
    obs_[i] = last_[i].observation;
    returns_[i] += static_cast<double>(last_[i].reward);
    ++lengths_[i];
    if (last_[i].done() || lengths_[i] >= static_cast<std::size_t>(envs_[i].horizon()))
      done_[i] = 1;
  }

  std::vector<E> envs_;
  std::vector<Rng> rngs_;
  std::vector<Observation> obs_;
  std::vector<Step> last_;
  std::vector<double> returns_;
  std::vector<std::size_t> lengths_;
  std::vector<unsigned char> done_;  // 1 until the first reset
};

}  // namespace apes
