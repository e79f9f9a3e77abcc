// Each stage-1 prior, and stage 1's cloned policy, acting alone on a CorridorMaze transfer task:
// the behaviour stage 2 starts its exploration from. A latent-level prior (apes, apes-h20,
// apes-h10, apes-h1, apes-s) picks z and the shared stage-1 pi^L acts; an action-level prior
// (apes-h1-kl-a: its own two levels; apes-h1-flat: one tanh-Gaussian) acts by itself.
//
//   build/examples/prior_as_policy BC_DIR TASK [EPISODES [SEED]]   (defaults: 200 episodes, seed 0)
//
// BC_DIR is a finished `apes bc --env corridor` run; TASK is sparse-2 or semi-sparse-4. For each
// module it prints the mean return and success rate over EPISODES episodes with sampled actions
// (as stage 2 collects) and with the deterministic mode (argmax z, the mean action), in the
// environment's settings the run was made with (BC_DIR/env.json). Results are reproducible from
// SEED.
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>

#include "apes/algo/stage1_config.hpp"
#include "apes/apes.hpp"
#include "apes/io/corridor_settings.hpp"

namespace {

using E = apes::CorridorMaze<>;
using apes::Index;
using apes::MatrixR;
using apes::Real;
namespace fs = std::filesystem;
namespace methods = apes::methods;
using Stage1 = apes::paper::CorridorStage1;
constexpr std::size_t d = E::action_dim;

/// Writes IGF G's input at the last step of `ep` into row 0 of x.
template <class G>
void input(const apes::data::Episode<E>& ep, MatrixR& x) {
  constexpr auto n = apes::igf::input_size_v<G, E>;
  x.resize(1, static_cast<Index>(n));
  apes::igf::Input<G, E>::write(ep.actions.size(), ep.observations, ep.actions, ep.task,
                                std::span<Real>(x.data(), n));
}

/// The returns of `episodes` episodes in `task_env` (the task set, in the stage-1 run's settings)
/// in which act(ep, deterministic, rng, u) writes the pre-squash action u from the episode so far.
template <class Act>
apes::ReturnStats rollouts(const E& task_env, int episodes, bool deterministic, apes::Rng rng,
                           Act&& act) {
  apes::ReturnStats stats;
  apes::data::Episode<E> ep;
  E env = task_env;
  auto policy = [&](const E::Observation& obs, apes::Rng& r) {
    if (ep.observations.empty()) {  // the first step: the history starts at the reset
      ep.observations.push_back(obs);
      ep.task = apes::task_features(env);
    }
    std::array<Real, d> u{};
    act(ep, deterministic, r, std::span<Real>(u));
    return apes::ActionMap<E>::to_env(std::span<const Real>(u));
  };
  auto record = [&](const E::Observation&, const E::Action& a, const auto& step) {
    ep.actions.push_back(a);
    ep.observations.push_back(step.observation);
  };
  for (int e = 0; e < episodes; ++e) {
    ep.clear();
    stats.add(apes::rollout(env, policy, rng, record));
  }
  return stats;
}

void row(std::string_view name, const E& task, int episodes, std::uint64_t seed, const auto& act) {
  const auto sampled = rollouts(task, episodes, false, apes::Rng(seed, 0), act);
  const auto mode = rollouts(task, episodes, true, apes::Rng(seed, 0), act);
  std::printf("| %-12s | %6.2f ± %4.2f | %5.2f | %6.2f ± %4.2f | %5.2f |\n",
              std::string(name).c_str(), sampled.mean(), sampled.stddev(), sampled.success_rate(),
              mode.mean(), mode.stddev(), mode.success_rate());
}

/// Prior I of the stage-1 run acting alone.
template <std::size_t I>
void prior_row(Stage1& s1, const E& task, int episodes, std::uint64_t seed) {
  auto& prior = s1.template prior<I>();
  using P = std::remove_reference_t<decltype(prior)>;
  const auto& pi = s1.policy();
  MatrixR xh, xl;
  if constexpr (requires { prior.net(); }) {  // flat
    typename P::Net::Workspace ws;
    row(Stage1::prior_names()[I], task, episodes, seed,
        [&](const auto& ep, bool det, apes::Rng& rng, std::span<Real> u) {
          input<typename P::Igf>(ep, xh);
          // A flat head (mean, then log-std) is a packed low level with one component.
          apes::sample_component(prior.net().distribution(), prior.net().forward(xh, ws), 0, 0, det,
                                 rng, u);
        });
  } else if constexpr (requires { prior.mixture(); }) {  // its own two levels
    typename P::Mixture::Workspace ws;
    row(Stage1::prior_names()[I], task, episodes, seed,
        [&](const auto& ep, bool det, apes::Rng& rng, std::span<Real> u) {
          input<typename P::HighIgf>(ep, xh);
          input<typename P::LowIgf>(ep, xl);
          prior.mixture().act(xh, xl, det, rng, ws, u);
        });
  } else {  // z from the prior, the action from the shared stage-1 pi^L
    typename P::High::Workspace hws;
    typename Stage1::Policy::Low::Workspace lws;
    row(Stage1::prior_names()[I], task, episodes, seed,
        [&](const auto& ep, bool det, apes::Rng& rng, std::span<Real> u) {
          input<typename P::HighIgf>(ep, xh);
          input<Stage1::LowIgf>(ep, xl);
          const MatrixR& logits = prior.high().forward(xh, hws);
          const Index z = det ? apes::Categorical<Stage1::K>::mode(logits, 0)
                              : apes::Categorical<Stage1::K>::sample(logits, 0, rng);
          apes::sample_component(pi.distribution(), pi.low().forward(xl, lws), 0, z, det, rng, u);
        });
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s BC_DIR TASK [EPISODES [SEED]]\n", argv[0]);
    return 2;
  }
  const fs::path bc = argv[1];
  const std::string task_name = argv[2];
  const int episodes = argc > 3 ? std::atoi(argv[3]) : 200;
  const std::uint64_t seed = argc > 4 ? std::strtoull(argv[4], nullptr, 10) : 0;
  try {
    apes::check(episodes > 0, "EPISODES must be positive");
    // The transfer task in the environment's settings of the stage-1 run (its env.json).
    E task(E::source_tasks()[0], apes::io::corridor_config_of_stage1(bc));
    task.set_task(E::transfer_task(task_name));
    apes::Stage1Config cfg;
    apes::io::load_config(bc / "config.json", cfg);
    Stage1 s1(cfg);
    s1.load_checkpoint(bc / "checkpoint");
    std::printf("%s, %s, %d episodes each, seed %llu\n\n", bc.string().c_str(), task_name.c_str(),
                episodes, static_cast<unsigned long long>(seed));
    std::printf("| acting alone | return (sampled) | success | return (mode) | success |\n");
    std::printf("|---|---:|---:|---:|---:|\n");
    MatrixR xh, xl;
    typename Stage1::Policy::Workspace ws;
    row("pi (stage 1)", task, episodes, seed,
        [&](const auto& ep, bool det, apes::Rng& rng, std::span<Real> u) {
          input<Stage1::HighIgf>(ep, xh);
          input<Stage1::LowIgf>(ep, xl);
          s1.policy().act(xh, xl, det, rng, ws, u);
        });
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      (prior_row<I>(s1, task, episodes, seed), ...);
    }
    (std::make_index_sequence<Stage1::num_priors>{});
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "prior_as_policy: %s\n", e.what());
    return 2;
  }
}
