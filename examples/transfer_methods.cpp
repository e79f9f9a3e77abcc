// The ten methods of the paper as types, composed in code without the `apes` command: one stage-1
// run trains the policy and every prior at once, then each method's stage-2 trainer
// (paper::CorridorTransfer<M>) transfers to semi-sparse-4 on CorridorMaze, and the example prints
// each method's stage-2 shape and its return.
//
//   build/examples/transfer_methods [METHOD ...]     (default: all ten, smoke-sized, ~1 minute)
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "apes/apes.hpp"

namespace {

using E = apes::CorridorMaze<>;
using Stage1 = apes::methods::trainer_for<apes::Stage1, E, apes::paper::CorridorPolicy,
                                          apes::methods::Stage1Priors>::type;

template <class M>
void transfer(const apes::Stage1Modules& modules) {
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", "semi-sparse-4");
  c.env_steps = 2000;
  apes::paper::CorridorTransfer<M> trainer(c, E::transfer_task("semi-sparse-4"), &modules);
  trainer.train();
  const apes::Stage2Result r = trainer.result();
  std::printf("%-14s prior %-3s  KL level %s  reuses pi^L %-3s  flat %-3s  return %.2f +- %.2f\n",
              std::string(M::name).c_str(), apes::methods::has_prior_v<M> ? "yes" : "no",
              std::string(apes::to_string(M::kl_level)).c_str(),
              M::reuses_low_level ? "yes" : "no", M::flat_policy ? "yes" : "no", r.return_mean,
              r.return_std);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> wanted(argv + 1, argv + argc);
  if (wanted.empty())
    for (auto n : apes::methods::names(apes::methods::All{})) wanted.emplace_back(n);

  apes::Stage1Config bc = apes::stage1_preset("smoke");
  Stage1 stage1(bc);
  stage1.train();
  const auto dir = std::filesystem::temp_directory_path() / "apes-example-transfer-bc";
  stage1.save_checkpoint(dir);
  const apes::Stage1Modules modules = apes::Stage1Modules::of(bc, dir);
  std::printf("stage 1 (smoke): %lld updates\n", static_cast<long long>(stage1.updates()));

  try {
    for (const auto& name : wanted)
      apes::methods::with_method(apes::methods::All{}, name, [&](auto tag) {
        transfer<typename decltype(tag)::type>(modules);
      });
  } catch (const apes::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  return 0;
}
