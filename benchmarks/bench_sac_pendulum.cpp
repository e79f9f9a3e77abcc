// Timed harness (not Google Benchmark): plain SAC (RecSac with history depth 0) on apes::Pendulum
// in the issue-5 setting (10,000 env steps, 100 random warm-up steps, one critic and one actor
// update per step, batch 100, two hidden layers of 64). Prints the training wall time and the mean
// return of 10 deterministic evaluation episodes.
//   bench_sac_pendulum [steps=10000] [seed=0]
#include <Eigen/Core>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "apes/algo/sac.hpp"
#include "apes/env/pendulum.hpp"

int main(int argc, char** argv) {
  const std::size_t steps = argc > 1 ? std::stoul(argv[1]) : 10000;
  const std::uint64_t seed = argc > 2 ? std::stoull(argv[2]) : 0;
  Eigen::setNbThreads(1);  // one core, as the issue measures it
  apes::Rng rng(seed);
  apes::Pendulum env, eval_env;
  apes::algo::Sac<apes::Pendulum> sac(apes::algo::pendulum_sac_config(), rng);
  const auto t0 = std::chrono::steady_clock::now();
  sac.train(env, steps, rng);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  apes::Rng eval_rng(seed, 1);
  const auto stats = sac.evaluate(eval_env, 10, eval_rng);
  std::printf(
      "sac pendulum: steps %zu seed %llu updates %zu wall %.3f s (%.1f us/step) | eval return "
      "%.1f +- %.1f over 10 episodes | alpha %.4f\n",
      steps, static_cast<unsigned long long>(seed), sac.updates(), wall, 1e6 * wall / double(steps),
      stats.mean(), stats.stddev(), sac.alpha());
  return stats.mean() >= -200 ? EXIT_SUCCESS : EXIT_FAILURE;
}
