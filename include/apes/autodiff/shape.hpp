// Shape ops: concat_cols, slice_cols, gather_rows, and the elementwise choice select.
#pragma once

#include <Eigen/Core>
#include <initializer_list>
#include <span>
#include <type_traits>
#include <vector>

#include "apes/autodiff/elementwise.hpp"
#include "apes/autodiff/tape.hpp"

namespace apes::ad {

namespace detail {

// y = [x_0 x_1 ...]:  dx_k += the k-th block of columns of g.
template <class S>
void concat_cols_backward(Tape<S>& t, Node<S>& n) {
  const Matrix<S>& g = n.grad();
  Index offset = 0;
  for (Index k = 0; k < n.aux_count; ++k) {
    Node<S>& x = t.node(t.aux(n.aux_begin + k));
    const Index c = x.cols();
    if (x.needs_grad) accumulate(x, g.middleCols(offset, c));
    offset += c;
  }
}

template <class S>
Var<S> concat_cols_impl(std::span<const Var<S>> xs) {
  if (xs.empty()) fail("concat_cols", "needs at least one operand");
  Tape<S>& t = tape_of(xs[0], "concat_cols");
  const Index rows = xs[0].rows();
  Index cols = 0;
  for (const Var<S>& x : xs) {
    t.own(x, "concat_cols");
    if (x.rows() != rows)
      fail("concat_cols", "row counts differ: shapes " + shape_str(xs[0].value()) + " and " +
                              shape_str(x.value()));
    cols += x.cols();
  }
  Node<S>& n = t.push_many(&concat_cols_backward<S>, xs, "concat_cols");
  n.value.resize(rows, cols);
  Index offset = 0;
  for (const Var<S>& x : xs) {
    n.value.middleCols(offset, x.cols()) = x.value();
    offset += x.cols();
  }
  return t.var(n);
}

// y = x[:, k0 : k0 + k1]:  dx[:, k0 : k0 + k1] += g.
template <class S>
void slice_cols_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  if (a.needs_grad) grad_for_update(a).middleCols(n.k[0], n.k[1]) += n.grad();
}

// y_i = x(i, idx_i):  dx(i, idx_i) += g_i.
template <class S>
void gather_rows_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  if (!a.needs_grad) return;
  Matrix<S>& ga = grad_for_update(a);
  const Matrix<S>& g = n.grad();
  const Index* idx = t.aux_data(n.aux_begin);
  for (Index i = 0; i < ga.rows(); ++i) ga(i, idx[i]) += g(i, 0);
}

// y = cond ? a : b, with cond stored as the constant operand aux[0]:
template <class S>
void select_backward(Tape<S>& t, Node<S>& n) {
  const auto keep = t.node(t.aux(n.aux_begin)).val().array() != S(0);
  Node<S>& a = t.node(t.aux(n.aux_begin + 1));
  Node<S>& b = t.node(t.aux(n.aux_begin + 2));
  const auto g = n.grad().array();
  if (a.needs_grad) accumulate(a, keep.select(g, S(0)));
  if (b.needs_grad) accumulate(b, keep.select(S(0), g));
}

}  // namespace detail

/// [x_0 x_1 ...] side by side; all operands have the same number of rows.
template <class S>
Var<S> concat_cols(std::initializer_list<Var<S>> xs) {
  return detail::concat_cols_impl(std::span<const Var<S>>(xs.begin(), xs.size()));
}
template <class S>
Var<S> concat_cols(std::span<const Var<S>> xs) {
  return detail::concat_cols_impl(xs);
}
template <class S, class Alloc>
Var<S> concat_cols(const std::vector<Var<S>, Alloc>& xs) {
  return detail::concat_cols_impl(std::span<const Var<S>>(xs.data(), xs.size()));
}

/// Columns [start, start + count) of a.
template <class S>
Var<S> slice_cols(Var<S> a, Index start, Index count) {
  Tape<S>& t = detail::tape_of(a, "slice_cols");
  if (start < 0 || count < 0 || start + count > a.cols())
    detail::fail("slice_cols", "columns [" + std::to_string(start) + ", " +
                                   std::to_string(start + count) + ") are outside a " +
                                   detail::shape_str(a.value()) + " matrix");
  Node<S>& n = t.push(&detail::slice_cols_backward<S>, {a}, "slice_cols");
  n.k[0] = start;
  n.k[1] = count;
  n.value = a.value().middleCols(start, count);
  return t.var(n);
}

/// out(i, 0) = a(i, idx[i]): one entry per row (e.g. the log-probability of the taken action).
/// idx has one entry per row of a, each in [0, a.cols()); it is copied onto the tape.
template <class S>
Var<S> gather_rows(Var<S> a, std::span<const Index> idx) {
  Tape<S>& t = detail::tape_of(a, "gather_rows");
  if (Index(idx.size()) != a.rows())
    detail::fail("gather_rows", std::to_string(idx.size()) + " indices for a " +
                                    detail::shape_str(a.value()) + " matrix (one per row needed)");
  for (std::size_t i = 0; i < idx.size(); ++i)
    if (idx[i] < 0 || idx[i] >= a.cols())
      detail::fail("gather_rows", "index " + std::to_string(idx[i]) + " in row " +
                                      std::to_string(i) + " is outside a " +
                                      detail::shape_str(a.value()) + " matrix");
  Node<S>& n = t.push(&detail::gather_rows_backward<S>, {a}, "gather_rows");
  n.aux_begin = t.store_indices(idx);
  n.aux_count = Index(idx.size());
  const Matrix<S>& x = a.value();
  n.value.resize(x.rows(), 1);
  for (Index i = 0; i < x.rows(); ++i) n.value(i, 0) = x(i, idx[std::size_t(i)]);
  return t.var(n);
}

/// Elementwise cond != 0 ? a : b; cond, a and b have one shape. cond is copied onto the tape.
template <class S>
Var<S> select(const std::type_identity_t<Matrix<S>>& cond, Var<S> a, Var<S> b) {
  Tape<S>& t = detail::tape_of(a, "select");
  t.own(b, "select");
  detail::same_shape("select", a.value(), b.value());
  detail::same_shape("select", cond, a.value());
  const Var<S> c = t.constant(cond);
  const Var<S> ops[3] = {c, a, b};
  Node<S>& n = t.push_many(&detail::select_backward<S>, std::span<const Var<S>>(ops), "select");
  n.value = (cond.array() != S(0)).select(a.value(), b.value());
  return t.var(n);
}

}  // namespace apes::ad
