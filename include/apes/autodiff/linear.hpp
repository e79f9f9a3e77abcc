// Matrix products: matmul(a, b) = a b and matmul(a, b, ta, tb) = op(a) op(b).
//
// Forward and backward both run through the tape's allocation-free gemm (gemm.hpp). With
// C = op(A) op(B) and G = dL/dC:
//   dA += G op(B)^T          (ta = No)      dA += op(B) G^T    (ta = Yes)
//   dB += op(A)^T G          (tb = No)      dB += G^T op(A)    (tb = Yes)
// Each gradient is written by one gemm straight into the operand's adjoint (assigned on the
// first contribution, added afterwards); no temporaries.
#pragma once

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

}  // namespace apes::ad
