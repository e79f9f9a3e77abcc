// Elementwise arithmetic with broadcasting, scalar arithmetic, elementwise math and
// minimum / maximum. Each op's forward and backward stand side by side.
//
// Broadcasting (a + b, a - b, a * b, a / b): one operand has the result's shape n x m and the
// other is the same shape, a 1 x m row (repeated down the rows), an n x 1 column (repeated
// across the columns) or 1 x 1. The backward step sums the gradient over the repeated
// direction. Same-shape and scalar cases are one Eigen kernel over the whole matrix; row and
// column broadcasts run one vectorised kernel per (contiguous, row-major) row, because Eigen's
// `rowwise()` broadcast goes through Replicate, which has no packet access.
#pragma once

#include <Eigen/Core>
#include <type_traits>

#include "apes/autodiff/tape.hpp"
#include "apes/core/math.hpp"

namespace apes::ad {

namespace detail {

/// How an operand is seen at the result's shape.
enum class Bc { Full, Row, Col, Scalar };

constexpr bool is_whole(Bc k) { return k == Bc::Full || k == Bc::Scalar; }

/// Row i of an operand, broadcast to the result's row: an array expression or a scalar.
template <Bc K, class S>
auto row_of(const Matrix<S>& x, Index i) {
  if constexpr (K == Bc::Full)
    return x.row(i).array();
  else if constexpr (K == Bc::Row)
    return x.row(0).array();
  else if constexpr (K == Bc::Col)
    return x(i, 0);
  else
    return x(0, 0);
}
/// The whole operand for Full (an array expression) or Scalar (its value).
template <Bc K, class S>
auto whole(const Matrix<S>& x) {
  static_assert(is_whole(K));
  if constexpr (K == Bc::Full)
    return x.array();
  else
    return x(0, 0);
}

struct Broadcast {
  Index rows, cols;
  Bc a, b;
};

inline Bc kind_against(Index r, Index c, Index rows, Index cols) {
  if (r == rows && c == cols) return Bc::Full;
  if (r == 1 && c == 1) return Bc::Scalar;
  if (r == 1 && c == cols) return Bc::Row;
  return Bc::Col;  // r == rows && c == 1, checked by the caller
}
inline bool broadcastable(Index r, Index c, Index rows, Index cols) {
  return (r == rows || r == 1) && (c == cols || c == 1);
}

template <class S>
Broadcast broadcast(const char* op, const Matrix<S>& a, const Matrix<S>& b) {
  if (a.rows() == b.rows() && a.cols() == b.cols()) return {a.rows(), a.cols(), Bc::Full, Bc::Full};
  if (broadcastable(b.rows(), b.cols(), a.rows(), a.cols()))
    return {a.rows(), a.cols(), Bc::Full, kind_against(b.rows(), b.cols(), a.rows(), a.cols())};
  if (broadcastable(a.rows(), a.cols(), b.rows(), b.cols()))
    return {b.rows(), b.cols(), kind_against(a.rows(), a.cols(), b.rows(), b.cols()), Bc::Full};
  fail(op, "shapes " + shape_str(a) + " and " + shape_str(b) +
               " do not broadcast (one operand must have the result's shape n x m, the other "
               "n x m, 1 x m, n x 1 or 1 x 1)");
}

template <class S>
void add_scalar_grad(Node<S>& x, S v) {
  if (x.live) {
    x.grad()(0, 0) += v;
  } else {
    x.adjoint.resize(1, 1);
    x.adjoint(0, 0) = v;
    x.live = true;
  }
}

/// Adds into operand x (of kind KX) the expression h(g, a, b, y) summed over the directions x
/// was repeated in. g and y have the result's shape, a and b are seen through their kinds.
template <Bc KX, Bc KA, Bc KB, class S, class H>
void reduce_into(Node<S>& x, const Matrix<S>& g, const Matrix<S>& a, const Matrix<S>& b,
                 const Matrix<S>& y, H h) {
  const Index rows = g.rows(), cols = g.cols();
  if constexpr (is_whole(KA) && is_whole(KB)) {
    auto e = h(g.array(), whole<KA>(a), whole<KB>(b), y.array());
    if constexpr (KX == Bc::Full)
      accumulate(x, e);
    else
      add_scalar_grad(x, S(e.sum()));
  } else {
    auto e = [&](Index i) {
      return h(g.row(i).array(), row_of<KA>(a, i), row_of<KB>(b, i), y.row(i).array());
    };
    if constexpr (KX == Bc::Full) {
      Matrix<S>& gx = x.grad();
      if (x.live) {
        for (Index i = 0; i < rows; ++i) gx.row(i).array() += e(i);
      } else {
        gx.resize(rows, cols);
        for (Index i = 0; i < rows; ++i) gx.row(i).array() = e(i);
        x.live = true;
      }
    } else if constexpr (KX == Bc::Row) {
      Matrix<S>& gx = grad_for_update(x);
      for (Index i = 0; i < rows; ++i) gx.row(0).array() += e(i);
    } else if constexpr (KX == Bc::Col) {
      Matrix<S>& gx = x.grad();
      if (x.live) {
        for (Index i = 0; i < rows; ++i) gx(i, 0) += e(i).sum();
      } else {
        gx.resize(rows, 1);
        for (Index i = 0; i < rows; ++i) gx(i, 0) = e(i).sum();
        x.live = true;
      }
    } else {
      S total(0);
      for (Index i = 0; i < rows; ++i) total += e(i).sum();
      add_scalar_grad(x, total);
    }
  }
}

// Each binary op: f (forward), da and db (contributions d out / d operand times g).
struct AddOp {
  static constexpr const char* name = "add";
  static auto f(auto a, auto b) { return a + b; }
  static auto da(auto g, auto, auto, auto) { return g; }
  static auto db(auto g, auto, auto, auto) { return g; }
};
struct SubOp {
  static constexpr const char* name = "sub";
  static auto f(auto a, auto b) { return a - b; }
  static auto da(auto g, auto, auto, auto) { return g; }
  static auto db(auto g, auto, auto, auto) { return -g; }
};
struct MulOp {
  static constexpr const char* name = "mul";
  static auto f(auto a, auto b) { return a * b; }
  static auto da(auto g, auto, auto b, auto) { return g * b; }
  static auto db(auto g, auto a, auto, auto) { return g * a; }
};
struct DivOp {
  static constexpr const char* name = "div";
  static auto f(auto a, auto b) { return a / b; }
  static auto da(auto g, auto, auto b, auto) { return g / b; }
  static auto db(auto g, auto, auto b, auto y) { return -(g * y) / b; }  // -g a / b^2
};

template <class Op, Bc KA, Bc KB, class S>
void binary_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  Node<S>& b = t.node(n.in[1]);
  const Matrix<S>& av = a.val();
  const Matrix<S>& bv = b.val();
  if (a.needs_grad)
    reduce_into<KA, KA, KB>(a, n.grad(), av, bv, n.value,
                            [](auto g, auto x, auto z, auto y) { return Op::da(g, x, z, y); });
  if (b.needs_grad)
    reduce_into<KB, KA, KB>(b, n.grad(), av, bv, n.value,
                            [](auto g, auto x, auto z, auto y) { return Op::db(g, x, z, y); });
}

template <class Op, Bc KA, Bc KB, class S>
Var<S> binary_record(Tape<S>& t, Var<S> a, Var<S> b, Index rows, Index cols) {
  Node<S>& n = t.push(&binary_backward<Op, KA, KB, S>, {a, b}, Op::name);
  const Matrix<S>& av = a.value();
  const Matrix<S>& bv = b.value();
  n.value.resize(rows, cols);
  if constexpr (is_whole(KA) && is_whole(KB)) {
    n.value.array() = Op::f(whole<KA>(av), whole<KB>(bv));
  } else {
    for (Index i = 0; i < rows; ++i)
      n.value.row(i).array() = Op::f(row_of<KA>(av, i), row_of<KB>(bv, i));
  }
  return t.var(n);
}

template <class Op, class S>
Var<S> binary(Var<S> a, Var<S> b) {
  Tape<S>& t = tape_of(a, Op::name);
  t.own(b, Op::name);
  const Broadcast s = broadcast(Op::name, a.value(), b.value());
  using enum Bc;
  if (s.a == Full) {
    switch (s.b) {
      case Full:
        return binary_record<Op, Full, Full>(t, a, b, s.rows, s.cols);
      case Row:
        return binary_record<Op, Full, Row>(t, a, b, s.rows, s.cols);
      case Col:
        return binary_record<Op, Full, Col>(t, a, b, s.rows, s.cols);
      case Scalar:
        return binary_record<Op, Full, Scalar>(t, a, b, s.rows, s.cols);
    }
  }
  switch (s.a) {
    case Row:
      return binary_record<Op, Row, Full>(t, a, b, s.rows, s.cols);
    case Col:
      return binary_record<Op, Col, Full>(t, a, b, s.rows, s.cols);
    default:
      return binary_record<Op, Scalar, Full>(t, a, b, s.rows, s.cols);
  }
}

// --- unary ops with up to two scalar parameters ---------------------------------------------
// Each: f(x, s) forward, d(g, x, y, s) = g * d y / d x.

template <class Op, class S>
void unary_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  if (a.needs_grad) accumulate(a, Op::d(n.grad().array(), a.val().array(), n.value.array(), n.s));
}

template <class Op, class S>
Var<S> unary(Var<S> a, std::array<S, 2> s = {}) {
  Tape<S>& t = tape_of(a, Op::name);
  Node<S>& n = t.push(&unary_backward<Op, S>, {a}, Op::name);
  n.s = s;
  n.value = Op::f(a.value().array(), s).matrix();
  return t.var(n);
}

struct AddScalarOp {  // x + s0
  static constexpr const char* name = "add";
  static auto f(auto x, auto s) { return x + s[0]; }
  static auto d(auto g, auto, auto, auto) { return g; }
};
struct RSubScalarOp {  // s0 - x
  static constexpr const char* name = "sub";
  static auto f(auto x, auto s) { return s[0] - x; }
  static auto d(auto g, auto, auto, auto) { return -g; }
};
struct MulScalarOp {  // x * s0
  static constexpr const char* name = "mul";
  static auto f(auto x, auto s) { return x * s[0]; }
  static auto d(auto g, auto, auto, auto s) { return g * s[0]; }
};
struct DivScalarOp {  // x / s0
  static constexpr const char* name = "div";
  static auto f(auto x, auto s) { return x / s[0]; }
  static auto d(auto g, auto, auto, auto s) { return g / s[0]; }
};
struct RDivScalarOp {  // s0 / x
  static constexpr const char* name = "div";
  static auto f(auto x, auto s) { return s[0] / x; }
  static auto d(auto g, auto x, auto y, auto) { return -(g * y) / x; }
};
struct NegOp {
  static constexpr const char* name = "neg";
  static auto f(auto x, auto) { return -x; }
  static auto d(auto g, auto, auto, auto) { return -g; }
};
struct ExpOp {
  static constexpr const char* name = "exp";
  static auto f(auto x, auto) { return math::exp(x); }
  static auto d(auto g, auto, auto y, auto) { return g * y; }
};
struct LogOp {
  static constexpr const char* name = "log";
  static auto f(auto x, auto) { return math::log(x); }
  static auto d(auto g, auto x, auto, auto) { return g / x; }
};
struct SquareOp {
  static constexpr const char* name = "square";
  static auto f(auto x, auto) { return x.square(); }
  static auto d(auto g, auto x, auto, auto) { return 2 * g * x; }
};
struct SqrtOp {
  static constexpr const char* name = "sqrt";
  static auto f(auto x, auto) { return math::sqrt(x); }
  static auto d(auto g, auto, auto y, auto) { return g / (2 * y); }
};

template <class S>
using scalar_t = std::type_identity_t<S>;

}  // namespace detail

// --- broadcasting binary arithmetic ---------------------------------------------------------

template <class S>
Var<S> operator+(Var<S> a, Var<S> b) {
  return detail::binary<detail::AddOp>(a, b);
}
template <class S>
Var<S> operator-(Var<S> a, Var<S> b) {
  return detail::binary<detail::SubOp>(a, b);
}
/// Elementwise (Hadamard) product; use matmul for the matrix product.
template <class S>
Var<S> operator*(Var<S> a, Var<S> b) {
  return detail::binary<detail::MulOp>(a, b);
}
template <class S>
Var<S> operator/(Var<S> a, Var<S> b) {
  return detail::binary<detail::DivOp>(a, b);
}

// --- scalar arithmetic ----------------------------------------------------------------------

template <class S>
Var<S> operator+(Var<S> a, detail::scalar_t<S> s) {
  return detail::unary<detail::AddScalarOp>(a, {s, S(0)});
}
template <class S>
Var<S> operator+(detail::scalar_t<S> s, Var<S> a) {
  return a + s;
}
template <class S>
Var<S> operator-(Var<S> a, detail::scalar_t<S> s) {
  return detail::unary<detail::AddScalarOp>(a, {-s, S(0)});
}
template <class S>
Var<S> operator-(detail::scalar_t<S> s, Var<S> a) {
  return detail::unary<detail::RSubScalarOp>(a, {s, S(0)});
}
template <class S>
Var<S> operator*(Var<S> a, detail::scalar_t<S> s) {
  return detail::unary<detail::MulScalarOp>(a, {s, S(0)});
}
template <class S>
Var<S> operator*(detail::scalar_t<S> s, Var<S> a) {
  return a * s;
}
template <class S>
Var<S> operator/(Var<S> a, detail::scalar_t<S> s) {
  return detail::unary<detail::DivScalarOp>(a, {s, S(0)});
}
template <class S>
Var<S> operator/(detail::scalar_t<S> s, Var<S> a) {
  return detail::unary<detail::RDivScalarOp>(a, {s, S(0)});
}
template <class S>
Var<S> operator-(Var<S> a) {
  return detail::unary<detail::NegOp>(a);
}

// --- elementwise math -----------------------------------------------------------------------

template <class S>
Var<S> exp(Var<S> a) {
  return detail::unary<detail::ExpOp>(a);
}
/// Natural logarithm; d/dx = 1/x.
template <class S>
Var<S> log(Var<S> a) {
  return detail::unary<detail::LogOp>(a);
}
template <class S>
Var<S> square(Var<S> a) {
  return detail::unary<detail::SquareOp>(a);
}
/// d/dx = 1 / (2 sqrt(x)), infinite at 0.
template <class S>
Var<S> sqrt(Var<S> a) {
  return detail::unary<detail::SqrtOp>(a);
}

// --- minimum / maximum (same shape) ---------------------------------------------------------

namespace detail {

template <class S>
void same_shape(const char* op, const Matrix<S>& a, const Matrix<S>& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols())
    fail(op, "shapes " + shape_str(a) + " and " + shape_str(b) + " differ");
}

/// minimum (Max = false) or maximum (Max = true); ties send the gradient to a.
template <bool Max, class S>
void minmax_backward(Tape<S>& t, Node<S>& n) {
  Node<S>& a = t.node(n.in[0]);
  Node<S>& b = t.node(n.in[1]);
  auto pick_a = [&] {
    if constexpr (Max)
      return a.val().array() >= b.val().array();
    else
      return a.val().array() <= b.val().array();
  }();
  const auto g = n.grad().array();
  if (a.needs_grad) accumulate(a, pick_a.select(g, S(0)));
  if (b.needs_grad) accumulate(b, pick_a.select(S(0), g));
}

template <bool Max, class S>
Var<S> minmax(Var<S> a, Var<S> b) {
  const char* op = Max ? "maximum" : "minimum";
  Tape<S>& t = tape_of(a, op);
  t.own(b, op);
  same_shape(op, a.value(), b.value());
  Node<S>& n = t.push(&minmax_backward<Max, S>, {a, b}, op);
  if constexpr (Max)
    n.value = a.value().cwiseMax(b.value());
  else
    n.value = a.value().cwiseMin(b.value());
  return t.var(n);
}

}  // namespace detail

/// Elementwise minimum; where a == b the gradient goes to a.
template <class S>
Var<S> minimum(Var<S> a, Var<S> b) {
  return detail::minmax<false>(a, b);
}
/// Elementwise maximum; where a == b the gradient goes to a.
template <class S>
Var<S> maximum(Var<S> a, Var<S> b) {
  return detail::minmax<true>(a, b);
}

}  // namespace apes::ad
