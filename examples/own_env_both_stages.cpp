// examples/own_env_both_stages.cpp: both stages of the paper on an environment of your own.
//
// Reach (examples/reach.hpp) is not in the toolkit: a point mass on a line, two source tasks
// (stop at -0.5 or at +0.5) demonstrated by a scripted PD expert, and a sparse transfer task
// (stop at +0.9, further out than any demonstration). The program
//   1. clones the expert with stage 1 (variational behavioural cloning with DAgger), training the
//      policy and every prior of the paper at once, and saves them;
//   2. transfers to far-right with stage 2: APES (the attentive prior, the frozen skills pi^L)
//      beside RecSAC (no prior, no hierarchy), the same budget and seed;
//   3. prints each method's return.
// No apes internals: the trainers are the library's (apes::Stage1 through
// methods::trainer_for, methods::Transfer), configured from the presets. What an environment
// must provide is checked at compile time by the concepts (static_asserts in reach.hpp).
//
//   build/examples/own_env_both_stages [--smoke]      (about 2 minutes; --smoke: seconds)
#include <cstdio>
#include <filesystem>
#include <string>
#include <string_view>

#include "apes/apes.hpp"
#include "reach.hpp"

namespace {

using reach::Reach;
// The paper's policy (pi^H over a history of kDepth steps, pi^L over the proprioceptive state,
// K = 10) and its seven priors, instantiated for Reach. The stage-1 presets' high_depth is 24.
constexpr std::size_t kDepth = 24;
using Stage1 = apes::methods::trainer_for<apes::Stage1, Reach, apes::methods::PolicyOfDepth<kDepth>,
                                          apes::methods::Stage1Priors>::type;

template <class M>
apes::Stage2Result transfer(const apes::Stage2Config& c, const apes::Stage1Modules* modules) {
  apes::methods::Transfer<Reach, M, kDepth> trainer(c, Reach::transfer_task("far-right"), modules);
  trainer.train();
  return trainer.result();
}

}  // namespace

int main(int argc, char** argv) {
  const bool smoke = argc > 1 && std::string_view(argv[1]) == "--smoke";
  try {
    // --- stage 1 --------------------------------------------------------------------------
    // The smoke preset's sizes, with more episodes than a smoke test needs: Reach's 50-step
    // episodes are short. high_depth 24: pi^H's history (Policy's compile-time depth).
    apes::Stage1Config bc = apes::stage1_preset("smoke");
    bc.seed = 1;
    bc.episodes = smoke ? 60 : 600;
    bc.replay_capacity = bc.episodes;
    bc.batch_episodes = 16;
    bc.high_hidden = bc.low_hidden = bc.prior_hidden = {64, 64};
    bc.log_every = 100000;  // quiet
    Stage1 stage1(bc);
    stage1.train();
    const apes::Stage1Result cloned = stage1.evaluate();
    std::printf(
        "stage 1: %lld updates; the cloned policy returns %.2f on the source tasks "
        "(expert %.2f, random actions %.2f)\n",
        static_cast<long long>(cloned.updates), cloned.policy_return_mean,
        cloned.expert_return_mean, cloned.random_return_mean);
    for (const auto& p : cloned.priors)
      std::printf("  prior %-13s KL %.3f  H(m) %.2f log10\n", p.name.c_str(), p.kl,
                  p.mask_entropy_log10);
    const auto dir = std::filesystem::temp_directory_path() / "apes-example-reach-bc";
    stage1.save_checkpoint(dir);
    const apes::Stage1Modules modules = apes::Stage1Modules::of(bc, dir);

    // --- stage 2 --------------------------------------------------------------------------
    // The quick preset for a task of your own (sparse-2's values), a budget of this example's.
    apes::Stage2Config c = apes::stage2_preset("quick", "far-right", {});
    c.seed = 1;
    c.env_steps = smoke ? 600 : 15000;
    c.warmup_steps = smoke ? 200 : 1000;
    c.eval_every = c.env_steps;
    c.eval_episodes = smoke ? 5 : 50;
    c.log_every = c.env_steps;
    c.checkpoint_every = 0;
    if (auto problem = c.validate()) throw apes::Error(*problem, "example config");
    const apes::Stage2Result apes_r = transfer<apes::methods::Apes>(c, &modules);
    const apes::Stage2Result sac_r = transfer<apes::methods::RecSac>(c, nullptr);
    std::printf("stage 2 on far-right, %lld env steps each:\n",
                static_cast<long long>(c.env_steps));
    std::printf("  APES    return %.2f +- %.2f  success %.0f%%\n", apes_r.return_mean,
                apes_r.return_std, 100 * apes_r.success_rate);
    std::printf("  RecSAC  return %.2f +- %.2f  success %.0f%%\n", sac_r.return_mean,
                sac_r.return_std, 100 * sac_r.success_rate);
    std::filesystem::remove_all(dir);
  } catch (const apes::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
