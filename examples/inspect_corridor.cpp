// What a trained stage-2 policy does at CorridorMaze's hallway, the decision the transfer tasks
// turn on (the paper's appendix F, figures 8 and 9, show pi^H's categorical distribution along
// rollouts for the same reason).
//
//   build/examples/inspect_corridor RUN_DIR [EPISODES [SEED]]      (defaults: 100 episodes, seed 0)
//
// RUN_DIR is a finished `apes transfer` run of a method with a shared low level (apes, apes-h20,
// apes-h10, apes-h1, apes-s, apes-no-prior). The program rebuilds its trainer from
// RUN_DIR/config.json and run.json (and the stage-1 run that names), loads the trained pi^H and
// critics from RUN_DIR/checkpoint/, and runs EPISODES episodes of the transfer task, in the
// environment's settings the run was made with (run.json's env_settings), sampling the policy as
// the evaluation does. It prints
//   - the corridor sequence of the first episodes ("0+ 0 1+": corridors entered, + when the
//     traversal advanced the ordering);
//   - for each hallway decision, grouped by how many corridors of the ordering were already done:
//     pi^H's mass on the latents whose (mean) action enters each corridor, the same for the
//     method's frozen prior pi^H_0 (with the stage-1 pi^L's actions; none for apes-no-prior), the
//     minimum of the two target critics at those actions, which corridor the agent entered next,
//     and the discounted return that followed each choice to the episode's end (no bootstrap at
//     the time limit: a lower bound of what the critic estimates, exact when nothing is earned
//     later), so that the critic's values can be checked against what the policy earns.
// Results are reproducible from SEED.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/apes.hpp"
#include "apes/io/corridor_settings.hpp"
#include "apes/io/json_file.hpp"

namespace {

using E = apes::CorridorMaze<>;
using apes::Index;
using apes::MatrixR;
using apes::Real;
namespace fs = std::filesystem;
namespace methods = apes::methods;
namespace paper = apes::paper;

constexpr std::size_t C = 5;       // corridors
constexpr std::size_t kOther = C;  // an action that enters no corridor
using SharedLowLevel = methods::List<methods::Apes, methods::ApesH20, methods::ApesH10,
                                     methods::ApesH1, methods::ApesS, methods::ApesNoPrior>;

/// The corridor an action entered from the hallway (kOther when it enters none).
std::size_t entered(const E& env, Real a) {
  const auto b = env.bin(a);
  return b.move == E::Move::deeper ? b.corridor : kOther;
}

struct Decisions {  // hallway decisions with `done` corridors of the ordering completed
  long count = 0;
  std::array<double, C + 1> pi{}, prior{}, q{}, next{}, ret{};
  std::array<long, C + 1> q_count{};
};

/// The frozen prior's logits at step k of an episode; empty for a method without a prior.
using PriorLogits = std::function<void(const apes::data::Episode<E>&, std::size_t, MatrixR&)>;

// Every method of SharedLowLevel has the same pi (paper::CorridorPolicy) and critic types: the
// inspection below is compiled once for all of them.
using Trainer = paper::CorridorTransfer<methods::Apes>;
using Hier = Trainer::Hier;
using HighIgf = Trainer::HighIgf;
using LowIgf = Trainer::LowIgf;

int report(Hier& pi, apes::algo::DoubleCritic<Real>& critic, const PriorLogits& prior_logits,
           std::size_t horizon, double gamma, std::string_view method, const std::string& task,
           const apes::CorridorMazeConfig& settings, int episodes, std::uint64_t seed) {
  constexpr auto hs = apes::igf::input_size_v<HighIgf, E>;
  constexpr auto ls = apes::igf::input_size_v<LowIgf, E>;
  Hier::High::Workspace hws;
  Hier::Low::Workspace lws;
  MatrixR xh(1, hs), xl(1, ls), xa(1, hs + 1), qz, l0;
  const bool has_prior = static_cast<bool>(prior_logits);
  const apes::Tanh& dist = pi.distribution();

  std::vector<Decisions> by_done;
  apes::Rng rng(seed, 0);
  apes::ReturnStats stats;
  for (int e = 0; e < episodes; ++e) {
    E env(E::source_tasks()[0], settings);
    env.set_task(E::transfer_task(task));
    apes::data::Episode<E> ep;
    ep.observations.push_back(env.reset(rng));
    ep.task = apes::task_features(env);
    std::string seq;
    double ret = 0;
    Decisions* pending = nullptr;
    std::size_t progress_before = 0;
    struct Choice {
      Decisions* group;
      std::size_t step, corridor;
    };
    std::vector<Choice> choices;
    std::vector<double> rewards;
    while (ep.actions.size() < horizon) {
      const std::size_t k = ep.actions.size();
      apes::igf::Input<HighIgf, E>::write(k, ep.observations, ep.actions, ep.task,
                                          std::span<Real>(xh.data(), hs));
      apes::igf::Input<LowIgf, E>::write(k, ep.observations, ep.actions, ep.task,
                                         std::span<Real>(xl.data(), ls));
      const MatrixR logits = pi.high().forward(xh, hws);
      const MatrixR heads = pi.low().forward(xl, lws);
      const bool hallway = env.in_hallway();
      if (hallway) {
        const std::size_t done = env.progress();
        if (by_done.size() <= done) by_done.resize(done + 1);
        Decisions& dd = by_done[done];
        ++dd.count;
        const MatrixR p = apes::Categorical<10>::probs(logits);
        MatrixR p0;
        if (has_prior) {
          prior_logits(ep, k, l0);
          p0 = apes::Categorical<10>::probs(l0);
        }
        for (Index z = 0; z < logits.cols(); ++z) {
          const Real u = heads(0, z);  // the mean's pre-squash value (action_dim 1)
          const Real a = apes::ActionMap<E>::to_env(std::span<const Real>(&u, 1))[0];
          const std::size_t c = entered(env, a);
          dd.pi[c] += p(0, z);
          if (has_prior) dd.prior[c] += p0(0, z);
          xa << xh, MatrixR::Constant(1, 1, std::tanh(u));
          critic.target_min(xa, qz);
          dd.q[c] += qz(0, 0);
          ++dd.q_count[c];
        }
        pending = &dd;
      }
      const Index z = apes::Categorical<10>::sample(logits, 0, rng);
      std::array<Real, 1> u{};
      apes::sample_component(dist, heads, 0, z, false, rng, std::span<Real>(u));
      const E::Action a = apes::ActionMap<E>::to_env(std::span<const Real>(u));
      if (hallway) {
        const std::size_t c = entered(env, a[0]);
        pending->next[c] += 1;
        choices.push_back({pending, k, c});
        if (c != kOther) {
          if (!seq.empty()) seq += ' ';
          seq += std::to_string(c);
          progress_before = env.progress();
        }
      }
      const auto s = env.step(a);
      ep.actions.push_back(a);
      ep.observations.push_back(s.observation);
      ret += s.reward;
      rewards.push_back(s.reward);
      if (env.in_hallway() && env.progress() > progress_before && !seq.empty() &&
          seq.back() != '+') {
        seq += '+';
        progress_before = env.progress();
      }
      if (s.done()) break;
    }
    std::vector<double> to_go(rewards.size() + 1, 0.0);  // discounted, from each step on
    for (std::size_t j = rewards.size(); j-- > 0;) to_go[j] = rewards[j] + gamma * to_go[j + 1];
    for (const Choice& ch : choices) ch.group->ret[ch.corridor] += to_go[ch.step];
    apes::RolloutResult r;
    r.ret = ret;
    r.length = ep.actions.size();
    r.success = env.success();
    stats.add(r);
    if (e < 8) std::printf("episode %d  return %.0f  corridors: %s\n", e, ret, seq.c_str());
  }
  std::printf("\n%s on %s, %d episodes: return %.2f +- %.2f\n\n", std::string(method).c_str(),
              task.c_str(), episodes, stats.mean(), stats.stddev());
  std::printf(
      "hallway decisions by corridors done (columns: corridor 0..%zu, then 'none'; return:\n"
      "the discounted return after entering it, to the episode's end, gamma %.3g)\n",
      C - 1, gamma);
  for (std::size_t done = 0; done < by_done.size(); ++done) {
    const Decisions& d = by_done[done];
    if (d.count == 0) continue;
    std::printf("done %zu  (%ld decisions)\n  pi^H mass :", done, d.count);
    for (std::size_t c = 0; c <= C; ++c) std::printf(" %6.2f", d.pi[c] / double(d.count));
    if (has_prior) {
      std::printf("\n  prior mass:");
      for (std::size_t c = 0; c <= C; ++c) std::printf(" %6.2f", d.prior[c] / double(d.count));
    }
    std::printf("\n  Q (min)   :");
    for (std::size_t c = 0; c <= C; ++c)
      if (d.q_count[c])
        std::printf(" %6.2f", d.q[c] / double(d.q_count[c]));
      else
        std::printf("      -");
    std::printf("\n  entered   :");
    for (std::size_t c = 0; c <= C; ++c) std::printf(" %6.2f", d.next[c] / double(d.count));
    std::printf("\n  return    :");  // discounted, after entering that corridor
    for (std::size_t c = 0; c <= C; ++c)
      if (d.next[c] > 0)
        std::printf(" %6.2f", d.ret[c] / d.next[c]);
      else
        std::printf("      -");
    std::printf("\n");
  }
  return 0;
}

/// Trainer T restored from the run's checkpoint (its pi^H and critics over stage 1's pi^L).
template <class T>
int inspect(T& t, const std::string& method, const std::string& task, double gamma,
            const apes::CorridorMazeConfig& settings, int episodes, std::uint64_t seed) {
  static_assert(std::is_same_v<typename T::Hier, Hier>);
  PriorLogits prior_logits;  // empty: no prior
  if constexpr (T::has_prior) {
    auto& prior = t.prior();
    using P = std::remove_reference_t<decltype(prior)>;
    using PriorIgf = typename P::HighIgf;
    // std::function wants a copyable target; the workspace is not, so the lambda shares it.
    auto ws = std::make_shared<typename P::High::Workspace>();
    prior_logits = [&prior, ws, x = MatrixR()](const apes::data::Episode<E>& ep, std::size_t k,
                                               MatrixR& logits) mutable {
      constexpr auto n = apes::igf::input_size_v<PriorIgf, E>;
      x.resize(1, n);
      apes::igf::Input<PriorIgf, E>::write(k, ep.observations, ep.actions, ep.task,
                                           std::span<Real>(x.data(), n));
      logits = prior.high().forward(x, *ws);
    };
  }
  return report(t.policy(), t.critic(), prior_logits, t.horizon(), gamma, method, task, settings,
                episodes, seed);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s RUN_DIR [EPISODES [SEED]]\n", argv[0]);
    return 2;
  }
  const fs::path run = argv[1];
  const int episodes = argc > 2 ? std::atoi(argv[2]) : 100;
  const std::uint64_t seed = argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 0;
  try {
    apes::check(episodes > 0, "EPISODES must be positive");
    // The run's trainer restored from its checkpoint (methods/trained.hpp): the methods that
    // reuse stage 1's pi^L only.
    const auto r = apes::methods::Stage2RunOf<SharedLowLevel>::read(run, "corridor");
    int rc = 2;
    r.with_trainer<E, paper::kCorridorDepth>(
        "corridor", [&](auto type, const apes::Stage1Modules* modules) {
          typename decltype(type)::type t(r.config, E::transfer_task(r.config.task), modules);
          t.load_checkpoint(run / "checkpoint");
          rc = inspect(t, r.method, r.config.task, r.config.gamma,
                       apes::io::corridor_config_from_json(r.info, run), episodes, seed);
        });
    return rc;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "inspect_corridor: %s\n", e.what());
    return 2;
  }
}
