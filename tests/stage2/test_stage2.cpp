// Stage 2 trainer: every one of the ten methods runs on the smoke preset from a smoke stage-1
// checkpoint; the behaviour density, the batch layout and the exact mixture row density.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "../support/files.hpp"
#include "apes/algo.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/methods.hpp"
#include "apes/paper/corridor.hpp"
#include "apes/paper/presets.hpp"

namespace {
using E = apes::CorridorMaze<>;
using Stage1Trainer = apes::methods::trainer_for<apes::Stage1, E, apes::paper::CorridorPolicy,
                                                 apes::methods::Stage1Priors>::type;

/// Trains `t` and saves its checkpoint in a fresh directory named `name` and this process's id
/// (ctest runs each test case in its own process, at the same time: one directory per process).
std::filesystem::path train_and_save(Stage1Trainer& t, const std::string& name) {
  t.train();
  const auto dir = std::filesystem::temp_directory_path() / (name + "-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  apes::test::remove_at_exit(dir);
  t.save_checkpoint(dir);
  return dir;
}

/// A smoke stage-1 run, trained once and shared by the tests of this file.
const apes::Stage1Modules& stage1() {
  static const apes::Stage1Modules modules = [] {
    apes::Stage1Config c = apes::stage1_preset("smoke");
    c.seed = 3;
    Stage1Trainer t(c);
    return apes::Stage1Modules::of(c, train_and_save(t, "apes-test-stage2-bc"));
  }();
  return modules;
}

template <class M>
void smoke_run(const std::string& task) {
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", task);
  c.seed = 1;
  apes::paper::CorridorTransfer<M> t(c, E::transfer_task(task), &stage1());
  // The first update after collecting with an unchanged policy: pi = mu, every trace is lambda.
  while (t.env_steps() < c.warmup_steps) t.collect_episode([] {});
  const apes::Stage2Losses first = t.update();
  INFO(M::name << " on " << task);
  CHECK(first.ratio_mean == Approx(1.0).margin(1e-3));
  CHECK(std::isfinite(first.critic));
  t.train();
  const apes::Stage2Result r = t.result();
  CHECK(r.env_steps >= c.env_steps);
  CHECK(r.updates == c.total_updates() + 1);  // the manual update above
  CHECK(r.eval_episodes == c.eval_episodes);
  CHECK(std::isfinite(r.return_mean));
  CHECK(r.return_mean >= 0);
  CHECK(!r.curve.empty());
  const apes::Stage2Losses& l = t.update();
  CHECK(std::isfinite(l.critic));
  CHECK(std::isfinite(l.q_mean));
  CHECK(std::isfinite(l.kl_uniform));
  if constexpr (apes::methods::has_prior_v<M>) {
    CHECK(std::isfinite(l.kl_prior));
    if constexpr (M::kl_level == apes::KlLevel::z) CHECK(l.kl_prior >= -1e-5);
  }
  std::cout << M::name << " " << task << ": return " << r.return_mean << " over " << r.eval_episodes
            << ", critic " << l.critic << ", kl_prior " << l.kl_prior << ", kl_u " << l.kl_uniform
            << ", alpha " << l.alpha << "\n";
}

template <class... M>
void smoke_all(apes::methods::List<M...>, const std::string& task) {
  (smoke_run<M>(task), ...);
}

}  // namespace

TEST_CASE("methods::All (made from APES_METHODS) is the paper's ten methods, in table order") {
  namespace m = apes::methods;
  STATIC_REQUIRE(
      std::is_same_v<m::All,
                     m::List<m::Apes, m::ApesH20, m::ApesH10, m::ApesH1, m::ApesS, m::ApesNoPrior,
                             m::HierRecSac, m::RecSac, m::ApesH1KlA, m::ApesH1Flat>>);
  const std::vector<std::string_view> expected{
      "apes",          "apes-h20",     "apes-h10", "apes-h1",      "apes-s",
      "apes-no-prior", "hier-rec-sac", "rec-sac",  "apes-h1-kl-a", "apes-h1-flat"};
  CHECK(m::names(m::All{}) == expected);
}

TEST_CASE("every method of the paper runs stage 2 on the smoke preset") {
  smoke_all(apes::methods::All{}, "sparse-2");
}

TEST_CASE("stage 2 smoke runs on semi-sparse-4 for a latent and an action-level method") {
  smoke_run<apes::methods::Apes>("semi-sparse-4");
  smoke_run<apes::methods::ApesH1KlA>("semi-sparse-4");
  smoke_run<apes::methods::RecSac>("semi-sparse-4");
}

TEST_CASE("a method that reuses stage-1 modules needs the stage-1 run") {
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", "sparse-2");
  using T = apes::paper::CorridorTransfer<apes::methods::Apes>;
  CHECK_THROWS_WITH(T(c, E::transfer_task("sparse-2"), nullptr),
                    Catch::Contains("reuses stage-1 modules"));
  using R = apes::paper::CorridorTransfer<apes::methods::RecSac>;
  CHECK_NOTHROW(R(c, E::transfer_task("sparse-2"), nullptr));
}

TEST_CASE("a stage-1 checkpoint with other module sizes is rejected with the file named") {
  apes::Stage1Modules wrong = stage1();
  wrong.low_hidden = {64, 64};
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", "sparse-2");
  using T = apes::paper::CorridorTransfer<apes::methods::ApesH1>;
  CHECK_THROWS_WITH(T(c, E::transfer_task("sparse-2"), &wrong), Catch::Contains("pi_l.params"));
}

TEST_CASE("stage 2 loads a prior that dropped its validity flags as stage 1 trained it") {
  apes::Stage1Config c = apes::stage1_preset("smoke");
  c.seed = 3;
  c.prior_validity_flags = "drop";
  Stage1Trainer t(c);
  const auto dir = train_and_save(t, "apes-test-stage2-bc-noflags");
  apes::Stage1Modules modules = apes::Stage1Modules::of(c, dir);
  CHECK(modules.drop_prior_flags);
  const std::vector<apes::MaskValue> trained = t.attention("apes");
  REQUIRE(!trained.empty());
  using Prior = apes::algo::Stage2Prior<apes::methods::Apes::prior, E, 10>;
  auto weights = [&](const apes::Stage1Modules& m) {
    apes::Rng init(0);
    Prior prior(&m, init, "apes");
    return apes::Matrix<apes::Real>(prior.net().high().mask().weights());
  };
  const apes::Matrix<apes::Real> loaded = weights(modules);
  REQUIRE(loaded.cols() == static_cast<apes::Index>(trained.size()));
  bool any_flag = false;
  for (std::size_t j = 0; j < trained.size(); ++j) {
    CHECK(static_cast<double>(loaded(0, static_cast<apes::Index>(j))) == trained[j].weight);
    if (trained[j].dim.part == apes::InputPart::valid) {
      any_flag = true;
      CHECK(trained[j].weight == 0);
    }
  }
  CHECK(any_flag);
  // Read as if stage 1 had kept them, the same logits would weigh the flags.
  modules.drop_prior_flags = false;
  CHECK(weights(modules).maxCoeff() > 0);
  CHECK((weights(modules) - loaded).cwiseAbs().maxCoeff() > 0);
  std::filesystem::remove_all(dir);
}

/// The rows of a first layer's weight (inputs x units) at the validity flags of igf I's input, as
/// one matrix (0 rows when I has no flags). The first layer is the parameter named "*.0.weight"
/// with a row per input first (a critic's: then a row per action component).
template <class I>
apes::Matrix<apes::Real> flag_rows(const apes::nn::ParameterList<apes::Real>& params) {
  const auto layout = apes::igf::Input<I, E>::layout();
  for (const auto* p : params) {
    if (!p->name.ends_with(".0.weight") || p->value.rows() < apes::Index(layout.size())) continue;
    apes::Matrix<apes::Real> out(0, p->value.cols());
    for (std::size_t j = 0; j < layout.size(); ++j)
      if (layout[j].part == apes::InputPart::valid) {
        out.conservativeResize(out.rows() + 1, Eigen::NoChange);
        out.row(out.rows() - 1) = p->value.row(apes::Index(j));
      }
    return out;
  }
  FAIL("no first layer with a row per input among the parameters");
  return {};
}

TEST_CASE("validity flags dropped: no gradient reaches pi's or the critic's flag inputs") {
  // A first layer's rows at inputs that are always 0 get no gradient, so Adam leaves them as
  // they were initialised: trained runs are compared with untrained twins of the same seed.
  auto stage1_rows = [](const std::string& flags, bool trained) {
    apes::Stage1Config c = apes::stage1_preset("smoke");
    c.seed = 3;
    c.policy_validity_flags = flags;
    Stage1Trainer t(c);
    if (trained) t.train();
    return flag_rows<Stage1Trainer::HighIgf>(t.policy().high().all_parameters());
  };
  REQUIRE(stage1_rows("drop", false).rows() > 0);
  CHECK(stage1_rows("drop", true) == stage1_rows("drop", false));
  CHECK(stage1_rows("keep", true) != stage1_rows("keep", false));

  using T = apes::paper::CorridorTransfer<apes::methods::Apes>;
  auto stage2_rows = [](const std::string& flags, bool trained) {
    apes::Stage2Config c = apes::paper::stage2_preset("smoke", "sparse-2");
    c.seed = 2;
    c.validity_flags = flags;
    T t(c, E::transfer_task("sparse-2"), &stage1());
    if (trained) t.train();
    return std::pair{flag_rows<T::HighIgf>(t.policy().high().all_parameters()),
                     flag_rows<T::CriticIgf>(t.critic().online(0).parameters())};
  };
  const auto before = stage2_rows("drop", false), after = stage2_rows("drop", true);
  REQUIRE(before.first.rows() > 0);
  REQUIRE(before.second.rows() > 0);
  CHECK(after.first == before.first);
  CHECK(after.second == before.second);
  const auto kept_before = stage2_rows("keep", false), kept_after = stage2_rows("keep", true);
  CHECK(kept_after.first != kept_before.first);
  CHECK(kept_after.second != kept_before.second);
}

TEST_CASE("stage 2 reuses stage 1's modules with the validity flags they were trained with") {
  apes::Stage1Config c = apes::stage1_preset("smoke");
  c.policy_validity_flags = "drop";
  CHECK(apes::Stage1Modules::of(c, "dir").drop_policy_flags);
  c.policy_validity_flags = "keep";
  CHECK(!apes::Stage1Modules::of(c, "dir").drop_policy_flags);
  c.policy_validity_flags = "sometimes";
  REQUIRE(c.validate());
  CHECK_THAT(*c.validate(), Catch::Contains("policy_validity_flags"));
  apes::Stage2Config s = apes::paper::stage2_preset("smoke", "sparse-2");
  s.validity_flags = "no";
  REQUIRE(s.validate());
  CHECK_THAT(*s.validate(), Catch::Contains("validity_flags must be keep or drop"));
}

TEST_CASE("the same seed gives the same stage-2 run, another seed another") {
  auto run = [](std::uint64_t seed) {
    apes::Stage2Config c = apes::paper::stage2_preset("smoke", "semi-sparse-4");
    c.seed = seed;
    apes::paper::CorridorTransfer<apes::methods::ApesH1> t(c, E::transfer_task("semi-sparse-4"),
                                                           &stage1());
    t.train();
    const auto r = t.result();
    return std::pair{r.return_mean, t.update().critic};
  };
  const auto a = run(4), b = run(4), other = run(5);
  CHECK(a.first == b.first);
  CHECK(a.second == b.second);
  CHECK(a.second != other.second);
}

TEST_CASE("bootstrap_time_limit = false changes the critic's targets at time-limit ends") {
  // semi-sparse-4's smoke episodes all end at the time limit, so every one of them bootstraps
  // from V(x_L) with the key on and none does with it off (CorridorMaze's default).
  auto run = [](bool bootstrap) {
    apes::Stage2Config c = apes::paper::stage2_preset("smoke", "semi-sparse-4");
    c.seed = 4;
    c.bootstrap_time_limit = bootstrap;
    apes::paper::CorridorTransfer<apes::methods::ApesH1> t(c, E::transfer_task("semi-sparse-4"),
                                                           &stage1());
    t.train();
    return t.update().critic;
  };
  const double with = run(true), without = run(false);
  CHECK(std::isfinite(without));
  CHECK(with != without);
}

TEST_CASE("every task's presets end the return at the time limit, without a bootstrap") {
  // docs/deviations.md: without the bootstrap APES reaches the paper's returns on CorridorMaze at
  // its env-step budget, which the quick preset now gives every method; on Stack it returned more
  // than with it by the declared rule's margin (docs/stack.md, "The time-limit bootstrap").
  for (const char* preset : {"paper", "quick", "smoke"})
    for (const char* task : {"sparse-2", "semi-sparse-4", "blocks-4"})
      CHECK_FALSE(apes::paper::stage2_preset(preset, task).bootstrap_time_limit);
  CHECK(apes::paper::stage2_preset("quick", "sparse-2").env_steps == 150000);
  CHECK(apes::paper::stage2_preset("quick", "semi-sparse-4").env_steps == 150000);
  CHECK(apes::paper::stage2_preset("quick", "blocks-4").env_steps == 150000);
}

TEST_CASE("the paper's task values apply beneath each preset's own choices") {
  using apes::paper::stage2_preset;
  // The appendix table's critic rates: 3e-6 on sparse-2, 3e-5 on the others; the quick preset
  // sets softlearning's 3e-4 for every task over them, the smoke preset keeps them.
  CHECK(stage2_preset("paper", "sparse-2").q_lr == 3e-6);
  CHECK(stage2_preset("paper", "semi-sparse-4").q_lr == 3e-5);
  CHECK(stage2_preset("smoke", "blocks-4").q_lr == 3e-5);
  for (const char* task : {"sparse-2", "semi-sparse-4", "blocks-4"})
    CHECK(stage2_preset("quick", task).q_lr == 3e-4);
  CHECK(stage2_preset("quick", "semi-sparse-4").beta_0 == 1e-1);
  CHECK(stage2_preset("quick", "semi-sparse-4").beta_u == 0);
  CHECK(stage2_preset("paper", "blocks-4").beta_u == 5e-4);
  CHECK(stage2_preset("paper", "sparse-2", false).env_steps == 1000000);
  // A task of your own: the environment-free preset with the default values is the paper's
  // sparse-2 preset under another name, key for key, but for CorridorMaze's zero padding
  // (docs/fidelity.md section 9): its tasks drop the validity flags, Stack's and yours keep them.
  for (const char* preset : {"paper", "quick", "smoke"}) {
    apes::Stage2Config own = apes::stage2_preset(preset, "my-task", {});
    apes::Stage2Config sparse = stage2_preset(preset, "sparse-2");
    CHECK(own.task == "my-task");
    CHECK(own.validity_flags == "keep");
    CHECK(sparse.validity_flags == "drop");
    CHECK(stage2_preset(preset, "semi-sparse-4").validity_flags == "drop");
    CHECK(stage2_preset(preset, "blocks-4").validity_flags == "keep");
    own.task = sparse.task;
    own.validity_flags = sparse.validity_flags;
    CHECK(apes::io::to_json(own) == apes::io::to_json(sparse));
  }
  CHECK_THROWS_AS(stage2_preset("quick", ""), apes::Error);
  CHECK_THROWS_AS(stage2_preset("fast", "sparse-2"), apes::Error);
}

TEST_CASE("the paper's stage-1 presets: Stack's depth and episodes over CorridorMaze's column") {
  for (const char* preset : {"paper", "quick", "smoke"}) {
    // CorridorMaze's priors and pi drop the validity flags (docs/fidelity.md sections 8 and 9);
    // the rest is the generic preset, which keeps them, as Stack does.
    apes::Stage1Config corridor = apes::paper::stage1_preset(preset, "corridor");
    CHECK(corridor.prior_validity_flags == "drop");
    CHECK(corridor.policy_validity_flags == "drop");
    corridor.prior_validity_flags = corridor.policy_validity_flags = "keep";
    CHECK(apes::io::to_json(corridor) == apes::io::to_json(apes::stage1_preset(preset)));
    const apes::Stage1Config stack = apes::paper::stage1_preset(preset, "stack");
    CHECK(stack.high_depth == 5);
    CHECK(stack.prior_validity_flags == "keep");
    CHECK(stack.policy_validity_flags == "keep");
    CHECK(!apes::paper::stage1_problem(stack, "stack"));
    CHECK(apes::paper::stage1_problem(stack, "corridor"));
    CHECK(apes::paper::stage1_problem(apes::paper::stage1_preset(preset, "corridor"), "maze"));
  }
  CHECK(apes::paper::stage1_preset("paper", "stack").episodes == 17500);
  CHECK(apes::paper::stage1_preset("quick", "stack").episodes == 7500);
  CHECK_THROWS_AS(apes::paper::stage1_preset("quick", "maze"), apes::Error);
}

TEST_CASE("a batch with final rows holds x_L after each episode") {
  apes::data::EpisodeReplay<E> replay(4);
  apes::data::Episode<E> ep;
  E env;
  env.set_task(E::transfer_task("sparse-2"));
  apes::Rng rng(1);
  ep.observations.push_back(env.reset(rng));
  for (int t = 0; t < 3; ++t) {
    const auto a = env.expert_action(rng);
    const auto s = env.step(a);
    ep.actions.push_back(a);
    ep.targets.push_back(a);
    ep.rewards.push_back(s.reward);
    ep.log_mu.push_back(0);
    ep.observations.push_back(s.observation);
  }
  replay.add(ep);
  apes::data::Batch<E> batch(5, 0.999, true);
  batch.add_input<apes::igf::State>();
  const std::size_t idx[] = {0, 0};
  batch.assemble(replay, idx);
  REQUIRE(batch.rows() == 12);
  REQUIRE(batch.stride() == 6);
  for (int b = 0; b < 2; ++b)
    for (int t = 0; t < 6; ++t) {
      CHECK(batch.valid()(b * 6 + t, 0) == (t < 3 ? 1 : 0));
      CHECK(batch.state_valid()(b * 6 + t, 0) == (t <= 3 ? 1 : 0));
    }
  const auto& s = batch.input<apes::igf::State>();
  for (int j = 0; j < 5; ++j) CHECK(s(3, j) == ep.observations[3][std::size_t(j)]);
  apes::data::Batch<E> plain(5);
  CHECK_THROWS(plain.state_valid());
  apes::data::Episode<E> bad = ep;
  bad.rewards.pop_back();
  CHECK_THROWS_WITH(replay.add(bad), Catch::Contains("rewards"));
}

TEST_CASE("the row-wise mixture density equals the batched one") {
  apes::Rng rng(7);
  const apes::Index n = 5, K = 4, d = 2;
  apes::MatrixR logits(n, K), heads(n, 2 * K * d), u(n, d);
  for (apes::Index i = 0; i < logits.size(); ++i) logits.data()[i] = apes::Real(rng.normal());
  for (apes::Index i = 0; i < heads.size(); ++i) heads.data()[i] = apes::Real(rng.normal());
  for (apes::Index i = 0; i < u.size(); ++i) u.data()[i] = apes::Real(rng.normal());
  const apes::Tanh dist{-5, 2};
  const apes::MatrixR batched = apes::mixture_log_prob_packed(dist, logits, heads, u);
  for (apes::Index i = 0; i < n; ++i) {
    const apes::Real row = apes::mixture_log_prob_packed_row<apes::Real>(
        dist, logits, heads, i, std::span<const apes::Real>(u.row(i).data(), std::size_t(d)));
    CHECK(row == Approx(batched(i, 0)).epsilon(1e-5));
  }
}

TEST_CASE("pretrained_high_level starts pi^H from stage 1's and needs a hierarchical method") {
  apes::Stage2Config c = apes::paper::stage2_preset("smoke", "sparse-2");
  c.pretrained_high_level = true;
  apes::paper::CorridorTransfer<apes::methods::ApesH10> t(c, E::transfer_task("sparse-2"),
                                                          &stage1());
  // The same weights as the stage-1 checkpoint's pi_h.params: identical logits on random input.
  apes::HighLevelNet<apes::HighLevel<apes::methods::Latent, apes::igf::Full<24>>, E> h(
      [] {
        apes::ModuleConfig m;
        m.hidden.assign(stage1().high_hidden.begin(), stage1().high_hidden.end());
        return m;
      }(),
      *std::make_unique<apes::Rng>(99), "pi_h");
  apes::nn::load_parameters(stage1().checkpoint / "pi_h.params", h.all_parameters());
  apes::Rng rng(5);
  apes::MatrixR x(3, h.input_size);
  for (apes::Index i = 0; i < x.size(); ++i) x.data()[i] = apes::Real(rng.uniform());
  decltype(h)::Workspace ws, ws2;
  const apes::MatrixR want = h.forward(x, ws);
  const apes::MatrixR got = t.policy().high().forward(x, ws2);
  CHECK((got - want).cwiseAbs().maxCoeff() < 1e-6);
  using R = apes::paper::CorridorTransfer<apes::methods::RecSac>;
  CHECK_THROWS_WITH(R(c, E::transfer_task("sparse-2"), &stage1()),
                    Catch::Contains("no high level"));
  using H = apes::paper::CorridorTransfer<apes::methods::HierRecSac>;
  CHECK_THROWS_WITH(H(c, E::transfer_task("sparse-2"), nullptr), Catch::Contains("--from"));
}
