// apes::data::Batch: the matrices one stage-1 update needs, assembled from a batch of whole
// episodes. One row per time step: episode b's step t is row b * max_length + t; steps past an
// episode's end are padding (zeros, valid = 0) and are excluded from every loss through the
// validity mask (ad::masked_mean).
//
// Each module reads the input of its information gating function: register every IGF once with
// add_input<G>() (the raw values, igf::Input<G, E>::write; an attentive IGF shares its base's
// matrix and applies its mask itself), then assemble() writes all of them, the validity mask and
// the pre-squash behavioural-cloning targets u = atanh(clip(a_expert)) (policy/action_map.hpp).
// After the first assembly of a given batch size nothing allocates.
//
// Stage 2 needs the state after an episode's last step too (Retrace bootstraps from V(x_L) at a
// time-limit end): constructed with `with_final = true`, each episode gets max_length + 1 rows,
// row b * (max_length + 1) + t for t = 0 .. L, where row L holds x_L's inputs with valid = 0 and
// state_valid = 1 (state_valid marks every row that holds a real x_t, t <= L).
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "apes/core/error.hpp"
#include "apes/core/types.hpp"
#include "apes/data/episode.hpp"
#include "apes/data/replay.hpp"
#include "apes/igf/inputs.hpp"
#include "apes/policy/action_map.hpp"

namespace apes::data {

template <Environment E>
class Batch {
 public:
  using Observation = typename E::Observation;
  using Action = typename E::Action;
  using Task = std::array<Real, task_dim_v<E>>;
  using Writer = void (*)(std::size_t, std::span<const Observation>, std::span<const Action>,
                          const Task&, std::span<Real>);

  /// max_length: the longest episode (the horizon); clip: |a| clip of the targets.
  explicit Batch(std::size_t max_length, double target_clip = 0.999, bool with_final = false)
      : max_length_(max_length), clip_(target_clip), with_final_(with_final) {
    check(max_length > 0, "Batch needs a positive maximum episode length");
    check(target_clip > 0 && target_clip < 1, "Batch: the target clip must lie in (0, 1)");
  }

  /// Registers IGF G's input (an attentive IGF registers its base). Idempotent.
  template <igf::HasInput G>
  void add_input() {
    using B = igf::base_t<G>;
    const std::string key = igf::name<B>();
    for (const auto& in : inputs_)
      if (in.name == key) return;
    inputs_.push_back(
        {key, static_cast<Index>(igf::input_size_v<B, E>), &igf::Input<B, E>::write, MatrixR()});
  }

  /// Writes every registered input, the mask and the targets for `episodes` of `replay`.
  void assemble(const EpisodeReplay<E>& replay, std::span<const std::size_t> episodes) {
    const std::size_t stride = this->stride();
    const Index rows = static_cast<Index>(episodes.size() * stride);
    constexpr Index d = static_cast<Index>(E::action_dim);
    valid_.setZero(rows, 1);
    if (with_final_) state_valid_.setZero(rows, 1);
    targets_.setZero(rows, d);
    for (auto& in : inputs_) in.values.setZero(rows, in.size);
    steps_ = 0;
    for (std::size_t b = 0; b < episodes.size(); ++b) {
      const Episode<E>& ep = replay[episodes[b]];
      if (ep.length() > max_length_)
        throw Error("an episode of " + std::to_string(ep.length()) +
                        " steps is longer than the batch's maximum " + std::to_string(max_length_),
                    "data::Batch");
      const std::span<const Observation> obs(ep.observations);
      const std::span<const Action> act(ep.actions);
      const std::size_t last = with_final_ ? ep.length() : ep.length() - 1;
      for (std::size_t t = 0; t <= last; ++t) {
        const Index row = static_cast<Index>(b * stride + t);
        if (with_final_) state_valid_(row, 0) = 1;
        if (t < ep.length()) {
          valid_(row, 0) = 1;
          ActionMap<E>::target(ep.targets[t], clip_, std::span<Real>(targets_.row(row).data(), d));
        }
        for (auto& in : inputs_)
          in.write(t, obs, act, ep.task,
                   std::span<Real>(in.values.row(row).data(), static_cast<std::size_t>(in.size)));
      }
      steps_ += ep.length();
    }
  }

  /// The raw input of IGF G (n x input size); G (or its base) must have been registered.
  template <igf::HasInput G>
  const MatrixR& input() const {
    const std::string key = igf::name<igf::base_t<G>>();
    for (const auto& in : inputs_)
      if (in.name == key) return in.values;
    throw Error("the batch has no input for IGF " + key + " (register it with add_input)",
                "data::Batch");
  }
  /// 1 for real steps, 0 for padding (n x 1).
  const MatrixR& valid() const { return valid_; }
  /// With with_final: 1 for every row holding a real x_t (t <= L), 0 on padding (n x 1).
  const MatrixR& state_valid() const {
    check(with_final_, "data::Batch::state_valid needs a batch built with with_final");
    return state_valid_;
  }
  /// Rows per episode: max_length, plus one with with_final.
  std::size_t stride() const { return max_length_ + (with_final_ ? 1 : 0); }
  /// Pre-squash expert targets u (n x action_dim).
  const MatrixR& targets() const { return targets_; }
  Index rows() const { return valid_.rows(); }
  /// Real (unpadded) steps in the last assembly.
  std::size_t steps() const { return steps_; }
  std::size_t max_length() const { return max_length_; }

 private:
  struct InputBuffer {
    std::string name;
    Index size;
    Writer write;
    MatrixR values;
  };
  std::size_t max_length_;
  double clip_;
  bool with_final_;
  std::vector<InputBuffer> inputs_;
  MatrixR valid_, state_valid_, targets_;
  std::size_t steps_ = 0;
};

}  // namespace apes::data
