// Whole graphs: an MLP behind a softmax attention mask over its input (the paper's learnt IGF,
// section 3: x ⊙ (d softmax(mask logits))), trained with log-softmax cross-entropy and the
// mask's entropy, checked against finite differences and against a hand-written backward pass.
#include <catch2/catch.hpp>
#include <vector>

#include "helpers.hpp"

using namespace adtest;
using namespace apes::ad;

namespace {

struct Net {
  M l, w1, b1, w2, b2, w3, b3;  // mask logits 1 x d, then three layers
};

Net make_net(apes::Rng& rng, Index d, Index h1, Index h2, Index k) {
  return {random(rng, 1, d),
          random(rng, d, h1, -0.7, 0.7),
          random(rng, 1, h1, -0.2, 0.2),
          random(rng, h1, h2, -0.5, 0.5),
          random(rng, 1, h2, -0.2, 0.2),
          random(rng, h2, k, -0.5, 0.5),
          random(rng, 1, k, -0.2, 0.2)};
}

// loss = cross-entropy of labels + beta * H(softmax(l)) (natural log).
V masked_mlp_loss(T& t, Leaves p, const M& x, const std::vector<Index>& labels, double beta) {
  const V l = p[0];
  const double d = double(x.cols());
  const V mask = softmax_rows(l) * d;
  const V xin = t.constant(x) * mask;  // row broadcast over the batch
  const V h1 = relu(matmul(xin, p[1]) + p[2]);
  const V h2 = relu(matmul(h1, p[3]) + p[4]);
  const V logits = matmul(h2, p[5]) + p[6];
  const V ce = -mean(gather_rows(log_softmax_rows(logits), labels));
  const V entropy = -sum(softmax_rows(l) * log_softmax_rows(l));
  return ce + entropy * beta;
}

}  // namespace

TEST_CASE("an MLP behind a softmax-entropy input mask has finite-difference-exact gradients") {
  apes::Rng rng(71);
  const Index n = 6, d = 5, k = 4;
  Net net = make_net(rng, d, 7, 6, k);
  const M x = random(rng, n, d, -2, 2);
  std::vector<Index> labels;
  for (Index i = 0; i < n; ++i) labels.push_back(Index(rng.below(std::uint64_t(k))));
  const double err = check([&](T& t, Leaves p) { return masked_mlp_loss(t, p, x, labels, 0.3); },
                           {&net.l, &net.w1, &net.b1, &net.w2, &net.b2, &net.w3, &net.b3});
  CHECK(err < kTol);
}

TEST_CASE("the masked MLP's gradients equal a hand-written backward pass") {
  apes::Rng rng(72);
  const Index n = 9, d = 6, k = 3;
  Net net = make_net(rng, d, 8, 5, k);
  const M x = random(rng, n, d, -2, 2);
  std::vector<Index> labels;
  for (Index i = 0; i < n; ++i) labels.push_back(Index(rng.below(std::uint64_t(k))));
  const double beta = 0.25;

  // Tape.
  std::vector<M> grads(7);
  std::vector<M*> values{&net.l, &net.w1, &net.b1, &net.w2, &net.b2, &net.w3, &net.b3};
  T t;
  std::vector<V> leaves;
  for (std::size_t i = 0; i < 7; ++i) leaves.push_back(t.leaf(*values[i], grads[i]));
  const V loss = masked_mlp_loss(t, leaves, x, labels, beta);
  t.backward(loss);

  // By hand.
  const M p = eval::softmax_rows(net.l);
  const M m = p * double(d);
  const M xin = x.array().rowwise() * m.row(0).array();
  const M a1 = (xin * net.w1).rowwise() + net.b1.row(0);
  const M h1 = a1.cwiseMax(0.0);
  const M a2 = (h1 * net.w2).rowwise() + net.b2.row(0);
  const M h2 = a2.cwiseMax(0.0);
  const M z = (h2 * net.w3).rowwise() + net.b3.row(0);
  const M lsm = eval::log_softmax_rows(z);
  double ce = 0;
  for (Index i = 0; i < n; ++i) ce -= lsm(i, labels[std::size_t(i)]) / double(n);
  const double ent = -(p.array() * p.array().log()).sum();
  CHECK(loss.value()(0, 0) == Approx(ce + beta * ent));

  M dz = eval::softmax_rows(z);
  for (Index i = 0; i < n; ++i) dz(i, labels[std::size_t(i)]) -= 1.0;
  dz /= double(n);
  const M dw3 = h2.transpose() * dz, db3 = dz.colwise().sum();
  const M da2 = ((dz * net.w3.transpose()).array() * (a2.array() > 0).cast<double>()).matrix();
  const M dw2 = h1.transpose() * da2, db2 = da2.colwise().sum();
  const M da1 = ((da2 * net.w2.transpose()).array() * (a1.array() > 0).cast<double>()).matrix();
  const M dw1 = xin.transpose() * da1, db1 = da1.colwise().sum();
  const M dxin = da1 * net.w1.transpose();
  const M dm = (dxin.array() * x.array()).colwise().sum();
  const M dp_ce = dm * double(d);
  const M dp_ent = -(p.array().log() + 1.0).matrix();  // dH/dp
  const M dp = dp_ce + beta * dp_ent;
  const double dot = (dp.array() * p.array()).sum();
  const M dl = (p.array() * (dp.array() - dot)).matrix();

  CHECK(grads[0].isApprox(dl, 1e-10));
  CHECK(grads[1].isApprox(dw1, 1e-10));
  CHECK(grads[2].isApprox(db1, 1e-10));
  CHECK(grads[3].isApprox(dw2, 1e-10));
  CHECK(grads[4].isApprox(db2, 1e-10));
  CHECK(grads[5].isApprox(dw3, 1e-10));
  CHECK(grads[6].isApprox(db3, 1e-10));
}

TEST_CASE("gradcheck catches a wrong gradient") {
  // A deliberately wrong "op": forward x^2, backward 3x (as if d/dx were 3x). Recorded with the
  // public op-author API, so gradcheck itself is shown to fail when it should.
  struct Wrong {
    static void backward(T& t, apes::ad::Node<double>& n) {
      auto& a = t.node(n.in[0]);
      accumulate(a, 3.0 * n.grad().array() * a.val().array());
    }
    static V apply(V x) {
      T& t = x.tape();
      auto& n = t.push(&backward, {x}, "wrong");
      n.value = x.value().array().square().matrix();
      return t.var(n);
    }
  };
  apes::Rng rng(73);
  M a = random(rng, 2, 3, 0.5, 1);
  CHECK(check([&](T&, Leaves v) { return sum(Wrong::apply(v[0])); }, {&a}) > 0.3);
  CHECK(check([&](T&, Leaves v) { return sum(square(v[0])); }, {&a}) < kTol);
}

TEST_CASE("gradcheck accepts parameters bound by the graph itself") {
  apes::Rng rng(74);
  M w = random(rng, 3, 3), gw, b = random(rng, 1, 3), gb;
  const M x = random(rng, 4, 3);
  auto build = [&](T& t) {
    return mean(tanh(matmul(t.constant(x), t.leaf(w, gw)) + t.leaf(b, gb)));
  };
  gw = M::Constant(3, 3, 5.0);  // stale contents are zeroed by gradcheck
  const double err = apes::ad::gradcheck(build, {{&w, &gw}, {&b, &gb}});
  CHECK(err < kTol);
}
