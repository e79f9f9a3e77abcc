#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "apes/algo/critic.hpp"

using apes::Index;
using apes::Matrix;
using apes::algo::CriticConfig;
using apes::algo::DoubleCritic;
using M = Matrix<float>;

namespace {

// A deterministic chain of 4 states (one-hot inputs) and one action (0): every step pays 1, the
// step from state 3 terminates. Q(s) = (1 - gamma^(4 - s)) / (1 - gamma).
constexpr double kGamma = 0.9;
double true_q(Index s) { return (1 - std::pow(kGamma, double(4 - s))) / (1 - kGamma); }

M chain_inputs() {
  M xa = M::Zero(4, 5);
  for (Index s = 0; s < 4; ++s) xa(s, s) = 1;
  return xa;
}

}  // namespace

TEST_CASE("The double critic learns the Q values of a deterministic chain from TD targets") {
  apes::Rng rng(11);
  DoubleCritic<float> critic(4, 1, CriticConfig{.hidden = {32, 32}, .lr = 3e-3, .tau = 0.05}, rng);
  const M xa = chain_inputs();
  M next_min, y(4, 1), mask = M::Ones(4, 1);
  float loss = 0;
  for (int it = 0; it < 3000; ++it) {
    critic.target_min(xa, next_min);  // row s holds min Q'(s, 0)
    for (Index s = 0; s < 4; ++s) y(s, 0) = float(1 + (s == 3 ? 0.0 : kGamma * next_min(s + 1, 0)));
    loss = critic.update(xa, y, mask);
    critic.update_targets();
  }
  CHECK(loss < 1e-3f);
  const M q1 = critic.online(0).predict(xa), q2 = critic.online(1).predict(xa);
  for (Index s = 0; s < 4; ++s) {
    CHECK(q1(s, 0) == Approx(true_q(s)).margin(0.05));
    CHECK(q2(s, 0) == Approx(true_q(s)).margin(0.05));
  }
}

TEST_CASE("The double critic learns the chain from masked Retrace targets over padded episodes") {
  apes::Rng rng(12);
  DoubleCritic<float> critic(4, 1, CriticConfig{.hidden = {32, 32}, .lr = 3e-3, .tau = 0.05}, rng);
  // Episode 0 starts in state 0 (4 steps), episode 1 in state 2 (2 steps, then 2 padded steps
  // whose inputs claim to be state 0 with a huge reward: they must be masked out).
  const Index B = 2, T = 4;
  M xa = M::Zero(B * T, 5);
  for (Index t = 0; t < 4; ++t) xa(t, t) = 1;
  xa(4, 2) = xa(5, 3) = 1;
  xa(6, 0) = xa(7, 0) = 1;
  std::vector<Index> len{4, 2};
  bool term[2] = {true, true};
  M reward = M::Ones(B, T);
  reward(1, 2) = reward(1, 3) = 100;
  const M log_ratio = M::Zero(B, T);
  M mask, q[2], value[2], y, scratch, c;
  apes::algo::valid_mask(std::span<const Index>(len), T, mask);
  for (int it = 0; it < 2000; ++it) {
    const auto tq = critic.target_q(xa);
    for (int i = 0; i < 2; ++i) {
      q[i] = Eigen::Map<const M>(tq[std::size_t(i)]->data(), B, T);
      value[i].setZero(B, T + 1);
      value[i].leftCols(T) = q[i];  // one action: E_pi Q'(x, .) = Q'(x, 0)
    }
    apes::algo::RetraceInputs<float> in1{reward,    q[0], value[0],
                                         log_ratio, len,  std::span<const bool>(term, 2)};
    apes::algo::RetraceInputs<float> in2{reward,    q[1], value[1],
                                         log_ratio, len,  std::span<const bool>(term, 2)};
    apes::algo::double_retrace_targets(in1, in2, kGamma, 1.0, y, scratch, c);
    critic.update(xa, y, mask);
    critic.update_targets();
  }
  const M q1 = critic.online(0).predict(chain_inputs());
  for (Index s = 0; s < 4; ++s) CHECK(q1(s, 0) == Approx(true_q(s)).margin(0.05));
}

TEST_CASE("Polyak averaging moves the target critics by tau towards the online ones") {
  apes::Rng rng(13);
  DoubleCritic<float> critic(2, 1, CriticConfig{.hidden = {8}, .lr = 1e-2, .tau = 0.25}, rng);
  const M xa = M::Random(6, 3);
  const M y = M::Constant(6, 1, 5.0f), mask = M::Ones(6, 1);
  const float w_target = critic.target(0).layers()[0].weight.value(0, 0);
  critic.update(xa, y, mask);
  const float w_online = critic.online(0).layers()[0].weight.value(0, 0);
  CHECK(w_online != w_target);
  critic.update_targets();
  CHECK(critic.target(0).layers()[0].weight.value(0, 0) ==
        Approx(0.75f * w_target + 0.25f * w_online));
  CHECK_THROWS(critic.update(xa, M::Ones(5, 1), mask));
}

TEST_CASE("The fixed-parameter critic path matches the online Q values and leaves weights alone") {
  apes::Rng rng(14);
  DoubleCritic<float> critic(3, 2, CriticConfig{.hidden = {16, 16}}, rng);
  const M xa = M::Random(7, 5);
  apes::ad::Tape<float> t2;
  M gx;
  const auto xv = t2.leaf(xa, gx);
  const auto q = critic.q_fixed(t2, xv);
  const M ref = critic.online(1).predict(xa);
  for (apes::Index i = 0; i < 7; ++i) CHECK(q[1].value()(i, 0) == Approx(ref(i, 0)));
  t2.backward(apes::ad::sum(q[0]));
  CHECK(gx.norm() > 0);
  for (auto* p : critic.parameters()) CHECK(p->grad.norm() == 0);
}

TEST_CASE("latent_q equals full forward passes at each action") {
  apes::Rng rng(11);
  apes::algo::DoubleCritic<float> critic(6, 2, {{16, 8}, 1e-3, 0.5}, rng);
  // Move the targets away from the online networks so both sets are distinct.
  for (auto* p : critic.parameters()) p->value.array() += 0.1f;
  const apes::Index n = 7;
  apes::MatrixR x(n, 6);
  for (apes::Index i = 0; i < x.size(); ++i) x.data()[i] = float(rng.normal());
  std::vector<apes::MatrixR> actions(3, apes::MatrixR(n, 2));
  for (auto& a : actions)
    for (apes::Index i = 0; i < a.size(); ++i) a.data()[i] = float(rng.uniform(-1, 1));
  for (bool target : {false, true}) {
    std::array<apes::MatrixR, 2> out;
    critic.latent_q(target, x, std::span<const apes::MatrixR>(actions), out);
    for (std::size_t z = 0; z < actions.size(); ++z) {
      apes::MatrixR xa(n, 8);
      xa << x, actions[z];
      for (std::size_t i = 0; i < 2; ++i) {
        const apes::MatrixR full = (target ? critic.target(i) : critic.online(i)).predict(xa);
        for (apes::Index r = 0; r < n; ++r)
          CHECK(out[i](r, apes::Index(z)) == Approx(full(r, 0)).epsilon(1e-4).margin(1e-5));
      }
    }
  }
}

TEST_CASE(
    "A non-finite critic loss skips the step, and the gradient norm is reported and clipped") {
  apes::Rng rng(13);
  DoubleCritic<float> critic(4, 1, CriticConfig{.hidden = {8}, .lr = 1e-2, .grad_clip = 1e-3}, rng);
  const M xa = chain_inputs(), mask = M::Ones(4, 1);
  M y = M::Constant(4, 1, 100.0f);
  critic.update(xa, y, mask);
  const double norm = critic.last_grad_norm();
  CHECK(std::isfinite(norm));
  CHECK(norm > 1e-3);  // the norm before clipping
  double clipped = 0;  // the gradients the step used: clipped to 1e-3
  for (const auto* p : critic.parameters()) clipped += p->grad.cast<double>().squaredNorm();
  CHECK(std::sqrt(clipped) == Approx(1e-3).epsilon(1e-3));
  const M before = critic.online(0).parameters().front()->value;
  const auto steps = critic.optimizer().steps();
  y(0, 0) = NAN;
  CHECK(std::isnan(critic.update(xa, y, mask)));
  CHECK(std::isnan(critic.last_grad_norm()));
  CHECK(critic.optimizer().steps() == steps);  // no step
  CHECK((critic.online(0).parameters().front()->value - before).cwiseAbs().maxCoeff() == 0);
}
