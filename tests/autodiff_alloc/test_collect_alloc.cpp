// Stage 2's collection makes no heap allocation per env step (issue 8, section 3): after a few
// warm-up episodes (the episode's buffers, the policy's batch-1 workspaces and the replay's
// slots grow there), an episode collected with sampled actions allocates nothing between one
// env step and the next. Only the episode's first step (the environment's reset) and its last
// (the copy of the finished episode into the replay) may touch the heap. Checked for a
// hierarchical policy (pi^H over latents, then pi^L) and a flat history-conditioned one.
#include <catch2/catch.hpp>
#include <array>
#include <cstddef>

#include "apes/algo.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/methods.hpp"
#include "apes/paper/corridor.hpp"
#include "apes/paper/presets.hpp"
#include "counting.hpp"

namespace {

using apes::test::alloc::allocations;
using apes::test::alloc::Counting;
using E = apes::CorridorMaze<>;

template <class M>
void check_collection(const char* task) {
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", task);
  c.seed = 4;
  apes::paper::CorridorTransfer<M> t(c, E::transfer_task(task), nullptr);
  for (int i = 0; i < 8; ++i) t.collect_episode([] {});  // warm-up
  std::array<long, 1024> after{};  // the count after each step of one episode
  std::size_t steps = 0;
  const auto before = t.env_steps();
  {
    Counting counting;
    t.collect_episode([&] {
      if (steps < after.size()) after[steps] = allocations();
      ++steps;
    });
  }
  REQUIRE(steps == static_cast<std::size_t>(t.env_steps() - before));
  REQUIRE(steps >= 3);
  REQUIRE(steps <= after.size());  // before reading after[steps - 1] below
  INFO(M::name << " on " << task << ": " << steps << " steps; " << after[0]
               << " allocation(s) up to the first step's end, " << after[steps - 1]
               << " in the whole episode");
  long between = 0;  // allocations in steps 2 .. n-1
  for (std::size_t k = 1; k + 1 < steps; ++k) between += after[k] - after[k - 1];
  CHECK(between == 0);
}

}  // namespace

TEST_CASE("collecting an episode with a hierarchical policy allocates nothing per env step") {
  check_collection<apes::methods::HierRecSac>("semi-sparse-4");
  check_collection<apes::methods::HierRecSac>("sparse-2");
}

TEST_CASE("collecting an episode with a flat history policy allocates nothing per env step") {
  check_collection<apes::methods::RecSac>("semi-sparse-4");
}
