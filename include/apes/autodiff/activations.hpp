// Activations: relu, tanh, sigmoid, softplus, clamp. Forward and backward side by side; the
// tape-free forward math lives in apes::ad::eval and the tape ops call it.
#pragma once

#include <Eigen/Core>

#include "apes/autodiff/elementwise.hpp"
#include "apes/autodiff/tape.hpp"
#include "apes/core/math.hpp"

namespace apes::ad {

namespace detail {

/// g where y > 0, else 0, vectorised (Eigen's comparisons have no packet path).
template <class S>
struct ReluGradFunctor {
  S operator()(const S& g, const S& y) const { return y > S(0) ? g : S(0); }
  template <class P>
  P packetOp(const P& g, const P& y) const {
    using namespace Eigen::internal;
    return pand(g, pcmp_lt(pzero(y), y));
  }
};

/// g where lo <= x <= hi, else 0, vectorised.
template <class S>
struct WindowGradFunctor {
  S lo, hi;
  S operator()(const S& g, const S& x) const { return (lo <= x && x <= hi) ? g : S(0); }
  template <class P>
  P packetOp(const P& g, const P& x) const {
    using namespace Eigen::internal;
    return pand(g, pand(pcmp_le(pset1<P>(lo), x), pcmp_le(x, pset1<P>(hi))));
  }
};

}  // namespace detail
}  // namespace apes::ad

namespace Eigen::internal {
template <class S>
struct functor_traits<apes::ad::detail::ReluGradFunctor<S>> {
  enum { Cost = 2 * NumTraits<S>::AddCost, PacketAccess = packet_traits<S>::Vectorizable };
};
template <class S>
struct functor_traits<apes::ad::detail::WindowGradFunctor<S>> {
  enum { Cost = 3 * NumTraits<S>::AddCost, PacketAccess = packet_traits<S>::Vectorizable };
};
}  // namespace Eigen::internal

namespace apes::ad {

namespace detail {
/// log(1 + e^x) as an array expression, stable for large |x|: max(x, 0) + log1p(e^-|x|).
template <class A>
auto softplus_array(const A& x) {
  using S = typename A::Scalar;
  return x.max(S(0)) + math::log1p(math::exp(-x.abs()));
}
}  // namespace detail

namespace eval {

/// log(1 + e^x), stable for large |x|: max(x, 0) + log1p(e^-|x|).
template <class Derived>
Matrix<typename Derived::Scalar> softplus(const Eigen::MatrixBase<Derived>& x) {
  return detail::softplus_array(x.array()).matrix();
}
/// 1 / (1 + e^-x).
template <class Derived>
Matrix<typename Derived::Scalar> sigmoid(const Eigen::MatrixBase<Derived>& x) {
  return math::sigmoid(x.array()).matrix();
}

}  // namespace eval

namespace detail {

struct ReluOp {
  static constexpr const char* name = "relu";
  static auto f(auto x, auto) { return x.max(typename decltype(x)::Scalar(0)); }
  static auto d(auto g, auto, auto y, auto) {
    using S = typename decltype(g)::Scalar;
    return g.binaryExpr(y, ReluGradFunctor<S>());
  }
};
struct TanhOp {
  static constexpr const char* name = "tanh";
  static auto f(auto x, auto) { return math::tanh(x); }
  static auto d(auto g, auto, auto y, auto) {
    using S = typename decltype(g)::Scalar;
    return g * (S(1) - y.square());
  }
};
struct SigmoidOp {
  static constexpr const char* name = "sigmoid";
  static auto f(auto x, auto) { return math::sigmoid(x); }
  static auto d(auto g, auto, auto y, auto) {
    using S = typename decltype(g)::Scalar;
    return g * y * (S(1) - y);
  }
};
struct SoftplusOp {
  static constexpr const char* name = "softplus";
  static auto f(auto x, auto) { return softplus_array(x); }
  // d/dx softplus(x) = sigmoid(x) = 1 - e^{-softplus(x)} = -expm1(-y), accurate for all x.
  static auto d(auto g, auto, auto y, auto) { return g * -math::expm1(-y); }
};
struct ClampOp {
  static constexpr const char* name = "clamp";
  static auto f(auto x, auto s) { return x.max(s[0]).min(s[1]); }
  static auto d(auto g, auto x, auto, auto s) {
    using S = typename decltype(g)::Scalar;
    return g.binaryExpr(x, WindowGradFunctor<S>{s[0], s[1]});
  }
};

}  // namespace detail

/// max(x, 0); the gradient at x = 0 is taken as 0.
template <class S>
Var<S> relu(Var<S> a) {
  return detail::unary<detail::ReluOp>(a);
}
template <class S>
Var<S> tanh(Var<S> a) {
  return detail::unary<detail::TanhOp>(a);
}
template <class S>
Var<S> sigmoid(Var<S> a) {
  return detail::unary<detail::SigmoidOp>(a);
}
/// log(1 + e^x), computed stably (see eval::softplus); d/dx = sigmoid(x).
template <class S>
Var<S> softplus(Var<S> a) {
  return detail::unary<detail::SoftplusOp>(a);
}
/// min(max(x, lo), hi). Gradient: 1 strictly inside (lo, hi), 0 strictly outside, and 1 AT the
/// bounds (x == lo or x == hi counts as inside, as in PyTorch), so a value sitting exactly on a
/// bound (e.g. initialised there) can still be moved back inside by its gradient.
template <class S>
Var<S> clamp(Var<S> a, detail::scalar_t<S> lo, detail::scalar_t<S> hi) {
  if (!(lo <= hi))
    detail::fail("clamp", "the lower bound " + std::to_string(lo) + " exceeds the upper bound " +
                              std::to_string(hi));
  return detail::unary<detail::ClampOp>(a, {lo, hi});
}

}  // namespace apes::ad
