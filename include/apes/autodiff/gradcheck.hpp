// apes::ad::gradcheck: compares the tape's gradients with central finite differences, in double
// precision, over every entry of the given inputs, and returns the largest relative error
//   |analytic - numeric| / max(|analytic|, |numeric|, floor),
// where `floor` (default 1e-3) keeps entries whose true gradient is ~0 from dividing rounding
// noise by ~0 (for them the measure is the absolute error divided by the floor).
//
// Two forms:
// - gradcheck(build, {&x, &y}): gradcheck binds each matrix as a leaf and calls
//   build(tape, leaves) -> 1x1 loss Var. For ops and small graphs.
// - gradcheck(build, {{&value, &grad}, ...}): build(tape) binds the parameters itself (e.g. a
//   layer calling tape.leaf(value, grad) in its forward) and returns the loss. The grads are
//   zeroed first, so the analytic gradient is that of one backward call.
// Values are perturbed in place and restored exactly.
#pragma once

#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstddef>
#include <initializer_list>
#include <span>
#include <vector>

#include "apes/autodiff/tape.hpp"
#include "apes/autodiff/var.hpp"

namespace apes::ad {

struct GradcheckOptions {
  double eps = 1e-6;    // central-difference step
  double floor = 1e-3;  // smallest denominator of the relative error
};

/// A matrix whose gradient is checked: its value and the matrix the graph accumulates into.
struct GradcheckInput {
  Matrix<double>* value;
  Matrix<double>* grad;
};

struct GradcheckReport {
  double max_rel_error = 0;  // the result of gradcheck
  double max_abs_error = 0;
  std::size_t entries = 0;  // entries compared
  // Where the largest relative error occurred.
  std::size_t input = 0;
  Index row = 0, col = 0;
  double analytic = 0, numeric = 0;
};

/// Parameters bound by `build` itself: build(Tape<double>&) -> Var<double> (1x1).
template <class Build>
requires std::invocable < Build&, Tape<double>
& > GradcheckReport gradcheck_report(Build&& build, std::span<const GradcheckInput> inputs,
                                     GradcheckOptions opt = {}) {
  Tape<double> tape;
  auto loss_value = [&]() -> double {
    tape.clear();
    const Var<double> loss = build(tape);
    if (loss.rows() != 1 || loss.cols() != 1)
      detail::fail("gradcheck", "the loss must be 1x1 but is " + detail::shape_str(loss.value()));
    return loss.value()(0, 0);
  };
  for (const GradcheckInput& in : inputs) in.grad->setZero(in.value->rows(), in.value->cols());
  {
    tape.clear();
    tape.backward(build(tape));
  }
  std::vector<Matrix<double>> analytic;
  analytic.reserve(inputs.size());
  for (const GradcheckInput& in : inputs) analytic.push_back(*in.grad);

  GradcheckReport rep;
  for (std::size_t p = 0; p < inputs.size(); ++p) {
    Matrix<double>& v = *inputs[p].value;
    if (analytic[p].rows() != v.rows() || analytic[p].cols() != v.cols())
      detail::fail("gradcheck", "input " + std::to_string(p) + " has a " +
                                    detail::shape_str(analytic[p]) + " gradient for a " +
                                    detail::shape_str(v) + " value");
    for (Index r = 0; r < v.rows(); ++r) {
      for (Index c = 0; c < v.cols(); ++c) {
        const double saved = v(r, c);
        v(r, c) = saved + opt.eps;
        const double up = loss_value();
        v(r, c) = saved - opt.eps;
        const double down = loss_value();
        v(r, c) = saved;
        const double numeric = (up - down) / (2 * opt.eps);
        const double a = analytic[p](r, c);
        const double abs_err = std::abs(a - numeric);
        const double rel = abs_err / std::max({std::abs(a), std::abs(numeric), opt.floor});
        ++rep.entries;
        rep.max_abs_error = std::max(rep.max_abs_error, abs_err);
        if (rel > rep.max_rel_error || std::isnan(rel)) {
          rep.max_rel_error = std::isnan(rel) ? INFINITY : rel;
          rep.input = p;
          rep.row = r;
          rep.col = c;
          rep.analytic = a;
          rep.numeric = numeric;
        }
      }
    }
  }
  return rep;
}

/// Inputs bound as leaves by gradcheck: build(Tape<double>&, std::span<const Var<double>>).
template <class Build>
requires std::invocable < Build&, Tape<double>
&, std::span < const Var < double >>>
       GradcheckReport gradcheck_report(Build&& build, std::span<Matrix<double>* const> inputs,
                                        GradcheckOptions opt = {}) {
  std::vector<Matrix<double>> grads(inputs.size());
  std::vector<GradcheckInput> probes;
  for (std::size_t i = 0; i < inputs.size(); ++i) probes.push_back({inputs[i], &grads[i]});
  std::vector<Var<double>> leaves(inputs.size());
  auto bound = [&](Tape<double>& t) {
    for (std::size_t i = 0; i < inputs.size(); ++i) leaves[i] = t.leaf(*inputs[i], grads[i]);
    return build(t, std::span<const Var<double>>(leaves));
  };
  return gradcheck_report(bound, std::span<const GradcheckInput>(probes), opt);
}

/// The largest relative error over every entry of every input (see the top of this file).
template <class Build>
requires std::invocable < Build&, Tape<double>
&, std::span < const Var < double >>>
       double gradcheck(Build&& build, std::initializer_list<Matrix<double>*> inputs,
                        GradcheckOptions opt = {}) {
  return gradcheck_report(build, std::span<Matrix<double>* const>(inputs.begin(), inputs.size()),
                          opt)
      .max_rel_error;
}
template <class Build>
requires std::invocable < Build&, Tape<double>
&, std::span < const Var < double >>> double gradcheck(Build&& build,
                                                       std::span<Matrix<double>* const> inputs,
                                                       GradcheckOptions opt = {}) {
  return gradcheck_report(build, inputs, opt).max_rel_error;
}
template <class Build>
requires std::invocable < Build&, Tape<double>
& > double gradcheck(Build&& build, std::initializer_list<GradcheckInput> params,
                     GradcheckOptions opt = {}) {
  return gradcheck_report(build, std::span<const GradcheckInput>(params.begin(), params.size()),
                          opt)
      .max_rel_error;
}
template <class Build>
requires std::invocable < Build&, Tape<double>
& > double gradcheck(Build&& build, std::span<const GradcheckInput> params,
                     GradcheckOptions opt = {}) {
  return gradcheck_report(build, params, opt).max_rel_error;
}

}  // namespace apes::ad
