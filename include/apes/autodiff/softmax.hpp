// Row-wise softmax, log-softmax and logsumexp. Forward math lives in apes::ad::eval (used by
// the tape-free inference path and by the tape ops); every row is processed as one contiguous
// vectorised span (matrices are row-major), with the row maximum subtracted for stability.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "apes/autodiff/tape.hpp"
#include "apes/core/math.hpp"

namespace apes::ad {

namespace eval {

/// out = softmax of each row of x (out may not alias x).
template <class Derived, class S = typename Derived::Scalar>
void softmax_rows(const Eigen::MatrixBase<Derived>& x, Matrix<S>& out) {
  out.resize(x.rows(), x.cols());
  for (Index i = 0; i < x.rows(); ++i) {
    const S m = x.row(i).maxCoeff();
    out.row(i).array() = math::exp(x.row(i).array() - m);
    out.row(i) /= out.row(i).sum();
  }
}
template <class Derived>
Matrix<typename Derived::Scalar> softmax_rows(const Eigen::MatrixBase<Derived>& x) {
  Matrix<typename Derived::Scalar> out;
  softmax_rows(x, out);
  return out;
}

/// out (n x 1) = log sum_j exp x(i, j).
template <class Derived, class S = typename Derived::Scalar>
void logsumexp_rows(const Eigen::MatrixBase<Derived>& x, Matrix<S>& out) {
  out.resize(x.rows(), 1);
  for (Index i = 0; i < x.rows(); ++i) {
    const S m = x.row(i).maxCoeff();
    out(i, 0) = m + math::log(math::exp(x.row(i).array() - m).sum());
  }
}
template <class Derived>
Matrix<typename Derived::Scalar> logsumexp_rows(const Eigen::MatrixBase<Derived>& x) {
  Matrix<typename Derived::Scalar> out;
  logsumexp_rows(x, out);
  return out;
}

/// out = x - logsumexp of its row (out may not alias x).
template <class Derived, class S = typename Derived::Scalar>
void log_softmax_rows(const Eigen::MatrixBase<Derived>& x, Matrix<S>& out) {
  out.resize(x.rows(), x.cols());
  for (Index i = 0; i < x.rows(); ++i) {
    const S m = x.row(i).maxCoeff();
    const S lse = m + math::log(math::exp(x.row(i).array() - m).sum());
    out.row(i).array() = x.row(i).array() - lse;
  }
}
template <class Derived>
Matrix<typename Derived::Scalar> log_softmax_rows(const Eigen::MatrixBase<Derived>& x) {
  Matrix<typename Derived::Scalar> out;
  log_softmax_rows(x, out);
  return out;
}

}  // namespace eval

namespace detail {

// y = softmax(x):  dx = y (g - <g, y>) per row.
template <class S>
void softmax_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  if (!a.needs_grad) return;
  const Matrix<S>& y = n.value;
  const Matrix<S>& g = n.grad();
  Matrix<S>& ga = a.grad();
  const bool acc = a.live;
  if (!acc) ga.resize(y.rows(), y.cols());
  for (Index i = 0; i < y.rows(); ++i) {
    const S dot = g.row(i).dot(y.row(i));
    if (acc)
      ga.row(i).array() += y.row(i).array() * (g.row(i).array() - dot);
    else
      ga.row(i).array() = y.row(i).array() * (g.row(i).array() - dot);
  }
  a.live = true;
}

// y = x - lse(x):  dx = g - softmax(x) sum_j g_j = g - exp(y) sum_j g_j per row.
template <class S>
void log_softmax_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  if (!a.needs_grad) return;
  const Matrix<S>& y = n.value;
  const Matrix<S>& g = n.grad();
  Matrix<S>& ga = a.grad();
  const bool acc = a.live;
  if (!acc) ga.resize(y.rows(), y.cols());
  for (Index i = 0; i < y.rows(); ++i) {
    const S total = g.row(i).sum();
    if (acc)
      ga.row(i).array() += g.row(i).array() - math::exp(y.row(i).array()) * total;
    else
      ga.row(i).array() = g.row(i).array() - math::exp(y.row(i).array()) * total;
  }
  a.live = true;
}

// y_i = lse(x_i):  dx_ij = g_i exp(x_ij - y_i).
template <class S>
void logsumexp_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  if (!a.needs_grad) return;
  const Matrix<S>& x = a.val();
  const Matrix<S>& y = n.value;
  const Matrix<S>& g = n.grad();
  Matrix<S>& ga = a.grad();
  const bool acc = a.live;
  if (!acc) ga.resize(x.rows(), x.cols());
  for (Index i = 0; i < x.rows(); ++i) {
    if (acc)
      ga.row(i).array() += g(i, 0) * math::exp(x.row(i).array() - y(i, 0));
    else
      ga.row(i).array() = g(i, 0) * math::exp(x.row(i).array() - y(i, 0));
  }
  a.live = true;
}

template <class S>
void nonempty_rows(const char* op, const Matrix<S>& x) {
  if (x.cols() == 0) fail(op, "needs at least one column, got " + shape_str(x));
}

}  // namespace detail

/// Softmax of each row (same shape).
template <class S>
Var<S> softmax_rows(Var<S> a) {
  Tape<S>& t = detail::tape_of(a, "softmax_rows");
  detail::nonempty_rows("softmax_rows", a.value());
  Node<S>& n = t.push(&detail::softmax_backward<S>, {a}, "softmax_rows");
  eval::softmax_rows(a.value(), n.value);
  return t.var(n);
}
/// Log-softmax of each row (same shape), computed without forming the softmax.
template <class S>
Var<S> log_softmax_rows(Var<S> a) {
  Tape<S>& t = detail::tape_of(a, "log_softmax_rows");
  detail::nonempty_rows("log_softmax_rows", a.value());
  Node<S>& n = t.push(&detail::log_softmax_backward<S>, {a}, "log_softmax_rows");
  eval::log_softmax_rows(a.value(), n.value);
  return t.var(n);
}
/// log sum_j exp a(i, j) for each row: n x 1.
template <class S>
Var<S> logsumexp_rows(Var<S> a) {
  Tape<S>& t = detail::tape_of(a, "logsumexp_rows");
  detail::nonempty_rows("logsumexp_rows", a.value());
  Node<S>& n = t.push(&detail::logsumexp_backward<S>, {a}, "logsumexp_rows");
  eval::logsumexp_rows(a.value(), n.value);
  return t.var(n);
}

}  // namespace apes::ad
