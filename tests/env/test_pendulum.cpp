#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "apes/env.hpp"

// Reference numbers computed by hand from Gym's pendulum.py (g = 10, m = l = 1, dt = 0.05):
//   thdot' = thdot + (3g/(2l) sin th + 3/(m l^2) u) dt,  th' = th + thdot' dt,
//   reward = -(normalize(th)^2 + 0.1 thdot^2 + 0.001 u^2).

TEST_CASE("one pendulum step matches the hand-computed Gym numbers") {
  apes::Pendulum env;
  env.set_state(1.0, 0.5);
  const auto s = env.step({0.5f});  // torque u = 2 * 0.5 = 1
  // cost = 1 + 0.1 * 0.25 + 0.001 * 1 = 1.026
  CHECK(s.reward == Approx(-1.026).epsilon(1e-6));
  // thdot' = 0.5 + (15 sin 1 + 3) * 0.05 = 1.2811032386
  CHECK(env.theta_dot() == Approx(1.2811032386059225).epsilon(1e-12));
  // th' = 1 + 1.2811032386 * 0.05 = 1.0640551619
  CHECK(env.theta() == Approx(1.064055161930296).epsilon(1e-12));
  CHECK(s.observation[0] == Approx(0.48533052923081726).epsilon(1e-6));
  CHECK(s.observation[1] == Approx(0.8743307597222775).epsilon(1e-6));
  CHECK(s.observation[2] == Approx(1.2811032386059225).epsilon(1e-6));
  CHECK_FALSE(s.terminated);
  CHECK_FALSE(s.truncated);
}

TEST_CASE("the pendulum clips torque and speed and normalises the angle in the cost") {
  apes::Pendulum env;
  env.set_state(4.0, -7.9);
  const auto s = env.step({-3.0f});  // clipped to a = -1, u = -2
  // normalize(4) = 4 - 2 pi = -2.2831853; cost = 5.2129 + 6.241 + 0.004 = 11.4579351
  CHECK(s.reward == Approx(-11.457935146920741).epsilon(1e-6));
  // thdot' = -7.9 + (15 sin 4 - 6) * 0.05 = -8.7676 -> clipped to -8; th' = 4 - 0.4
  CHECK(env.theta_dot() == -8.0);
  CHECK(env.theta() == Approx(3.6).epsilon(1e-12));
  CHECK(apes::Pendulum::torque(-3.0f) == -2.0);
  CHECK(apes::Pendulum::torque(0.25f) == 0.5);
  CHECK(apes::Pendulum::torque(std::nanf("")) == 0.0);
  CHECK(apes::Pendulum::angle_normalize(-4.0) == Approx(-4.0 + 2 * std::numbers::pi));
  CHECK(apes::Pendulum::angle_normalize(std::numbers::pi / 2) == Approx(std::numbers::pi / 2));
}

TEST_CASE("pendulum episodes start in Gym's initial box and are truncated at 200 steps") {
  apes::Pendulum env;
  apes::Rng rng(4);
  double th_lo = 10, th_hi = -10, w_lo = 10, w_hi = -10;
  for (int e = 0; e < 500; ++e) {
    const auto o = env.reset(rng);
    CHECK(o[0] * o[0] + o[1] * o[1] == Approx(1.0f));
    th_lo = std::min(th_lo, env.theta());
    th_hi = std::max(th_hi, env.theta());
    w_lo = std::min(w_lo, env.theta_dot());
    w_hi = std::max(w_hi, env.theta_dot());
  }
  CHECK(th_lo >= -std::numbers::pi);
  CHECK(th_hi <= std::numbers::pi);
  CHECK(th_lo < -3.0);
  CHECK(th_hi > 3.0);
  CHECK(w_lo >= -1.0);
  CHECK(w_hi <= 1.0);
  CHECK(w_lo < -0.9);
  CHECK(w_hi > 0.9);
  const auto r = apes::rollout(env, apes::uniform_policy<apes::Pendulum>(), rng);
  CHECK(r.length == 200);
  CHECK(r.truncated);
  CHECK_FALSE(r.terminated);
}

TEST_CASE("the scripted swing-up expert balances the pendulum from any start") {
  apes::Pendulum env;
  apes::Rng rng(8);
  const auto expert = apes::evaluate(env, apes::expert_policy(env), rng, 200);
  const auto random = apes::evaluate(env, apes::uniform_policy<apes::Pendulum>(), rng, 200);
  CHECK(expert.mean() > -250.0);  // a trained SAC agent scores about -150
  CHECK(random.mean() < -900.0);
  // From hanging down at rest it swings up and ends upright.
  env.set_state(std::numbers::pi, 0.0);
  for (int t = 0; t < 200; ++t) env.step(env.expert_action(rng));
  CHECK(std::abs(apes::Pendulum::angle_normalize(env.theta())) < 0.05);
  CHECK(std::abs(env.theta_dot()) < 0.1);
}
