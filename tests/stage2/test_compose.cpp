// Stage 2 composed from parts (algo/stage2_actors.hpp, algo/stage2_objectives.hpp): each actor's
// row density against the policy's own, its value against the weighted sum written out, and a
// method none of the paper's ten is (a flat pi regularised towards the uniform at the action
// level) trained from the parts alone.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <string_view>
#include <vector>

#include "../support/files.hpp"
#include "apes/algo.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/methods.hpp"
#include "apes/paper/corridor.hpp"
#include "apes/paper/presets.hpp"

namespace {
using E = apes::CorridorMaze<>;
using apes::Index;
using apes::MatrixR;
using apes::Real;
namespace algo = apes::algo;
namespace methods = apes::methods;
using Pol = apes::paper::CorridorPolicy;
using FlatPol = apes::paper::CorridorFlatPolicy;

/// A method that is not one of the paper's: RecSAC's flat pi with the action-level KL to the
/// uniform instead of SAC's temperature, composed from the library's parts.
struct FlatUniformKl : methods::Composition<algo::actor::Flat, algo::objective::ActionLevel> {
  static constexpr std::string_view name = "flat-uniform-kl";
  using prior = methods::NoPrior;
};

/// Episodes of the transfer task collected by a RecSAC trainer (it needs no stage-1 run).
const apes::data::EpisodeReplay<E>& episodes(apes::paper::CorridorTransfer<methods::RecSac>& t) {
  for (int e = 0; e < 3; ++e) t.collect_episode([] {});
  return t.replay();
}

template <class Actor>
void check_row_density(Actor& actor) {
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", "sparse-2");
  c.seed = 5;
  apes::paper::CorridorTransfer<methods::RecSac> source(c, E::transfer_task("sparse-2"));
  const auto& replay = episodes(source);
  apes::data::Batch<E> batch(source.horizon(), c.action_clip, true);
  using HighIgf = typename Pol::high::igf;
  using LowIgf = typename Pol::low::igf;
  batch.template add_input<HighIgf>();
  batch.template add_input<LowIgf>();
  const std::vector<std::size_t> sample{0, 1, 2};
  batch.assemble(replay, sample);
  apes::ad::Tape<Real> tape;
  const algo::ActorForward f = actor.forward(tape, batch);
  const MatrixR& u = batch.targets();
  // The policy's density of the same rows on the tape (another code path than the row's).
  MatrixR expected;
  if constexpr (Actor::flat) {
    expected = actor.log_prob(f, tape.constant(u)).value();
  } else {
    expected = actor.net()
                   .log_prob(tape, batch.template input<HighIgf>(), batch.template input<LowIgf>(),
                             tape.constant(u))
                   .value();
  }
  const auto& valid = batch.valid();
  int checked = 0;
  for (Index r = 0; r < batch.rows(); ++r) {
    if (valid(r, 0) == 0) continue;
    INFO("row " << r);
    CHECK(actor.log_prob_row(f, u, r) == Approx(expected(r, 0)).margin(1e-4));
    ++checked;
  }
  CHECK(checked > 10);
  if constexpr (!Actor::flat) {
    // V = sum_z pi^H(z|x) Q(x, a_z), pi^H at the same rows.
    MatrixR q = MatrixR::Random(batch.rows(), Actor::K);
    MatrixR v;
    actor.value(q, v);
    const MatrixR& logits = f.logits.value();
    for (Index r = 0; r < batch.rows(); r += 7) {
      const MatrixR p = (logits.row(r).array() - logits.row(r).maxCoeff()).exp().matrix();
      const double want = double((p.array() * q.row(r).array()).sum() / p.sum());
      CHECK(v(r, 0) == Approx(want).margin(1e-5));
    }
  }
}

}  // namespace

TEST_CASE("the flat and hierarchical actors' row density is the policy's own") {
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", "sparse-2");
  apes::Rng init(7, 1);
  algo::FlatActor<E, Pol, FlatPol> flat(c, nullptr, init, "test");
  check_row_density(flat);
  algo::HierarchicalActor<E, Pol, FlatPol> hier(c, nullptr, init, "test");
  check_row_density(hier);
}

TEST_CASE("the frozen-low actor loads pi^L from stage 1 and trains pi^H only") {
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", "sparse-2");
  apes::Rng init(7, 2);
  // A "stage-1 run" holding a pi^L: the low level of a new hierarchical actor, saved.
  algo::HierarchicalActor<E, Pol, FlatPol> source(c, nullptr, init, "source");
  const auto dir =
      std::filesystem::temp_directory_path() / ("apes-test-compose-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  apes::test::remove_at_exit(dir);
  apes::nn::save_parameters(dir / "pi_l.params", source.net().low().all_parameters(), {});
  apes::Stage1Modules stage1;
  stage1.checkpoint = dir;
  stage1.low_hidden = c.low_hidden;
  stage1.low_log_std_min = c.low_log_std_min;
  stage1.low_log_std_max = c.low_log_std_max;
  algo::FrozenLowActor<E, Pol, FlatPol> frozen(c, &stage1, init, "test");
  const auto a = source.net().low().all_parameters(), b = frozen.net().low().all_parameters();
  REQUIRE(a.size() == b.size());
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(a[i]->value == b[i]->value);
  CHECK(frozen.trainable().size() == frozen.net().high().all_parameters().size());
  CHECK(frozen.trainable().size() < frozen.all_parameters().size());
  check_row_density(frozen);
  std::filesystem::remove_all(dir);
}

TEST_CASE("a method composed of the library's parts trains without Stage2 knowing it") {
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", "sparse-2");
  c.seed = 2;
  using T = apes::Stage2<E, Pol, FlatPol, FlatUniformKl>;
  static_assert(!T::needs_stage1 && T::flat);
  T t(c, E::transfer_task("sparse-2"));
  t.train();
  const apes::Stage2Result r = t.result();
  CHECK(r.updates == c.total_updates());
  CHECK(std::isfinite(r.return_mean));
  const apes::Stage2Losses& l = t.update();
  CHECK(std::isfinite(l.critic));
  CHECK(std::isfinite(l.kl_uniform));
  // Its regulariser is the KL to the uniform (beta_u), not SAC's temperature: alpha never moves.
  CHECK(t.alpha() == Approx(c.initial_alpha).epsilon(0));
  // The same parts with objective::Sac (RecSAC) do move it.
  apes::paper::CorridorTransfer<methods::RecSac> sac(c, E::transfer_task("sparse-2"));
  sac.train();
  CHECK(sac.alpha() != Approx(c.initial_alpha).epsilon(0));
}
