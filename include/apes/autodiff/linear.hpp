// Matrix products: matmul(a, b) = a b and matmul(a, b, ta, tb) = op(a) op(b).
//
// Forward and backward both run through the tape's allocation-free gemm (gemm.hpp). With
// C = op(A) op(B) and G = dL/dC:
//   dA += G op(B)^T          (ta = No)      dA += op(B) G^T    (ta = Yes)
//   dB += op(A)^T G          (tb = No)      dB += G^T op(A)    (tb = Yes)
// Each gradient is written by one gemm straight into the operand's adjoint (assigned on the
// first contribution, added afterwards); no temporaries.
//
// affine(x, w, b) = x w + b (b a 1 x out row added to every row) is one node for a layer's
// product and bias: the same operations as matmul(x, w) + b, in the same order, so the same bits,
// without the sum's copy of the product forward and the product's copy of G backward.
// affine_relu(x, w, b) = relu(x w + b) is one node likewise: relu(affine(x, w, b))'s operations,
// with the bias and the ReLU in one pass forward and the ReLU's gradient taken in place.
#pragma once

#include <array>

#include "apes/autodiff/activations.hpp"
#include "apes/autodiff/elementwise.hpp"
#include "apes/autodiff/gemm.hpp"
#include "apes/autodiff/tape.hpp"

namespace apes::ad {

namespace detail {

constexpr Trans flip(Trans t) { return t == Trans::No ? Trans::Yes : Trans::No; }

template <class S>
void matmul_backward(Tape<S>& t, Node<S>& n) {
  const Trans ta = Trans(n.k[0]), tb = Trans(n.k[1]);
  Node<S>& a = t.node(n.in[0]);
  Node<S>& b = t.node(n.in[1]);
  const Matrix<S>& g = n.grad();
  if (a.needs_grad) {
    const bool acc = a.live;
    if (ta == Trans::No)
      gemm(a.grad(), g, Trans::No, b.val(), flip(tb), S(1), acc, t.gemm_workspace());
    else
      gemm(a.grad(), b.val(), tb, g, Trans::Yes, S(1), acc, t.gemm_workspace());
    a.live = true;
  }
  if (b.needs_grad) {
    const bool acc = b.live;
    if (tb == Trans::No)
      gemm(b.grad(), a.val(), flip(ta), g, Trans::No, S(1), acc, t.gemm_workspace());
    else
      gemm(b.grad(), g, Trans::Yes, a.val(), ta, S(1), acc, t.gemm_workspace());
    b.live = true;
  }
}

template <class S>
void affine_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& x = t.node(t.aux(n.aux_begin));
  Node<S>& w = t.node(t.aux(n.aux_begin + 1));
  Node<S>& b = t.node(t.aux(n.aux_begin + 2));
  const Matrix<S>& g = n.grad();
  // The order of matmul(x, w) + b's backward: the sum's (b, reduced as the sum reduces it for
  // b's broadcast kind), then the product's (x, w).
  if (b.needs_grad) {
    const auto db = [](auto gi, auto, auto, auto) { return gi; };
    using enum Bc;
    const Bc kind = broadcast("affine", n.value, b.val()).b;  // b is 1 x out: never a column
    if (kind == Full)
      reduce_into<Full, Full, Full>(b, g, n.value, b.val(), n.value, db);
    else if (kind == Scalar)
      reduce_into<Scalar, Full, Scalar>(b, g, n.value, b.val(), n.value, db);
    else
      reduce_into<Row, Full, Row>(b, g, n.value, b.val(), n.value, db);
  }
  if (x.needs_grad) {
    const bool acc = x.live;
    gemm(x.grad(), g, Trans::No, w.val(), Trans::Yes, S(1), acc, t.gemm_workspace());
    x.live = true;
  }
  if (w.needs_grad) {
    const bool acc = w.live;
    gemm(w.grad(), x.val(), Trans::Yes, g, Trans::No, S(1), acc, t.gemm_workspace());
    w.live = true;
  }
}

/// relu(affine)'s backward: the ReLU's gradient g where y > 0, else 0 (the relu node's, written
/// over the node's own adjoint, which nothing reads after this step), then affine's.
template <class S>
void affine_relu_backward(Tape<S>& t, Node<S>& n) {
  Matrix<S>& g = n.grad();
  g = g.binaryExpr(n.value, ReluGradFunctor<S>());
  affine_backward(t, n);
}

template <class S>
Node<S>& push_affine(BackwardFn<S> backward, Var<S> x, Var<S> w, Var<S> b, const char* name) {
  Tape<S>& t = detail::tape_of(x, name);
  t.own(w, name);
  t.own(b, name);
  if (x.cols() != w.rows())
    detail::fail(name, "inner dimensions differ: x is " + detail::shape_str(x.value()) + ", w is " +
                           detail::shape_str(w.value()));
  if (b.rows() != 1 || b.cols() != w.cols())
    detail::fail(name, "b must be 1 x " + std::to_string(w.cols()) + " (w is " +
                           detail::shape_str(w.value()) + "), not " + detail::shape_str(b.value()));
  const std::array<Var<S>, 3> ops{x, w, b};
  Node<S>& n = t.push_many(backward, std::span<const Var<S>>(ops), name);
  gemm(n.value, x.value(), Trans::No, w.value(), Trans::No, S(1), false, t.gemm_workspace());
  return n;
}

}  // namespace detail

/// op(a) op(b), where op transposes an operand given Trans::Yes.
template <class S>
Var<S> matmul(Var<S> a, Var<S> b, Trans ta, Trans tb) {
  Tape<S>& t = detail::tape_of(a, "matmul");
  t.own(b, "matmul");
  const Index ar = ta == Trans::No ? a.rows() : a.cols();
  const Index ac = ta == Trans::No ? a.cols() : a.rows();
  const Index br = tb == Trans::No ? b.rows() : b.cols();
  const Index bc = tb == Trans::No ? b.cols() : b.rows();
  if (ac != br)
    detail::fail("matmul", std::string("inner dimensions differ: a") +
                               (ta == Trans::Yes ? "^T" : "") + " is " + detail::shape_str(ar, ac) +
                               ", b" + (tb == Trans::Yes ? "^T" : "") + " is " +
                               detail::shape_str(br, bc) + " (a stored " +
                               detail::shape_str(a.value()) + ", b stored " +
                               detail::shape_str(b.value()) + ")");
  Node<S>& n = t.push(&detail::matmul_backward<S>, {a, b}, "matmul");
  n.k[0] = Index(ta);
  n.k[1] = Index(tb);
  gemm(n.value, a.value(), ta, b.value(), tb, S(1), false, t.gemm_workspace());
  return t.var(n);
}

/// a b.
template <class S>
Var<S> matmul(Var<S> a, Var<S> b) {
  return matmul(a, b, Trans::No, Trans::No);
}

/// x w + b, with b a 1 x w.cols() row added to every row of x w (see the file comment).
template <class S>
Var<S> affine(Var<S> x, Var<S> w, Var<S> b) {
  Node<S>& n = detail::push_affine(&detail::affine_backward<S>, x, w, b, "affine");
  n.value.rowwise() += b.value().row(0);
  return detail::tape_of(x, "affine").var(n);
}

/// relu(x w + b), the bits of relu(affine(x, w, b)) (see the file comment).
template <class S>
Var<S> affine_relu(Var<S> x, Var<S> w, Var<S> b) {
  Node<S>& n = detail::push_affine(&detail::affine_relu_backward<S>, x, w, b, "affine_relu");
  n.value = (n.value.rowwise() + b.value().row(0)).array().max(S(0)).matrix();
  return detail::tape_of(x, "affine_relu").var(n);
}

}  // namespace apes::ad
