// igf::Mask: APES's learnt soft attention over an input's flattened dimensions (section 4, eq. 3).
//
// The mask has logits l (one per dimension) and a form (MaskForm), which turns them into the
// weights that multiply the input, IGF(x)_i = x_i * w_i, every w_i in [0, 1] ("m in [0, 1]^dim"):
//
//   rescaled (default; the lead's decision, docs/deviations.md):
//            w = softmax(l) / max softmax(l) = exp(l_i - max_j l_j)
//            the uniform mask (l = 0, the initialisation) is the identity and no dimension is ever
//            amplified (DESIGN.md "Calibration": scaling by dim * softmax(l) let one dimension
//            reach a scale of 113). The maximum is exact: it is piecewise linear, so its
//            gradient is the argmax column's (we subtract that column).
//   softmax  the paper's literal reading, m = softmax(l) and IGF(x) = m (.) x: the weights sum to
//            1, so the uniform mask scales every input by 1/dim;
//   sigmoid  a reading the text also allows, w = sigmoid(l) (each weight on its own; 1/2 at the
//            initialisation), with H(m) still taken over softmax(l).
//
// In every form the entropy H(m) = H(softmax(l)) enters the prior's loss with weight alpha_m
// (paper 0.1, eq. 3: minimising -L_IGF = H(m) encourages sparse masks), and probabilities() is
// softmax(l). The loss uses nats; Table 4 reports log10 units (entropy_log10()).
//
// The logits are one nn::Parameter (1 x dim) so the mask has its own optimiser and learning rate
// (DESIGN.md: at the networks' 3e-4 the mask barely moves).
//
// A mask may leave dimensions outside its support (the validity flags, when a prior drops them:
// docs/fidelity.md section 8). Their weight is 0 in every form, softmax(l) and H(m) are over the
// other dimensions, and their logits get no gradient, so they never move. Without exclusions every
// computation is the one above, operation for operation.
#pragma once

#include <cmath>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>

#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/types.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::igf {

/// How a mask's logits become the weights on its input (see above).
enum class MaskForm { Rescaled, Softmax, Sigmoid };

inline constexpr const char* to_string(MaskForm f) {
  switch (f) {
    case MaskForm::Rescaled: return "rescaled";
    case MaskForm::Softmax: return "softmax";
    case MaskForm::Sigmoid: return "sigmoid";
  }
  return "?";
}
/// The form named `name` ("rescaled", "softmax" or "sigmoid"); throws apes::Error otherwise.
inline MaskForm mask_form(std::string_view name) {
  for (MaskForm f : {MaskForm::Rescaled, MaskForm::Softmax, MaskForm::Sigmoid})
    if (name == to_string(f)) return f;
  throw Error("unknown mask form '" + std::string(name) + "'; forms: rescaled, softmax, sigmoid",
              "igf::Mask");
}

template <class S>
class Mask {
 public:
  Mask() = default;
  /// A uniform mask over `dim` dimensions (the identity in the rescaled form); its parameter is
  /// `name.logits`. `excluded` is empty, or one entry per dimension: true leaves it outside the
  /// mask's support (see above); at least one dimension stays inside.
  explicit Mask(Index dim, const std::string& name = "mask", MaskForm form = MaskForm::Rescaled,
                const std::vector<bool>& excluded = {})
      : logits_(name + ".logits", Matrix<S>::Zero(1, dim)), form_(form) {
    check(dim > 0, "igf::Mask needs at least one dimension");
    if (excluded.empty()) return;
    if (static_cast<Index>(excluded.size()) != dim)
      throw Error("igf::Mask: the exclusions name " + std::to_string(excluded.size()) +
                      " dimensions, the mask has " + std::to_string(dim),
                  logits_.name);
    support_ = Matrix<S>::Ones(1, dim);
    for (Index j = 0; j < dim; ++j)
      if (excluded[static_cast<std::size_t>(j)]) support_(0, j) = 0;
    if (support_.sum() == 0)
      throw Error("igf::Mask: every dimension is excluded; the mask needs one", logits_.name);
    if (support_.sum() == static_cast<S>(dim)) support_.resize(0, 0);  // nothing excluded
  }

  Index dim() const { return logits_.cols(); }
  /// The dimensions inside the support (dim() unless some are excluded).
  Index support_size() const {
    return support_.size() == 0 ? dim() : static_cast<Index>(support_.sum());
  }
  MaskForm form() const { return form_; }
  nn::Parameter<S>& parameter() { return logits_; }
  const nn::Parameter<S>& parameter() const { return logits_; }
  nn::ParameterList<S> parameters() { return {&logits_}; }
  nn::ConstParameterList<S> parameters() const { return {&logits_}; }

  // --- on the tape ----------------------------------------------------------------------------

  /// The weights (1 x dim Var): exp(l - max l), softmax(l) or sigmoid(l) by the form.
  ad::Var<S> weights(ad::Tape<S>& tape) {
    const ad::Var<S> l = logits(tape);
    switch (form_) {
      case MaskForm::Softmax: return ad::softmax_rows(l);
      case MaskForm::Sigmoid: return ad::sigmoid(l);
      case MaskForm::Rescaled: break;
    }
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
    const ad::Var<S> logp = ad::log_softmax_rows(logits(tape));
    return -ad::sum(ad::exp(logp) * logp);
  }

  // --- tape-free ------------------------------------------------------------------------------

  /// The weights, 1 x dim: the factor applied to each input dimension.
  Matrix<S> weights() const {
    if (form_ == MaskForm::Sigmoid) return math::sigmoid(logit_values().array()).matrix();
    const Matrix<S> w = rescaled();
    if (form_ == MaskForm::Softmax) return w / w.sum();
    return w;
  }
  /// softmax(l), 1 x dim: the mask as a distribution (its entropy is H(m)).
  Matrix<S> probabilities() const {
    const Matrix<S> w = rescaled();
    return w / w.sum();
  }
  /// Multiplies each row of x by the weights in place (allocation-free in the rescaled form).
  template <class Derived>
  void apply_inplace(Eigen::MatrixBase<Derived>& x) const {
    if (x.cols() != dim()) throw Error("igf::Mask: the input has the wrong width", logits_.name);
    if (form_ != MaskForm::Rescaled || support_.size() > 0) {
      const Matrix<S> w = weights();
      for (Index j = 0; j < dim(); ++j) x.col(j) *= w(0, j);
      return;
    }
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
  /// A logit far below any learnt one: its exp is 0 and 0 times it is 0, so an excluded
  /// dimension has weight 0, probability 0 and no share of the entropy, without a NaN.
  static constexpr S kOutside = S(-1e30);

  /// The logits on the tape: l, with kOutside at the excluded dimensions (no gradient reaches
  /// their parameters).
  ad::Var<S> logits(ad::Tape<S>& tape) {
    const ad::Var<S> l = logits_.on(tape);
    if (support_.size() == 0) return l;
    return ad::select(support_, l, tape.constant(Matrix<S>::Constant(1, dim(), kOutside)));
  }
  /// The same, tape-free.
  Matrix<S> logit_values() const {
    if (support_.size() == 0) return logits_.value;
    return (support_.array() != S(0)).select(logits_.value.array(), kOutside).matrix();
  }
  /// exp(l - max l), 1 x dim.
  Matrix<S> rescaled() const {
    const Matrix<S> l = logit_values();
    return math::exp(l.array() - l.maxCoeff()).matrix();
  }
  Index argmax() const {
    Index j = 0;
    if (support_.size() == 0) {
      logits_.value.row(0).maxCoeff(&j);
    } else {
      logit_values().row(0).maxCoeff(&j);
    }
    return j;
  }

  nn::Parameter<S> logits_;
  MaskForm form_ = MaskForm::Rescaled;
  Matrix<S> support_;  // 1 x dim, 1 inside the support and 0 outside; empty: every dimension
};

}  // namespace apes::igf
