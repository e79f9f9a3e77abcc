// Bounds on what a config may ask to allocate (issue 33, section 3; docs/robustness.md): each key
// is in range on its own (the fields() of algo/stage1_config.hpp and algo/stage2_config.hpp), but
// a config may still ask for a million layers, or widths whose parameters need tens of GB. network_size_problem checks a
// network's layers, its parameters and the activations of one update against the limits below,
// before anything is allocated, and names the key.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace apes::io {

/// Hidden layers per network (the paper's networks have 2).
inline constexpr std::int64_t kMaxLayers = 16;
/// Parameters per network: 2^26 (the paper's 512-wide networks have about 1.3 million; at this
/// limit a network's weights, Adam moments and gradients take about 1 GB as floats).
inline constexpr std::int64_t kMaxNetworkParameters = std::int64_t{1} << 26;
/// Activations of one update of one network, rows x the sum of its widths: 2^27 (the paper's
/// stage 2: 128 episodes x 60 steps x 1,024 = 7.9 million).
inline constexpr std::int64_t kMaxUpdateActivations = std::int64_t{1} << 27;
/// The bounds the estimates use: steps per episode (every task's horizon is at most 65) and a
/// network's input and output sizes (at most a few hundred here).
inline constexpr std::int64_t kMaxEpisodeSteps = 100;
inline constexpr std::int64_t kMaxNetworkInputs = 1024;

/// What is wrong with the network of hidden widths `widths` (config key `key`) trained on batches
/// of `batch_episodes` whole episodes, if anything. Widths must already be in their ranges.
inline std::optional<std::string> network_size_problem(std::string_view key,
                                                       const std::vector<std::int64_t>& widths,
                                                       std::int64_t batch_episodes) {
  const std::string k = "\"" + std::string(key) + "\"";
  if (static_cast<std::int64_t>(widths.size()) > kMaxLayers)
    return k + " has " + std::to_string(widths.size()) + " layers, but may have at most " +
           std::to_string(kMaxLayers);
  // Widths are at most 65,536 and layers at most 16: these sums stay far inside int64.
  std::int64_t params = 0, width_sum = 0, in = kMaxNetworkInputs;
  for (const std::int64_t w : widths) {
    params += (in + 1) * w;
    width_sum += w;
    in = w;
  }
  params += (in + 1) * kMaxNetworkInputs;
  if (params > kMaxNetworkParameters)
    return k + " asks for about " + std::to_string(params) +
           " parameters in one network, more than the limit of " +
           std::to_string(kMaxNetworkParameters) + " (docs/robustness.md, \"Sizes\")";
  const std::int64_t activations = batch_episodes * kMaxEpisodeSteps * width_sum;
  if (activations > kMaxUpdateActivations)
    return k + " with \"batch_episodes\" " + std::to_string(batch_episodes) + " asks for about " +
           std::to_string(activations) + " activations in one update, more than the limit of " +
           std::to_string(kMaxUpdateActivations) + " (docs/robustness.md, \"Sizes\")";
  return std::nullopt;
}

}  // namespace apes::io
