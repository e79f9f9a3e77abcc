#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "apes/autodiff.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/igf.hpp"

namespace {

using E = apes::CorridorMaze<>;
using apes::InputDim;
using apes::InputPart;
namespace igf = apes::igf;

template <class B>
concept CanAttend = requires {
  typename igf::Attention<B>;
};

// A short stored episode: the expert of source task (0, 1) for 5 steps.
struct Episode {
  std::vector<E::Observation> obs;
  std::vector<E::Action> actions;
  std::array<apes::Real, E::task_dim> task{};
};

Episode expert_episode(std::size_t steps) {
  E env(E::source_tasks()[0]);
  apes::Rng rng(3);
  Episode ep;
  ep.obs.push_back(env.reset(rng));
  ep.task = env.task_one_hot();
  for (std::size_t t = 0; t < steps; ++t) {
    ep.actions.push_back(env.expert_action(rng));
    ep.obs.push_back(env.step(ep.actions.back()).observation);
  }
  return ep;
}

}  // namespace

TEST_CASE("information gating functions have the paper's input sizes on CorridorMaze") {
  STATIC_REQUIRE(igf::input_size_v<igf::None, E> == 0);
  STATIC_REQUIRE(igf::input_size_v<igf::State, E> == 5);
  STATIC_REQUIRE(igf::input_size_v<igf::History<1>, E> == 7);  // s_t, a_{t-1}, its flag
  STATIC_REQUIRE(igf::input_size_v<igf::History<20>, E> == 140);
  STATIC_REQUIRE(igf::input_size_v<igf::Attention<igf::History<20>>, E> == 140);
  STATIC_REQUIRE(igf::input_size_v<igf::Full<24>, E> == 24 * 7 + E::task_dim);
  CHECK(igf::name<igf::Attention<igf::History<20>>>() == "attention(h20)");
  CHECK(igf::hard_mask_entropy_log10<igf::State, E>() == Approx(std::log10(5.0)));
  CHECK(igf::hard_mask_entropy_log10<igf::History<20>, E>() == Approx(std::log10(140.0)));
}

TEST_CASE("layouts name every dimension with its part, component and lag") {
  constexpr auto s = igf::Input<igf::State, E>::layout();
  CHECK(s[3] == InputDim{InputPart::observation, 3, 0});
  constexpr auto h1 = igf::Input<igf::History<1>, E>::layout();
  CHECK(h1[0] == InputDim{InputPart::observation, 0, 0});
  CHECK(h1[5] == InputDim{InputPart::action, 0, 1});
  CHECK(h1[6] == InputDim{InputPart::valid, 0, 1});
  constexpr auto h20 = igf::Input<igf::History<20>, E>::layout();
  CHECK(h20[0] == InputDim{InputPart::observation, 0, 19});  // oldest block first
  CHECK(h20[139] == InputDim{InputPart::valid, 0, 1});
  constexpr auto full = igf::Input<igf::Full<24>, E>::layout();
  CHECK(full.back() == InputDim{InputPart::task, E::task_dim - 1, 0});
  // Attention over a base keeps the base's layout.
  CHECK(igf::Input<igf::Attention<igf::History<20>>, E>::layout() == h20);
}

TEST_CASE("validity_columns lists exactly the columns whose layout names a validity flag") {
  CHECK(igf::validity_columns<igf::State, E>().empty());
  CHECK(igf::validity_columns<igf::None, E>().empty());
  const auto h1 = igf::validity_columns<igf::History<1>, E>();
  REQUIRE(h1.size() == 1);
  CHECK(h1[0] == 6);
  const auto cols = igf::validity_columns<igf::History<20>, E>();
  const auto layout = igf::Input<igf::History<20>, E>::layout();
  CHECK(cols.size() == 20);  // one flag per lag
  std::size_t next = 0;
  for (std::size_t j = 0; j < layout.size(); ++j) {
    const bool listed = next < cols.size() && cols[next] == static_cast<apes::Index>(j);
    CHECK(listed == (layout[j].part == InputPart::valid));
    if (listed) ++next;
  }
  CHECK(next == cols.size());
}

TEST_CASE("each gating function writes what its layout names for a stored episode") {
  const Episode ep = expert_episode(5);
  const std::size_t t = 3;
  std::array<apes::Real, 7> h1{};
  igf::Input<igf::History<1>, E>::write(t, ep.obs, ep.actions, ep.task, h1);
  for (std::size_t i = 0; i < 5; ++i) CHECK(h1[i] == ep.obs[t][i]);
  CHECK(h1[5] == ep.actions[t - 1][0]);
  CHECK(h1[6] == 1);
  std::array<apes::Real, 5> s{};
  igf::Input<igf::State, E>::write(t, ep.obs, ep.actions, ep.task, s);
  for (std::size_t i = 0; i < 5; ++i) CHECK(s[i] == ep.obs[t][i]);
  std::array<apes::Real, igf::input_size_v<igf::Full<24>, E>> full{};
  igf::Input<igf::Full<24>, E>::write(t, ep.obs, ep.actions, ep.task, full);
  const auto layout = igf::Input<igf::Full<24>, E>::layout();
  for (std::size_t i = 0; i < full.size(); ++i) {
    const InputDim d = layout[i];
    if (d.part == InputPart::task) {
      CHECK(full[i] == ep.task[d.component]);
    } else if (d.part == InputPart::observation) {
      CHECK(full[i] == (d.lag <= t ? ep.obs[t - d.lag][d.component] : 0));
    } else if (d.part == InputPart::action) {
      CHECK(full[i] == (d.lag <= t ? ep.actions[t - d.lag][d.component] : 0));
    } else {
      CHECK(full[i] == (d.lag <= t ? 1 : 0));
    }
  }
  using StateInput = igf::Input<igf::State, E>;
  CHECK_THROWS_AS(StateInput::write(6, ep.obs, ep.actions, ep.task, s), apes::Error);
}

TEST_CASE("invalid gating functions are rejected at compile time") {
  STATIC_REQUIRE(CanAttend<igf::History<20>>);
  STATIC_REQUIRE(CanAttend<igf::State>);
  STATIC_REQUIRE(!CanAttend<igf::None>);
  STATIC_REQUIRE(!CanAttend<igf::Attention<igf::State>>);
  STATIC_REQUIRE(!CanAttend<int>);
  STATIC_REQUIRE(igf::Igf<igf::Attention<igf::History<1>>>);
  STATIC_REQUIRE(!igf::Igf<double>);
  // Reused modules may not see the task id (appendix D.1).
  STATIC_REQUIRE(igf::Reusable<igf::History<20>>);
  STATIC_REQUIRE(igf::Reusable<igf::Attention<igf::History<20>>>);
  STATIC_REQUIRE(igf::Reusable<igf::None>);
  STATIC_REQUIRE(!igf::Reusable<igf::Full<24>>);
  STATIC_REQUIRE(!igf::Reusable<igf::Attention<igf::Full<24>>>);
}

TEST_CASE("a uniform attention mask is the identity with the entropy of the uniform") {
  igf::Mask<double> mask(6);
  apes::Matrix<double> x = apes::Matrix<double>::Random(3, 6);
  apes::Matrix<double> y = x;
  mask.apply_inplace(y);
  CHECK((y - x).cwiseAbs().maxCoeff() == 0);
  CHECK(mask.entropy_nats() == Approx(std::log(6.0)));
  CHECK(mask.entropy_log10() == Approx(std::log10(6.0)));
  apes::ad::Tape<double> tape;
  CHECK(mask.entropy(tape).value()(0, 0) == Approx(std::log(6.0)));
}

TEST_CASE("mask weights lie between 0 and 1 with the largest exactly 1 and follow softmax ratios") {
  igf::Mask<double> mask(4);
  mask.parameter().value << 0.5, 3.0, -2.0, 1.0;
  const apes::Matrix<double> w = mask.weights();
  CHECK(w.maxCoeff() == 1.0);
  CHECK(w.minCoeff() >= 0.0);
  CHECK(w(0, 1) == 1.0);
  const apes::Matrix<double> p = mask.probabilities();
  CHECK(p.sum() == Approx(1.0));
  CHECK(w(0, 0) / w(0, 3) == Approx(p(0, 0) / p(0, 3)));
  CHECK(mask.entropy_log10() < std::log10(4.0));
  // tape and tape-free agree
  apes::Matrix<double> x = apes::Matrix<double>::Random(5, 4);
  apes::ad::Tape<double> tape;
  const auto y = mask.apply(tape, tape.constant(x));
  apes::Matrix<double> z = x;
  mask.apply_inplace(z);
  CHECK((y.value() - z).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(mask.entropy(tape).value()(0, 0) == Approx(mask.entropy_nats()));
  apes::ad::Tape<double> t2;
  CHECK_THROWS_AS(mask.apply(t2, t2.constant(apes::Matrix<double>::Zero(2, 3))), apes::Error);
}

TEST_CASE("gradients of the masked input and of the mask entropy match central differences") {
  igf::Mask<double> mask(5);
  mask.parameter().value << 0.3, -0.7, 1.2, 0.1, -0.4;  // argmax 2, away from ties
  apes::Matrix<double> x = apes::Matrix<double>::Random(4, 5);
  apes::Matrix<double> c = apes::Matrix<double>::Random(4, 5);
  auto& p = mask.parameter();
  const double err = apes::ad::gradcheck(
      [&](apes::ad::Tape<double>& t) {
        const auto y = mask.apply(t, t.constant(x));
        return apes::ad::sum(y * t.constant(c)) + mask.entropy(t) * 0.7;
      },
      {apes::ad::GradcheckInput{&p.value, &p.grad}});
  CHECK(err < 1e-6);
  // The argmax dimension's own weight is constant 1: its gradient comes only through the others.
  mask.parameter().zero_grad();
  apes::ad::Tape<double> tape;
  tape.backward(apes::ad::sum(mask.weights(tape)));
  const auto w = mask.weights();
  CHECK(mask.parameter().grad(0, 0) == Approx(w(0, 0)));
  CHECK(mask.parameter().grad(0, 2) == Approx(1.0 - w.sum()));
}

TEST_CASE("a mask's excluded dimensions weigh 0 in every form and never move") {
  // Dimensions 1 and 3 are outside the support: the mask over the rest is a mask over 3 inputs.
  const std::vector<bool> excluded = {false, true, false, true, false};
  const apes::Matrix<double> l = (apes::Matrix<double>(1, 5) << 0.5, 9.0, -1.0, 4.0, 2.0).finished();
  const apes::Matrix<double> kept = (apes::Matrix<double>(1, 3) << 0.5, -1.0, 2.0).finished();
  const apes::Matrix<double> x = apes::Matrix<double>::Random(4, 5);
  for (auto form : {igf::MaskForm::Rescaled, igf::MaskForm::Softmax, igf::MaskForm::Sigmoid}) {
    CAPTURE(igf::to_string(form));
    igf::Mask<double> mask(5, "m", form, excluded), inside(3, "in", form);
    CHECK(mask.support_size() == 3);
    CHECK(mask.entropy_log10() == Approx(std::log10(3.0)));  // uniform over the support
    mask.parameter().value = l;  // the excluded logits are the largest: they must not count
    inside.parameter().value = kept;
    const apes::Matrix<double> w = mask.weights(), p = mask.probabilities();
    const apes::Matrix<double> w_in = inside.weights(), p_in = inside.probabilities();
    CHECK(w(0, 1) == 0);
    CHECK(w(0, 3) == 0);
    CHECK(p(0, 1) == 0);
    CHECK(p(0, 3) == 0);
    for (int j : {0, 2, 4}) {
      const int k = j / 2;
      CHECK(w(0, j) == Approx(w_in(0, k)));
      CHECK(p(0, j) == Approx(p_in(0, k)));
    }
    CHECK(mask.entropy_nats() == Approx(inside.entropy_nats()));
    apes::ad::Tape<double> tape;
    const auto y = mask.apply(tape, tape.constant(x));
    apes::Matrix<double> z = x;
    mask.apply_inplace(z);
    CHECK((y.value() - z).cwiseAbs().maxCoeff() < 1e-12);
    CHECK(z.col(1).cwiseAbs().maxCoeff() == 0);
    CHECK(mask.entropy(tape).value()(0, 0) == Approx(inside.entropy_nats()));
    // No gradient reaches an excluded logit, from the input or from the entropy; the others'
    // gradients are finite and match central differences.
    mask.parameter().zero_grad();
    const apes::Matrix<double> c = apes::Matrix<double>::Random(4, 5);
    apes::ad::Tape<double> t2;
    t2.backward(apes::ad::sum(mask.apply(t2, t2.constant(x)) * t2.constant(c)) +
                mask.entropy(t2) * 0.7);
    CHECK(mask.parameter().grad(0, 1) == 0);
    CHECK(mask.parameter().grad(0, 3) == 0);
    CHECK(mask.parameter().grad.allFinite());
    auto& prm = mask.parameter();
    const double err = apes::ad::gradcheck(
        [&](apes::ad::Tape<double>& t) {
          return apes::ad::sum(mask.apply(t, t.constant(x)) * t.constant(c)) +
                 mask.entropy(t) * 0.7;
        },
        {apes::ad::GradcheckInput{&prm.value, &prm.grad}});
    CHECK(err < 1e-6);
  }
  CHECK_THROWS_AS(igf::Mask<double>(3, "m", igf::MaskForm::Rescaled, {true, true, true}),
                  apes::Error);
  CHECK_THROWS_AS(igf::Mask<double>(3, "m", igf::MaskForm::Rescaled, {true, false}), apes::Error);
}

TEST_CASE("the softmax and sigmoid mask forms apply softmax(l) and sigmoid(l), H over softmax(l)") {
  CHECK(igf::mask_form("softmax") == igf::MaskForm::Softmax);
  CHECK(std::string(igf::to_string(igf::mask_form("sigmoid"))) == "sigmoid");
  CHECK_THROWS_AS(igf::mask_form("hard"), apes::Error);
  const apes::Matrix<double> l = (apes::Matrix<double>(1, 4) << 0.5, 3.0, -2.0, 1.0).finished();
  apes::Matrix<double> softmax = l.array().exp().matrix();
  softmax /= softmax.sum();
  const apes::Matrix<double> sigmoid = (1.0 / (1.0 + (-l.array()).exp())).matrix();
  apes::Matrix<double> x = apes::Matrix<double>::Random(5, 4);
  for (auto [form, expected] : {std::pair{igf::MaskForm::Softmax, softmax},
                                std::pair{igf::MaskForm::Sigmoid, sigmoid}}) {
    igf::Mask<double> mask(4, "m", form);
    CHECK(mask.form() == form);
    // uniform at the initialisation: 1/dim (softmax) or 1/2 (sigmoid) on every dimension
    CHECK(mask.weights()(0, 2) == Approx(form == igf::MaskForm::Softmax ? 0.25 : 0.5));
    mask.parameter().value = l;
    CHECK((mask.weights() - expected).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((mask.probabilities() - softmax).cwiseAbs().maxCoeff() < 1e-12);
    apes::ad::Tape<double> tape;
    const auto y = mask.apply(tape, tape.constant(x));
    apes::Matrix<double> z = x;
    mask.apply_inplace(z);
    CHECK((y.value() - z).cwiseAbs().maxCoeff() < 1e-12);
    CHECK((z - x * expected.asDiagonal()).cwiseAbs().maxCoeff() < 1e-12);
    CHECK(mask.entropy(tape).value()(0, 0) == Approx(mask.entropy_nats()));
    // gradients through the form
    apes::Matrix<double> c = apes::Matrix<double>::Random(5, 4);
    auto& p = mask.parameter();
    const double err = apes::ad::gradcheck(
        [&](apes::ad::Tape<double>& t) {
          return apes::ad::sum(mask.apply(t, t.constant(x)) * t.constant(c)) +
                 mask.entropy(t) * 0.7;
        },
        {apes::ad::GradcheckInput{&p.value, &p.grad}});
    CHECK(err < 1e-6);
  }
}
