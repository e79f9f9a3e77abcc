#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "apes/data.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/igf.hpp"

namespace {

using E = apes::CorridorMaze<>;
namespace igf = apes::igf;

// An expert episode of source task `task` with `steps` steps; executed actions differ from the
// targets on odd steps (as DAgger does when pi acts) so the test can tell them apart.
apes::data::Episode<E> episode(std::size_t task, std::size_t steps, apes::Rng& rng) {
  E env(E::source_tasks()[task]);
  apes::data::Episode<E> ep;
  ep.observations.push_back(env.reset(rng));
  ep.task = env.task_one_hot();
  ep.task_id = static_cast<int>(task);
  for (std::size_t t = 0; t < steps; ++t) {
    const E::Action target = env.expert_action(rng);
    const E::Action act = t % 2 == 1 ? E::Action{0.5f} : target;  // 0.5: a no-move action
    ep.targets.push_back(target);
    ep.actions.push_back(act);
    ep.observations.push_back(env.step(act).observation);
  }
  return ep;
}

}  // namespace

TEST_CASE("the episode replay keeps whole episodes in a ring and samples uniformly") {
  apes::Rng rng(1);
  apes::data::EpisodeReplay<E> replay(3);
  for (std::size_t i = 0; i < 5; ++i) replay.add(episode(i, 4 + i, rng));
  CHECK(replay.size() == 3);
  CHECK(replay.added() == 5);
  // The two oldest were replaced: lengths 4 and 5 are gone.
  std::vector<std::size_t> lengths;
  for (std::size_t i = 0; i < replay.size(); ++i) lengths.push_back(replay[i].length());
  std::sort(lengths.begin(), lengths.end());
  CHECK(lengths == std::vector<std::size_t>{6, 7, 8});
  std::vector<std::size_t> idx(3000);
  replay.sample(idx, rng);
  std::vector<int> counts(3, 0);
  for (auto i : idx) ++counts[i];
  for (int c : counts) CHECK(std::abs(c - 1000) < 120);
  apes::data::Episode<E> bad = episode(0, 3, rng);
  bad.targets.pop_back();
  CHECK_THROWS_AS(replay.add(bad), apes::Error);
  apes::data::EpisodeReplay<E> empty(2);
  CHECK_THROWS_AS(empty.sample(idx, rng), apes::Error);
}

TEST_CASE("batch assembly writes one row per step, pads short episodes and maps targets") {
  apes::Rng rng(2);
  apes::data::EpisodeReplay<E> replay(4);
  replay.add(episode(0, 6, rng));
  replay.add(episode(5, 3, rng));
  apes::data::Batch<E> batch(6, 0.999);
  batch.add_input<igf::State>();
  batch.add_input<igf::Attention<igf::History<2>>>();  // registers History<2>
  batch.add_input<igf::History<2>>();                  // idempotent
  batch.add_input<igf::Full<24>>();
  const std::vector<std::size_t> pick{1, 0};
  batch.assemble(replay, pick);
  CHECK(batch.rows() == 12);
  CHECK(batch.steps() == 9);
  const auto& valid = batch.valid();
  for (apes::Index r = 0; r < 12; ++r) CHECK(valid(r, 0) == (r < 3 || r >= 6 ? 1 : 0));
  const auto& h2 = batch.input<igf::History<2>>();
  CHECK(&h2 == &batch.input<igf::Attention<igf::History<2>>>());
  CHECK(h2.cols() == 14);
  // Row 6 + 3 is episode 0, step 3: its newest block is s_3, a_2 (executed), flag 1.
  const auto& ep = replay[0];
  for (std::size_t i = 0; i < 5; ++i)
    CHECK(h2(9, 7 + static_cast<apes::Index>(i)) == ep.observations[3][i]);
  CHECK(h2(9, 12) == ep.actions[2][0]);
  CHECK(h2(9, 13) == 1);
  // Padded rows are zero everywhere.
  CHECK(h2.row(4).cwiseAbs().sum() == 0);
  CHECK(batch.input<igf::Full<24>>().row(5).cwiseAbs().sum() == 0);
  // Targets are the expert's actions (not the executed ones) as pre-squash u.
  for (std::size_t t = 0; t < 6; ++t) {
    const double a = 2.0 * ep.targets[t][0] - 1.0;
    CHECK(batch.targets()(6 + static_cast<apes::Index>(t), 0) ==
          Approx(std::atanh(std::clamp(a, -0.999, 0.999))).margin(1e-4));
  }
  // Full carries the task one-hot of each episode.
  const auto& full = batch.input<igf::Full<24>>();
  CHECK(full(0, 24 * 7 + 5) == 1);
  CHECK(full(6, 24 * 7 + 0) == 1);
  CHECK_THROWS_AS(batch.input<igf::History<20>>(), apes::Error);
  apes::data::Batch<E> short_batch(4);
  short_batch.add_input<igf::State>();
  CHECK_THROWS_AS(short_batch.assemble(replay, pick), apes::Error);
}
