#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <string>

#include "apes/env/concepts.hpp"
#include "apes/stack.hpp"

using apes::Real;
using apes::Rng;
using apes::stack::Stack;

static_assert(apes::Environment<Stack>);
static_assert(apes::ExpertEnvironment<Stack>);
static_assert(apes::TaskEnvironment<Stack>);
static_assert(apes::HasSuccess<Stack>);
static_assert(std::copy_constructible<Stack>);
static_assert(Stack::obs_dim == 29 && Stack::action_dim == 4);
static_assert(apes::proprioceptive_count_v<Stack> == 5);

namespace {

// Moves a block to `at` (upright, at rest).
void place_block(Stack& env, int i, const btVector3& at) {
  btRigidBody& b = env.scene().block(i);
  b.setCenterOfMassTransform(btTransform(btQuaternion::getIdentity(), at));
  b.setLinearVelocity(btVector3(0, 0, 0));
  b.setAngularVelocity(btVector3(0, 0, 0));
}

// One step towards a TCP target (dead-beat action, clipped) with a gripper command.
apes::StepResult<Stack::obs_dim> move_to(Stack& env, const btVector3& target, Real grip) {
  const btVector3 g = env.scene().tcp();
  Stack::Action a{};
  for (int c = 0; c < 3; ++c)
    a[static_cast<std::size_t>(c)] =
        static_cast<Real>(std::clamp((target[c] - g[c]) / apes::stack::kStep, -1.0, 1.0));
  a[3] = grip;
  return env.step(a);
}

/// Above block 0 at the carry height, down to 1 cm below its centre with open fingers, then one
/// step with the gripper command `grip` (-1 closes on the block).
void grasp_block_0(Stack& env, Real grip) {
  const btVector3 p0 = apes::stack::block_start(0);
  const btScalar carry = static_cast<btScalar>(apes::stack::kStartHeight);
  for (int t = 0; t < 4; ++t) move_to(env, btVector3(p0.x(), p0.y(), carry), 1);
  for (int t = 0; t < 6; ++t) move_to(env, p0 - btVector3(0, 0, 0.01f), 1);
  move_to(env, p0 - btVector3(0, 0, 0.01f), grip);
}

}  // namespace

TEST_CASE("stack task catalogue has six heavier-below pairs and blocks-4") {
  const auto src = Stack::source_tasks();
  REQUIRE(src.size() == 6);
  for (std::size_t i = 0; i < src.size(); ++i) {
    CHECK(src[i].length == 2);
    CHECK(src[i].order[0] < src[i].order[1]);  // block 0 is the heaviest: lower index is heavier
    CHECK(src[i].horizon == 35);
    CHECK(src[i].id == static_cast<int>(i));
  }
  for (std::size_t b = 0; b + 1 < apes::stack::kBlockMass.size(); ++b)
    CHECK(apes::stack::kBlockMass[b] > apes::stack::kBlockMass[b + 1]);
  const auto t = Stack::transfer_task("blocks-4");
  CHECK(t.length == 4);
  CHECK(t.horizon == 65);
  CHECK(Stack::task_name(t) == "blocks-4");
  CHECK_THROWS_AS(Stack::transfer_task("blocks-5"), apes::Error);
  Stack env(t);
  const auto k = env.task_one_hot();
  CHECK(k[6] == 1);
  CHECK(std::count(k.begin(), k.end(), Real{1}) == 1);
}

TEST_CASE("stack starts with the gripper over the pad and the blocks around it") {
  Stack env;
  Rng rng(1);
  const auto o = env.reset(rng);
  CHECK(o[0] == Approx(0).margin(1e-3));
  CHECK(o[1] == Approx(0).margin(1e-3));
  CHECK(o[2] == Approx(apes::stack::kStartHeight).margin(1e-3));
  CHECK(o[3] == Approx(apes::stack::kFingerMax).margin(1e-4));
  for (int i = 0; i < 4; ++i) {
    const std::size_t p = static_cast<std::size_t>(5 + 3 * i);
    const std::size_t r = static_cast<std::size_t>(17 + 3 * i);
    CHECK(std::hypot(o[p], o[p + 1]) == Approx(apes::stack::kBlockRadius).margin(1e-4));
    CHECK(o[p + 2] == Approx(apes::stack::kBlockHalf).margin(1e-4));
    for (std::size_t c = 0; c < 3; ++c) CHECK(o[r + c] == Approx(o[p + c] - o[c]).margin(1e-6));
  }
}

TEST_CASE("stack IK Jacobian matches finite differences of the TCP") {
  apes::stack::PandaIk ik(apes::stack::kArmBase);
  apes::stack::PandaIk::Joints q;
  for (int i = 0; i < 7; ++i) q[i] = apes::stack::kPandaReady[static_cast<std::size_t>(i)] + 0.1;
  ik.set_joints(q);
  const auto jac = ik.jacobian();
  const double h = 1e-3;
  for (int j = 0; j < 7; ++j) {
    auto qp = q, qm = q;
    qp[j] += h;
    qm[j] -= h;
    const btVector3 a = ik.tcp_at(qp), b = ik.tcp_at(qm);
    for (int r = 0; r < 3; ++r) CHECK(jac(r, j) == Approx((a[r] - b[r]) / (2 * h)).margin(2e-3));
  }
}

TEST_CASE("stack is deterministic from a seed") {
  auto run = [](std::uint64_t seed) {
    Stack env(Stack::source_tasks()[2]);
    Rng rng(seed);
    env.reset(rng);
    std::array<Real, Stack::obs_dim> last{};
    for (int t = 0; t < 25; ++t) last = env.step(env.expert_action(rng)).observation;
    return last;
  };
  const auto a = run(7), b = run(7), c = run(8);
  CHECK(std::memcmp(a.data(), b.data(), sizeof(a)) == 0);
  CHECK(std::memcmp(a.data(), c.data(), sizeof(a)) != 0);
  // A second episode of one environment repeats the first (reset rebuilds the world).
  Stack env(Stack::source_tasks()[2]);
  Rng r1(7);
  env.reset(r1);
  for (int t = 0; t < 10; ++t) env.step(env.expert_action(r1));
  Rng r2(7);
  env.reset(r2);
  std::array<Real, Stack::obs_dim> again{};
  for (int t = 0; t < 25; ++t) again = env.step(env.expert_action(r2)).observation;
  CHECK(std::memcmp(a.data(), again.data(), sizeof(a)) == 0);
}

TEST_CASE("stack block dropped on the table comes to rest") {
  Stack env;
  Rng rng(1);
  env.reset(rng);
  const btVector3 start = apes::stack::block_start(3);
  place_block(env, 3, start + btVector3(0, 0, 0.25f));
  for (int t = 0; t < 10; ++t) env.step({0, 0, 0, 1});
  const btRigidBody& b = env.scene().block(3);
  const btVector3 p = b.getCenterOfMassPosition();
  CHECK(p.z() == Approx(apes::stack::kBlockHalf).margin(2e-3));
  CHECK(std::hypot(p.x() - start.x(), p.y() - start.y()) < 0.01);
  CHECK(b.getLinearVelocity().length() < 0.01);
  // Still upright: its local z axis points up.
  CHECK(b.getCenterOfMassTransform().getBasis().getColumn(2).z() > 0.999);
}

TEST_CASE("stack scripted grasp lifts a block by friction and opening drops it") {
  Stack env;
  Rng rng(1);
  env.reset(rng);
  const btVector3 p0 = apes::stack::block_start(0);
  const btScalar carry = static_cast<btScalar>(apes::stack::kStartHeight);
  grasp_block_0(env, -1);  // close
  const auto f = env.scene().fingers();
  CHECK(f[0] == Approx(apes::stack::kBlockHalf).margin(2e-3));  // stopped by the block
  CHECK(f[0] == Approx(f[1]).margin(1e-3));                     // the gear keeps them together
  CHECK(env.scene().block_touches_fingers(0));
  for (int t = 0; t < 6; ++t) move_to(env, btVector3(p0.x(), p0.y(), carry), -1);
  const btVector3 held = env.scene().block_position(0);
  CHECK(held.z() > 0.2);
  CHECK(std::abs(held.z() - env.scene().tcp().z() - 0.01) < 0.01);  // rides with the gripper
  // The other blocks did not move.
  for (int i = 1; i < 4; ++i)
    CHECK((env.scene().block_position(i) - apes::stack::block_start(i)).length() < 1e-3);
  // Opening lets it fall: nothing welds it to the gripper.
  for (int t = 0; t < 3; ++t) move_to(env, btVector3(p0.x(), p0.y(), carry), 1);
  CHECK(env.scene().block_position(0).z() == Approx(apes::stack::kBlockHalf).margin(5e-3));
}

TEST_CASE("stack rewards only the next block of the order") {
  Stack env(Stack::source_tasks()[0]);  // blocks 0 then 1
  Rng rng(1);
  env.reset(rng);
  // Block 1 on the pad first: it is not the next block, no reward.
  place_block(env, 1, btVector3(0, 0, static_cast<btScalar>(apes::stack::kBlockHalf)));
  Real total = 0;
  for (int t = 0; t < 3; ++t) total += env.step({0, 0, 0, 1}).reward;
  CHECK(total == 0);
  CHECK(env.progress() == 0);
  // Block 0 on the pad and block 1 on it: two rewards, then the episode terminates.
  place_block(env, 0, btVector3(0, 0, static_cast<btScalar>(apes::stack::kBlockHalf)));
  place_block(env, 1, btVector3(0, 0, static_cast<btScalar>(3 * apes::stack::kBlockHalf)));
  bool terminated = false;
  for (int t = 0; t < 4 && !terminated; ++t) {
    const auto r = env.step({0, 0, 0, 1});
    total += r.reward;
    terminated = r.terminated;
  }
  CHECK(total == 2);
  CHECK(terminated);
  CHECK(env.success());
  CHECK_THROWS_AS(env.step({0, 0, 0, 1}), apes::Error);
}

TEST_CASE("stack noise-free expert stacks all four blocks within 65 steps") {
  apes::stack::StackConfig config;
  config.expert_noise = 0;
  Stack env(Stack::transfer_task("blocks-4"), config);
  Rng rng(3);
  env.reset(rng);
  Real ret = 0;
  bool done = false;
  while (!done) {
    const auto r = env.step(env.expert_action(rng));
    ret += r.reward;
    done = r.done();
  }
  CHECK(ret == 4);
  CHECK(env.success());
  CHECK(env.time() <= 65);
  // The stack is in the tube, in mass order.
  for (int i = 0; i < 4; ++i) CHECK(env.on_stack(i, i));
}

TEST_CASE("stack noisy expert completes a source task in most seeded episodes") {
  Stack proto(Stack::source_tasks()[5]);  // blocks 2 then 3
  Stack env(proto);                       // a copy starts at the initial state, same task
  CHECK(env.task() == proto.task());
  int ok = 0;
  const int n = 20;
  for (int e = 0; e < n; ++e) {
    Rng rng(100 + static_cast<std::uint64_t>(e));
    env.reset(rng);
    bool done = false;
    while (!done) done = env.step(env.expert_action(rng)).done();
    ok += env.success() ? 1 : 0;
  }
  CHECK(ok >= 16);  // measured: 90% over 50 episodes (docs/stack.md)
}

TEST_CASE("stack failure landing: on a level, off the tower inside the tube, or outside it") {
  using apes::stack::Failure;
  using apes::stack::landing;
  const apes::stack::StackConfig c;
  const double h = apes::stack::kBlockHalf;
  CHECK(landing(btVector3(0.01f, -0.01f, static_cast<btScalar>(h)), c) == Failure::none);
  CHECK(landing(btVector3(0, 0, static_cast<btScalar>(5 * h + 0.01)), c) == Failure::none);
  // Wedged tilted 2 cm above the pad block's top: inside the tube, on no level.
  CHECK(landing(btVector3(0, 0.01f, static_cast<btScalar>(3 * h + 0.02)), c) == Failure::off_tower);
  // On the rim, beside the tube, off the table.
  CHECK(landing(btVector3(0, 0.042f, 0.2f + static_cast<btScalar>(h)), c) == Failure::missed_tube);
  CHECK(landing(btVector3(0.09f, 0, static_cast<btScalar>(h)), c) == Failure::missed_tube);
  CHECK(apes::stack::failure_name(Failure::knocked_over) == "knocked_over");
}

TEST_CASE("stack failure monitor: a block opened away from the tube is dropped") {
  Stack env(Stack::source_tasks()[0]);
  Rng rng(1);
  env.reset(rng);
  const btVector3 p0 = apes::stack::block_start(0);
  grasp_block_0(env, -1);  // close on the block
  for (int t = 0; t < 4; ++t) move_to(env, btVector3(p0.x(), p0.y(), 0.15f), -1);
  CHECK(env.failure_events().empty());  // carried: nothing adverse yet
  for (int t = 0; t < 3; ++t) move_to(env, btVector3(p0.x(), p0.y(), 0.15f), 1);  // open there
  REQUIRE(env.failure_events().size() == 1);
  const auto& ev = env.failure_events().front();
  CHECK(ev.kind == apes::stack::Failure::dropped);
  CHECK(ev.block == 0);
  CHECK(env.failure() == apes::stack::Failure::dropped);
  CHECK(env.failure_cause() == "dropped");
  env.reset(rng);  // a new episode starts with no events
  CHECK(env.failure_events().empty());
  CHECK(env.failure() == apes::stack::Failure::timed_out);  // unfinished, nothing adverse
}

TEST_CASE("stack failure monitor: a stacked block pushed off its level is knocked over") {
  Stack env(Stack::source_tasks()[0]);  // blocks 0 then 1
  Rng rng(1);
  env.reset(rng);
  place_block(env, 0, btVector3(0, 0, static_cast<btScalar>(apes::stack::kBlockHalf)));
  for (int t = 0; t < 3; ++t) env.step({0, 0, 0, 1});
  REQUIRE(env.progress() == 1);
  CHECK(env.failure_events().empty());
  place_block(env, 0, btVector3(0.2f, 0, static_cast<btScalar>(apes::stack::kBlockHalf)));
  env.step({0, 0, 0, 1});
  REQUIRE_FALSE(env.failure_events().empty());
  CHECK(env.failure_events().front().kind == apes::stack::Failure::knocked_over);
  CHECK(env.failure_events().front().block == 0);
  CHECK(env.failure() == apes::stack::Failure::knocked_over);
}

TEST_CASE("stack expert at the paper's gain: a fixed-seed sample meets its measured rates") {
  // Regression on seeds 1000..1029 (apes_stack_measure's): blocks-4 at the default noise
  // (0.07) and source 0-1 at 0.1. Measured after issue 30 (gain 21, clipped after the noise):
  // see docs/stack.md, "Failure causes"; thresholds sit a few episodes under those rates.
  auto successes = [](const Stack::Task& task, double noise, int n) {
    apes::stack::StackConfig config;
    config.expert_noise = noise;
    Stack env(task, config);
    int ok = 0;
    for (int e = 0; e < n; ++e) {
      Rng rng(1000 + static_cast<std::uint64_t>(e));
      env.reset(rng);
      bool done = false;
      while (!done) done = env.step(env.expert_action(rng)).done();
      ok += env.success() ? 1 : 0;
      if (!env.success()) CHECK(env.failure() != apes::stack::Failure::none);
    }
    return ok;
  };
  CHECK(apes::stack::StackConfig{}.expert_gain == 21);
  CHECK(successes(Stack::transfer_task("blocks-4"), 0.07, 30) >= 26);
  CHECK(successes(Stack::source_tasks()[0], 0.1, 30) >= 27);
}

TEST_CASE("stack settings a run recorded are read back as they were set, or refused by name") {
  namespace s = apes::stack;
  s::StackConfig c{};
  REQUIRE(!s::set(c, *s::find_setting("expert_noise"), 0.05));
  REQUIRE(!s::set(c, *s::find_setting("substeps"), 12));
  const nlohmann::json run = {{"method", "apes"}, {"env_settings", s::settings_json(c)}};
  const s::StackConfig back = s::config_from_json(run, "runs/apes");
  CHECK(back.expert_noise == 0.05);
  CHECK(back.substeps == 12);
  CHECK(s::settings_json(back) == s::settings_json(c));
  // A run made on the defaults records none.
  CHECK(s::settings_json(s::config_from_json({{"method", "apes"}}, "runs/apes")) ==
        s::settings_json(s::StackConfig{}));
  const auto refused = [&](const char* key, const nlohmann::json& value) {
    nlohmann::json bad = run;
    bad["env_settings"][key] = value;
    return bad;
  };
  using Catch::Contains;
  CHECK_THROWS_WITH(
      s::config_from_json(refused("grip", 1), "runs/apes"),
      Contains("runs/apes/run.json: env_settings") && Contains("no Stack setting 'grip'"));
  CHECK_THROWS_WITH(s::config_from_json(refused("expert_noise", -1), "r"),
                    Contains("expert_noise must be at least 0"));
  CHECK_THROWS_WITH(s::config_from_json(refused("substeps", 2.5), "r"),
                    Contains("substeps must be a whole number"));
  CHECK_THROWS_WITH(s::config_from_json(refused("friction", "high"), "r"),
                    Contains("friction must be a number"));
  CHECK_THROWS_WITH(s::config_from_json(refused("block_masses", {1, 1, 1, 1}), "r"),
                    Contains("differ from this build's fixed"));
  CHECK_THROWS_WITH(s::config_from_json({{"env_settings", 3}}, "r"), Contains("must be an object"));
}
