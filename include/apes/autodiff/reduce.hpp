// Reductions: sum, mean (1 x 1); row_sum, row_mean (n x 1, over each row's columns); col_sum,
// col_mean (1 x m, over each column's rows); masked_mean. The backward step broadcasts the
// gradient back over the reduced direction.
#pragma once

#include <Eigen/Core>
#include <type_traits>

#include "apes/autodiff/elementwise.hpp"
#include "apes/autodiff/tape.hpp"

namespace apes::ad {

namespace detail {

// y = s0 * sum(x):  dx += s0 g.
template <class S>
void sum_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  if (a.needs_grad)
    accumulate(a, Matrix<S>::Constant(a.rows(), a.cols(), n.s[0] * n.grad()(0, 0)).array());
}

// y_i = s0 * sum_j x_ij:  dx_ij += s0 g_i.
template <class S>
void row_sum_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  if (!a.needs_grad) return;
  const Matrix<S>& g = n.grad();
  Matrix<S>& ga = a.grad();
  if (a.live) {
    for (Index i = 0; i < ga.rows(); ++i) ga.row(i).array() += n.s[0] * g(i, 0);
  } else {
    ga.resize(a.rows(), a.cols());
    for (Index i = 0; i < ga.rows(); ++i) ga.row(i).setConstant(n.s[0] * g(i, 0));
    a.live = true;
  }
}

// y_j = s0 * sum_i x_ij:  dx_ij += s0 g_j.
template <class S>
void col_sum_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  if (!a.needs_grad) return;
  const Matrix<S>& g = n.grad();
  Matrix<S>& ga = a.grad();
  if (a.live) {
    for (Index i = 0; i < ga.rows(); ++i) ga.row(i) += n.s[0] * g.row(0);
  } else {
    ga.resize(a.rows(), a.cols());
    for (Index i = 0; i < ga.rows(); ++i) ga.row(i) = n.s[0] * g.row(0);
    a.live = true;
  }
}

template <class S>
Var<S> sum_like(Var<S> a, S scale, const char* op) {
  Tape<S>& t = tape_of(a, op);
  Node<S>& n = t.push(&sum_backward<S>, {a}, op);
  n.s[0] = scale;
  n.value.resize(1, 1);
  n.value(0, 0) = scale * a.value().sum();
  return t.var(n);
}
template <class S>
Var<S> row_sum_like(Var<S> a, S scale, const char* op) {
  Tape<S>& t = tape_of(a, op);
  Node<S>& n = t.push(&row_sum_backward<S>, {a}, op);
  n.s[0] = scale;
  n.value.resize(a.rows(), 1);
  const Matrix<S>& x = a.value();
  for (Index i = 0; i < x.rows(); ++i) n.value(i, 0) = scale * x.row(i).sum();
  return t.var(n);
}
template <class S>
Var<S> col_sum_like(Var<S> a, S scale, const char* op) {
  Tape<S>& t = tape_of(a, op);
  Node<S>& n = t.push(&col_sum_backward<S>, {a}, op);
  n.s[0] = scale;
  const Matrix<S>& x = a.value();
  n.value.setZero(1, x.cols());
  for (Index i = 0; i < x.rows(); ++i) n.value.row(0) += x.row(i);
  if (scale != S(1)) n.value *= scale;
  return t.var(n);
}

template <class S>
void nonempty(const char* op, const Matrix<S>& x, bool rows, bool cols) {
  if ((rows && x.rows() == 0) || (cols && x.cols() == 0))
    fail(op, "cannot average over an empty dimension of a " + shape_str(x) + " matrix");
}

// y = s0 * sum(x ⊙ mask), mask in the second operand (a constant):  dx += s0 g mask.
template <class S>
void masked_mean_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  if (a.needs_grad) accumulate(a, (n.s[0] * n.grad()(0, 0)) * t.node(n.in[1]).val().array());
}

}  // namespace detail

/// Sum of all entries: 1 x 1.
template <class S>
Var<S> sum(Var<S> a) {
  return detail::sum_like(a, S(1), "sum");
}
/// Mean of all entries: 1 x 1.
template <class S>
Var<S> mean(Var<S> a) {
  detail::nonempty("mean", a.value(), true, true);
  return detail::sum_like(a, S(1) / S(a.value().size()), "mean");
}
/// Sum over each row's columns: n x 1.
template <class S>
Var<S> row_sum(Var<S> a) {
  return detail::row_sum_like(a, S(1), "row_sum");
}
/// Mean over each row's columns: n x 1.
template <class S>
Var<S> row_mean(Var<S> a) {
  detail::nonempty("row_mean", a.value(), false, true);
  return detail::row_sum_like(a, S(1) / S(a.cols()), "row_mean");
}
/// Sum over each column's rows: 1 x m.
template <class S>
Var<S> col_sum(Var<S> a) {
  return detail::col_sum_like(a, S(1), "col_sum");
}
/// Mean over each column's rows: 1 x m.
template <class S>
Var<S> col_mean(Var<S> a) {
  detail::nonempty("col_mean", a.value(), true, false);
  return detail::col_sum_like(a, S(1) / S(a.rows()), "col_mean");
}

/// sum(a ⊙ mask) / sum(mask): the mean over the entries the mask keeps (e.g. excluding padded
/// time steps). mask has a's shape; it is copied onto the tape (the caller's matrix need not
/// outlive the call). Throws if the mask sums to zero.
template <class S>
Var<S> masked_mean(Var<S> a, const std::type_identity_t<Matrix<S>>& mask) {
  Tape<S>& t = detail::tape_of(a, "masked_mean");
  detail::same_shape("masked_mean", a.value(), mask);
  const S total = mask.sum();
  if (total == S(0)) detail::fail("masked_mean", "the mask sums to zero");
  Var<S> m = t.constant(mask);
  Node<S>& n = t.push(&detail::masked_mean_backward<S>, {a, m}, "masked_mean");
  n.s[0] = S(1) / total;
  n.value.resize(1, 1);
  n.value(0, 0) = n.s[0] * (a.value().array() * mask.array()).sum();
  return t.var(n);
}

}  // namespace apes::ad
