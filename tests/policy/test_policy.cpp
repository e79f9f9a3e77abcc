#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "apes/autodiff.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/policy.hpp"

namespace {

using E = apes::CorridorMaze<>;
namespace igf = apes::igf;
using apes::Categorical;
using apes::Flat;
using apes::HighLevel;
using apes::LowLevel;
using apes::Tanh;
using M = apes::Matrix<double>;

template <class H>
concept SharedOk = requires {
  typename apes::SharedLowLevelPrior<H>;
};
template <class F>
concept FlatOk = requires {
  typename apes::FlatPrior<F>;
};
template <class H, class L>
concept OwnOk = requires {
  typename apes::OwnLowLevelPrior<H, L>;
};
template <class D, class G>
concept HighOk = requires {
  typename apes::HighLevel<D, G>;
};
template <class D, class G>
concept LowOk = requires {
  typename apes::LowLevel<D, G>;
};
template <class H, class L>
concept PolicyOk = requires {
  typename apes::policy<H, L>;
};

using Pi = apes::policy<HighLevel<Categorical<4>>, LowLevel<Tanh>>;
using PolicyNet = apes::HierarchicalPolicy<Pi, E, double>;

apes::ModuleConfig small(double log_std_max = 2) {
  apes::ModuleConfig c;
  c.hidden = {8};
  c.tanh.log_std_max = log_std_max;
  return c;
}

M random_input(apes::Index rows, apes::Index cols, apes::Rng& rng) {
  M x(rows, cols);
  for (apes::Index i = 0; i < x.size(); ++i) x.data()[i] = rng.uniform(-1, 1);
  return x;
}

double logsumexp(const std::vector<double>& v) {
  double m = -std::numeric_limits<double>::infinity();
  for (double x : v) m = std::max(m, x);
  double s = 0;
  for (double x : v) s += std::exp(x - m);
  return m + std::log(s);
}

}  // namespace

TEST_CASE("the paper's compositions are valid types") {
  STATIC_REQUIRE(PolicyOk<HighLevel<Categorical<10>>, LowLevel<Tanh>>);
  STATIC_REQUIRE(std::same_as<HighLevel<Categorical<10>>::igf, igf::Full<24>>);
  STATIC_REQUIRE(std::same_as<LowLevel<>::igf, igf::State>);
  STATIC_REQUIRE(SharedOk<HighLevel<Categorical<10>, igf::Attention<igf::History<20>>>>);
  STATIC_REQUIRE(SharedOk<HighLevel<Categorical<10>, igf::State>>);
  STATIC_REQUIRE(SharedOk<HighLevel<Categorical<10>, igf::None>>);
  STATIC_REQUIRE(OwnOk<HighLevel<Categorical<10>, igf::History<1>>, LowLevel<Tanh>>);
  STATIC_REQUIRE(FlatOk<Flat<Tanh, igf::History<1>>>);
  STATIC_REQUIRE(apes::SharedLowLevelPrior<HighLevel<Categorical<10>, igf::State>>::kl_level ==
                 apes::KlLevel::z);
  STATIC_REQUIRE(apes::FlatPrior<Flat<Tanh, igf::History<1>>>::kl_level == apes::KlLevel::a);
}

TEST_CASE("invalid compositions do not satisfy their constraints") {
  // A shared low level needs a hierarchical prior, not a flat one.
  STATIC_REQUIRE(!SharedOk<Flat<Tanh, igf::History<1>>>);
  // Reused modules see no task id (appendix D.1).
  STATIC_REQUIRE(!SharedOk<HighLevel<Categorical<10>, igf::Full<24>>>);
  STATIC_REQUIRE(!SharedOk<HighLevel<Categorical<10>, igf::Attention<igf::Full<24>>>>);
  STATIC_REQUIRE(!FlatOk<Flat<Tanh, igf::Full<24>>>);
  STATIC_REQUIRE(!LowOk<Tanh, igf::Full<24>>);
  STATIC_REQUIRE(!OwnOk<HighLevel<Categorical<10>, igf::Full<24>>, LowLevel<Tanh>>);
  // A flat prior is not a high level; a low level needs an input; distributions must fit.
  STATIC_REQUIRE(!FlatOk<HighLevel<Categorical<10>, igf::State>>);
  STATIC_REQUIRE(!LowOk<Tanh, igf::None>);
  STATIC_REQUIRE(!HighOk<Tanh, igf::State>);
  STATIC_REQUIRE(!LowOk<Categorical<10>, igf::State>);
  STATIC_REQUIRE(!PolicyOk<LowLevel<Tanh>, HighLevel<Categorical<10>>>);
  STATIC_REQUIRE(!PolicyOk<HighLevel<Categorical<10>>, Flat<Tanh, igf::State>>);
}

TEST_CASE("the hierarchical log-density is the exact mixture over latents") {
  apes::Rng rng(7);
  PolicyNet pi(small(), small(), rng, "pi");
  const M xh = random_input(3, PolicyNet::High::input_size, rng);
  const M xl = random_input(3, PolicyNet::Low::input_size, rng);
  const M u = random_input(3, 1, rng);
  PolicyNet::Workspace ws;
  const M logp = pi.log_prob(xh, xl, u, ws);
  // By hand: log sum_z softmax(l)_z N(u; mu_z, sigma_z) / (1 - tanh(u)^2).
  typename PolicyNet::High::Workspace hw;
  typename PolicyNet::Low::Workspace lw;
  const M logits = pi.high().forward(xh, hw);
  const M heads = pi.low().forward(xl, lw);
  for (apes::Index i = 0; i < 3; ++i) {
    const double lse_l = logsumexp({logits(i, 0), logits(i, 1), logits(i, 2), logits(i, 3)});
    std::vector<double> terms;
    for (int z = 0; z < 4; ++z) {
      const double mu = heads(i, z), ls = std::clamp(heads(i, 4 + z), -20.0, 2.0);
      const double r = (u(i, 0) - mu) / std::exp(ls);
      terms.push_back(logits(i, z) - lse_l - 0.5 * r * r - ls - 0.5 * std::log(2 * M_PI));
    }
    const double t = std::tanh(u(i, 0));
    CHECK(logp(i, 0) == Approx(logsumexp(terms) - std::log(1 - t * t)).epsilon(1e-9));
  }
  // tape and tape-free agree
  apes::ad::Tape<double> tape;
  const auto v = pi.log_prob(tape, xh, xl, tape.constant(u));
  CHECK((v.value() - logp).cwiseAbs().maxCoeff() < 1e-10);
}

TEST_CASE("gradients of the policy's log-density match central differences") {
  apes::Rng rng(11);
  PolicyNet pi(small(), small(), rng, "pi");
  const M xh = random_input(4, PolicyNet::High::input_size, rng);
  const M xl = random_input(4, PolicyNet::Low::input_size, rng);
  const M u = random_input(4, 1, rng);
  std::vector<apes::ad::GradcheckInput> inputs;
  for (auto* p : pi.parameters()) inputs.push_back({&p->value, &p->grad});
  const double err = apes::ad::gradcheck(
      [&](apes::ad::Tape<double>& t) {
        return apes::ad::sum(pi.log_prob(t, xh, xl, t.constant(u)));
      },
      std::span<const apes::ad::GradcheckInput>(inputs));
  CHECK(err < 1e-5);
}

TEST_CASE("an attentive high level applies its mask and passes gradients to it") {
  using H = HighLevel<Categorical<3>, igf::Attention<igf::History<2>>>;
  using Net = apes::HighLevelNet<H, E, double>;
  apes::Rng rng(5);
  Net net(small(), rng, "prior");
  STATIC_REQUIRE(Net::attentive);
  CHECK(net.mask_entropy_log10() == Approx(std::log10(double(Net::input_size))));
  net.mask().parameter().value = random_input(1, Net::input_size, rng);
  const M x = random_input(5, Net::input_size, rng);
  Net::Workspace ws;
  const M tape_free = net.forward(x, ws);
  apes::ad::Tape<double> tape;
  CHECK((net.forward(tape, x).value() - tape_free).cwiseAbs().maxCoeff() < 1e-10);
  // Masking the input by hand and running a hard twin with the same weights gives the same.
  M masked = x;
  for (apes::Index j = 0; j < x.cols(); ++j) masked.col(j) *= net.mask().weights()(0, j);
  using Hard = apes::HighLevelNet<HighLevel<Categorical<3>, igf::History<2>>, E, double>;
  apes::Rng rng2(5);
  Hard hard(small(), rng2, "prior");
  Hard::Workspace hws;
  CHECK((hard.forward(masked, hws) - tape_free).cwiseAbs().maxCoeff() < 1e-10);
  std::vector<apes::ad::GradcheckInput> inputs;
  for (auto* p : net.all_parameters()) inputs.push_back({&p->value, &p->grad});
  const double err = apes::ad::gradcheck(
      [&](apes::ad::Tape<double>& t) {
        return apes::ad::sum(apes::ad::log_softmax_rows(net.forward(t, x)) * 0.5) +
               net.mask().entropy(t);
      },
      std::span<const apes::ad::GradcheckInput>(inputs));
  CHECK(err < 1e-5);
}

TEST_CASE("a module with scaled inputs equals its raw twin on inputs scaled by the layout") {
  using G = igf::Attention<igf::History<2>>;
  using Net = apes::HighLevelNet<HighLevel<Categorical<3>, G>, E, double>;
  // CorridorMaze states its observations' bound (the corridor length); actions are in [0, 1].
  const auto scale = igf::input_scale<G, E>();
  const auto layout = igf::Input<G, E>::layout();
  for (std::size_t i = 0; i < scale.size(); ++i)
    CHECK(scale[i] == (layout[i].part == apes::InputPart::observation
                           ? apes::Real(1) / apes::Real(E::length)
                           : apes::Real(1)));
  apes::ModuleConfig scaled_config = small();
  scaled_config.scale_inputs = true;
  apes::Rng rng(5), rng2(5);
  Net scaled(scaled_config, rng, "prior"), raw(small(), rng2, "prior");
  scaled.mask().parameter().value = random_input(1, Net::input_size, rng);
  raw.mask().parameter().value = scaled.mask().parameter().value;
  const M x = random_input(5, Net::input_size, rng);
  M pre = x;
  for (apes::Index j = 0; j < x.cols(); ++j) pre.col(j) *= scale[static_cast<std::size_t>(j)];
  Net::Workspace ws, raw_ws;
  const M tape_free = scaled.forward(x, ws);
  CHECK((tape_free - raw.forward(pre, raw_ws)).cwiseAbs().maxCoeff() < 1e-12);
  apes::ad::Tape<double> tape;
  CHECK((scaled.forward(tape, x).value() - tape_free).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("a module that drops the validity flags never sees them") {
  using GA = igf::Attention<igf::History<3>>;
  using GH = igf::History<3>;
  using Att = apes::HighLevelNet<HighLevel<Categorical<3>, GA>, E, double>;
  using Hard = apes::HighLevelNet<HighLevel<Categorical<3>, GH>, E, double>;
  const auto layout = igf::Input<GH, E>::layout();
  apes::Index flags = 0;
  for (const auto& d : layout) flags += d.part == apes::InputPart::valid;
  REQUIRE(flags == 3);
  apes::ModuleConfig drop = small();
  drop.drop_validity_flags = true;
  apes::Rng rng(9), rng2(9), rng3(9), rng4(9);
  Att att(drop, rng, "prior"), att_keep(small(), rng2, "prior");
  Hard hard(drop, rng3, "h3"), hard_keep(small(), rng4, "h3");
  att.mask().parameter().value = random_input(1, Att::input_size, rng);
  att_keep.mask().parameter().value = att.mask().parameter().value;
  const M x = random_input(5, Att::input_size, rng);
  M flags_changed = x, no_flags = x;
  for (std::size_t j = 0; j < layout.size(); ++j)
    if (layout[j].part == apes::InputPart::valid) {
      flags_changed.col(static_cast<apes::Index>(j)).setConstant(7.0);
      no_flags.col(static_cast<apes::Index>(j)).setZero();
    }
  Att::Workspace ws, ws2;
  Hard::Workspace hws, hws2;
  // What the flags hold changes nothing, on the tape or off it.
  const M a = att.forward(x, ws);
  CHECK((a - att.forward(flags_changed, ws2)).cwiseAbs().maxCoeff() == 0);
  apes::ad::Tape<double> tape;
  CHECK((att.forward(tape, flags_changed).value() - a).cwiseAbs().maxCoeff() < 1e-12);
  const M h = hard.forward(x, hws);
  CHECK((h - hard.forward(flags_changed, hws2)).cwiseAbs().maxCoeff() == 0);
  // The flags weigh 0 and the mask's entropy is over the other dimensions; a fixed window's
  // H(m) counts its inputs without the flags.
  const M w = att.mask().weights();
  for (std::size_t j = 0; j < layout.size(); ++j)
    if (layout[j].part == apes::InputPart::valid) CHECK(w(0, static_cast<apes::Index>(j)) == 0);
  CHECK(att.mask().support_size() == Att::input_size - flags);
  CHECK(hard.mask_entropy_log10() ==
        Approx(std::log10(static_cast<double>(Hard::input_size - flags))));
  CHECK(hard_keep.mask_entropy_log10() ==
        Approx(std::log10(static_cast<double>(Hard::input_size))));
  // A fixed window without its flags is its twin on inputs whose flags are 0.
  CHECK((h - hard_keep.forward(no_flags, hws2)).cwiseAbs().maxCoeff() < 1e-12);
  // The parameters keep their shapes, so a checkpoint's files have the same layout.
  CHECK(att.mask().parameter().value.cols() == att_keep.mask().parameter().value.cols());
}

TEST_CASE("an input-free high level is a learnt distribution over latents") {
  using Net = apes::HighLevelNet<HighLevel<Categorical<4>, igf::None>, E, double>;
  apes::Rng rng(1);
  Net net(small(), rng, "free");
  net.parameters()[0]->value << 1, 2, 3, 4;
  Net::Workspace ws;
  const M logits = net.forward(M(2, 0), ws);
  CHECK(logits.rows() == 2);
  CHECK(logits(1, 3) == 4);
  apes::ad::Tape<double> tape;
  tape.backward(apes::ad::sum(net.forward(tape, M(3, 0))));
  CHECK(net.parameters()[0]->grad(0, 2) == 3);
  CHECK(net.mask_entropy_log10() == 0);
}

TEST_CASE("acting at batch 1 takes the mode deterministically and samples otherwise") {
  apes::Rng rng(2);
  PolicyNet pi(small(), small(-3), rng, "pi");
  const M xh = random_input(1, PolicyNet::High::input_size, rng);
  const M xl = random_input(1, PolicyNet::Low::input_size, rng);
  PolicyNet::Workspace ws;
  double u = 0;
  const apes::Index z = pi.act(xh, xl, true, rng, ws, std::span<double>(&u, 1));
  typename PolicyNet::High::Workspace hw;
  typename PolicyNet::Low::Workspace lw;
  apes::Index best = 0;
  pi.high().forward(xh, hw).row(0).maxCoeff(&best);
  CHECK(z == best);
  CHECK(u == pi.low().forward(xl, lw)(0, z));
  // Samples of one latent stay within a few capped standard deviations (sigma <= e^-3).
  std::vector<int> counts(4, 0);
  for (int i = 0; i < 400; ++i) {
    double us = 0;
    const apes::Index zs = pi.act(xh, xl, false, rng, ws, std::span<double>(&us, 1));
    ++counts[static_cast<std::size_t>(zs)];
    CHECK(std::abs(us - pi.low().forward(xl, lw)(0, zs)) < 6 * std::exp(-3.0));
  }
  int used = 0;
  for (int c : counts) used += c > 0 ? 1 : 0;
  CHECK(used >= 2);
}

TEST_CASE("actions map affinely between the squashed range and the environment's box") {
  using Map = apes::ActionMap<E>;
  const double lo = -1, hi = 1, mid = 0;
  CHECK(Map::to_env_from_squashed(std::span<const double>(&lo, 1))[0] == 0.0f);
  CHECK(Map::to_env_from_squashed(std::span<const double>(&hi, 1))[0] == 1.0f);
  CHECK(Map::to_env_from_squashed(std::span<const double>(&mid, 1))[0] == 0.5f);
  double u = 0;
  Map::target(E::Action{0.3f}, 0.999, std::span<double>(&u, 1));
  CHECK(Map::to_env(std::span<const double>(&u, 1))[0] == Approx(0.3f));
  Map::target(E::Action{0.0f}, 0.999, std::span<double>(&u, 1));
  CHECK(u == Approx(std::atanh(-0.999)));
}

TEST_CASE("priors report the entropy of their gating function in log10 units") {
  apes::Rng rng(3);
  apes::PriorNet<apes::SharedLowLevelPrior<HighLevel<Categorical<4>, igf::State>>, E, 4, double> s(
      small(), small(), rng, "s");
  CHECK(s.mask_entropy_log10() == Approx(std::log10(5.0)));  // Table 4: APES-S 0.70
  apes::PriorNet<apes::OwnLowLevelPrior<HighLevel<Categorical<4>, igf::History<1>>, LowLevel<>>, E,
                 4, double>
      kla(small(), small(), rng, "kla");
  CHECK(kla.mask_entropy_log10() == Approx(std::log10(7.0)));
  CHECK(kla.parameters().size() == 8);
  apes::PriorNet<apes::FlatPrior<Flat<Tanh, igf::History<1>>>, E, 4, double> flat(small(), small(),
                                                                                  rng, "flat");
  CHECK(flat.net().input_size == 7);
  CHECK(flat.mask_parameters().empty());
}
