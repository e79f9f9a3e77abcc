#include <Eigen/Core>
#include <catch2/catch.hpp>
#include <vector>

#include "apes/algo/sac.hpp"
#include "apes/env/pendulum.hpp"

using apes::Pendulum;
using apes::Rng;
using apes::algo::Sac;

TEST_CASE("The transition replay is a ring buffer that samples stored transitions") {
  apes::algo::TransitionReplay<float> replay(3, 2, 1);
  for (int i = 0; i < 5; ++i) {
    const float o[2] = {float(i), float(-i)}, a[1] = {float(i) / 10}, n[2] = {float(i + 1), 0};
    replay.add(o, a, float(100 + i), n, i == 4);
  }
  CHECK(replay.size() == 3);
  apes::MatrixR obs, act, rew, next, term;
  Rng rng(1);
  replay.sample(50, rng, obs, act, rew, next, term);
  REQUIRE(obs.rows() == 50);
  bool saw_newest = false;
  for (apes::Index k = 0; k < 50; ++k) {
    const int i = int(obs(k, 0));
    CHECK(i >= 2);  // transitions 0 and 1 were overwritten
    CHECK(obs(k, 1) == float(-i));
    CHECK(rew(k, 0) == float(100 + i));
    CHECK(act(k, 0) == Approx(i / 10.0));
    CHECK(next(k, 0) == float(i + 1));
    CHECK(term(k, 0) == (i == 4 ? 1.0f : 0.0f));
    saw_newest = saw_newest || i == 4;
  }
  CHECK(saw_newest);
}

TEST_CASE("SAC runs are reproducible from the seed and use target entropy minus the action size") {
  Eigen::setNbThreads(1);
  auto run = [](std::uint64_t seed) {
    Rng rng(seed);
    Pendulum env;
    auto cfg = apes::algo::pendulum_sac_config();
    Sac<Pendulum> sac(cfg, rng);
    CHECK(sac.target_entropy() == -1.0);
    sac.train(env, 300, rng);
    CHECK(sac.updates() == 200);
    CHECK(sac.env_steps() == 300);
    CHECK(sac.episodes() == 1);
    return sac.last_stats().critic_loss;
  };
  const double a = run(7), b = run(7), c = run(8);
  CHECK(a == b);
  CHECK(a != c);
}

TEST_CASE("SAC on Pendulum improves clearly over random actions within 6000 env steps") {
  Eigen::setNbThreads(1);
  Rng rng(0);
  Pendulum env, eval_env;
  Sac<Pendulum> sac(apes::algo::pendulum_sac_config(), rng);
  sac.train(env, 6000, rng);
  Rng eval_rng(0, 1), random_rng(0, 1);
  const auto trained = sac.evaluate(eval_env, 10, eval_rng);
  const auto random = apes::evaluate(eval_env, apes::uniform_policy<Pendulum>(), random_rng, 10);
  INFO("trained " << trained.mean() << ", random " << random.mean());
  CHECK(random.mean() < -900);
  CHECK(trained.mean() > random.mean() + 300);
  CHECK(sac.alpha() < 0.5);  // the temperature fell from 1 as the policy's entropy dropped
}
