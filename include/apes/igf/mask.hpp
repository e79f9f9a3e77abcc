// igf::Mask: APES's learnt soft attention over an input's flattened dimensions (section 4, eq. 3).
//
// Parameterisation (the lead's decision; DESIGN.md "Calibration" found that scaling the input as
// dim * softmax(l) (.) x let one dimension reach a scale of 113):
//
//     m = softmax(l),   IGF(x)_i = x_i * m_i / max_j m_j = x_i * exp(l_i - max_j l_j)
//
// so every mask value lies in [0, 1] ("m in [0, 1]^dim"), the uniform mask (l = 0, the
// initialisation) is the identity, and no dimension is ever amplified. The maximum is exact: it is
// piecewise linear, so its gradient is the argmax column's (we subtract that column).
// The entropy H(m) = H(softmax(l)) enters the prior's loss with weight alpha_m (paper 0.1,
// eq. 3: minimising -L_IGF = H(m) encourages sparse masks). The loss uses nats; Table 4 reports
// log10 units (entropy_log10()).
//
// The logits are one nn::Parameter (1 x dim) so the mask has its own optimiser and learning rate
// (DESIGN.md: at the networks' 3e-4 the mask barely moves).
#pragma once

#include <cmath>
#include <numbers>
#include <string>

#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/types.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::igf {

template <class S>
class Mask {
 public:
  Mask() = default;
  /// A uniform mask (the identity) over `dim` dimensions; its parameter is `name.logits`.
  explicit Mask(Index dim, const std::string& name = "mask")
      : logits_(name + ".logits", Matrix<S>::Zero(1, dim)) {
    check(dim > 0, "igf::Mask needs at least one dimension");
  }

  Index dim() const { return logits_.cols(); }
  nn::Parameter<S>& parameter() { return logits_; }
  const nn::Parameter<S>& parameter() const { return logits_; }
  nn::ParameterList<S> parameters() { return {&logits_}; }
  nn::ConstParameterList<S> parameters() const { return {&logits_}; }

  // --- on the tape ----------------------------------------------------------------------------

  /// The weights exp(l - max l) as a 1 x dim Var.
  ad::Var<S> weights(ad::Tape<S>& tape) {
    const ad::Var<S> l = logits_.on(tape);
    return ad::exp(l - ad::slice_cols(l, argmax(), 1));
  }
  /// x (.) weights, row by row (x is n x dim).
  ad::Var<S> apply(ad::Tape<S>& tape, ad::Var<S> x) {
    if (x.cols() != dim())
      throw Error("igf::Mask: the input has " + std::to_string(x.cols()) + " columns, the mask " +
                      std::to_string(dim()),
                  logits_.name);
    return x * weights(tape);
  }
  /// H(softmax(l)) in nats (1 x 1).
  ad::Var<S> entropy(ad::Tape<S>& tape) {
    const ad::Var<S> logp = ad::log_softmax_rows(logits_.on(tape));
    return -ad::sum(ad::exp(logp) * logp);
  }

  // --- tape-free ------------------------------------------------------------------------------

  /// exp(l - max l), 1 x dim: the factor applied to each input dimension.
  Matrix<S> weights() const {
    return math::exp(logits_.value.array() - logits_.value.maxCoeff()).matrix();
  }
  /// softmax(l), 1 x dim: the mask as a distribution (its entropy is H(m)).
  Matrix<S> probabilities() const {
    const Matrix<S> w = weights();
    return w / w.sum();
  }
  /// Multiplies each row of x by the weights in place (no allocation).
  template <class Derived>
  void apply_inplace(Eigen::MatrixBase<Derived>& x) const {
    if (x.cols() != dim()) throw Error("igf::Mask: the input has the wrong width", logits_.name);
    const S m = logits_.value.maxCoeff();
    for (Index j = 0; j < dim(); ++j) x.col(j) *= math::exp(logits_.value(0, j) - m);
  }
  /// H(m) in nats.
  double entropy_nats() const {
    const Matrix<S> p = probabilities();
    double h = 0;
    for (Index j = 0; j < dim(); ++j) {
      const double pj = static_cast<double>(p(0, j));
      if (pj > 0) h -= pj * math::log(pj);
    }
    return h;
  }
  /// H(m) in log10 units (Table 4).
  double entropy_log10() const { return entropy_nats() / std::numbers::ln10; }

 private:
  Index argmax() const {
    Index j = 0;
    logits_.value.row(0).maxCoeff(&j);
    return j;
  }

  nn::Parameter<S> logits_;
};

}  // namespace apes::igf
