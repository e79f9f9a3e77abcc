// Elementwise functions that give the same bits for an element wherever it is computed.
//
// Why: a vectorised Eigen expression such as `x.array().exp()` computes whole packets with
// Eigen's polynomial and the elements left over at the end of a row with the C library's scalar
// `expf`, and a scalar `std::exp` is whatever variant glibc chose for this CPU at load time
// (its FMA, FMA4, AVX or SSE2 build) and whatever this glibc release implements. So one element's
// value depended on its column, on the batch size, on the CPU's features and on the C library.
// Here every function is one packet algorithm (Eigen's, at the instruction set this binary was
// compiled for) and the scalar form is one lane of it: `math::exp(x)` broadcasts x to a packet
// and keeps lane 0, and the Eigen functors below give the same packet algorithm to the bulk of an
// array expression and the same one-lane form to its tail. The result depends only on the
// compiler, the compile flags and Eigen's version, not on the CPU it runs on nor on libm
// (docs/reproduce.md, "Same seed, another CPU").
//
// The square root is the exact instruction, never Eigen's fast-math estimate (sqrt_packet).
//
// Conventions, for float and double alike: exp underflows to exactly 0 below the packet
// algorithm's range (Eigen's clamp would return the smallest normal instead), NaN in gives NaN
// out, exp(+inf) = +inf, log(0) = -inf, log of a negative number is NaN. Accuracy: a few ULP
// (tests/core/test_math.cpp measures it against the C library over wide ranges).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <concepts>
#include <limits>
#include <type_traits>

namespace apes::math {

namespace detail {

namespace ei = Eigen::internal;

/// The full packet of scalar S at this build's instruction set (S itself when not vectorised).
template <class S>
using Packet = typename ei::packet_traits<S>::type;

template <class P>
using ScalarOf = typename ei::unpacket_traits<P>::type;

template <class P>
P cst(double v) {
  return ei::pset1<P>(ScalarOf<P>(v));
}

/// x where x is NaN, r elsewhere.
template <class P>
P keep_nan(const P& x, const P& r) {
  return ei::pselect(ei::pcmp_eq(x, x), r, x);
}

/// The lowest argument of the packet exp (Eigen clamps below it; below it we return 0).
template <class S>
constexpr double exp_lo() {
  return std::is_same_v<S, float> ? -88.723 : -709.784;
}

template <class P>
P exp_packet(const P& x) {
  using S = ScalarOf<P>;
  const P r = ei::pexp(x);
  const P zero = ei::pzero(x);
  return keep_nan(x, ei::pselect(ei::pcmp_lt(x, cst<P>(exp_lo<S>())), zero, r));
}

template <class P>
P log_packet(const P& x) {
  return keep_nan(x, ei::plog(x));
}

template <class P>
P log1p_packet(const P& x) {
  // Kahan's log1p on the packet log (Eigen's generic_plog1p), for float and double alike.
  return keep_nan(x, ei::generic_plog1p(x));
}

template <class P>
P expm1_packet(const P& x) {
  // Kahan's expm1 on the packet exp; below exp's range exp(x) - 1 is -1 to every digit.
  using S = ScalarOf<P>;
  const P r = ei::generic_expm1(x);
  return keep_nan(x, ei::pselect(ei::pcmp_lt(x, cst<P>(exp_lo<S>())), cst<P>(-1.0), r));
}

template <class P>
P tanh_packet(const P& x) {
  using S = ScalarOf<P>;
  if constexpr (std::is_same_v<S, float>) {
    // Eigen's rational approximation (its float tanh): exact -1/+1 beyond |x| ~ 9, x near 0.
    return keep_nan(x, ei::ptanh(x));
  } else {
    // tanh(x) = sign(x) * -expm1(-2|x|) / (2 + expm1(-2|x|)): no cancellation near 0, and
    // +-1 exactly once exp(-2|x|) is below half an ULP of 1.
    const P ax = ei::pabs(x);
    const P e = expm1_packet(ei::pmul(cst<P>(-2.0), ax));
    const P t = ei::pdiv(ei::pnegate(e), ei::padd(cst<P>(2.0), e));
    return keep_nan(x, ei::pselect(ei::pcmp_lt(x, ei::pzero(x)), ei::pnegate(t), t));
  }
}

template <class P>
P sigmoid_packet(const P& x) {
  // 1 / (1 + e^-x) for x >= 0 and e^x / (1 + e^x) below: never exp of a large positive number.
  const P e = exp_packet(ei::pnegate(ei::pabs(x)));  // e^-|x| in (0, 1]
  const P one = cst<P>(1.0);
  const P d = ei::padd(one, e);
  const P r = ei::pselect(ei::pcmp_lt(x, ei::pzero(x)), ei::pdiv(e, d), ei::pdiv(one, d));
  return keep_nan(x, r);
}

/// The correctly rounded square root of every lane. Not Eigen's psqrt: under EIGEN_FAST_MATH (its
/// default) Eigen computes a float packet's square root from the CPU's reciprocal-square-root
/// estimate (vrsqrtps) and one Newton step, and that estimate differs between CPU vendors, so
/// the same binary gave other bits on an Intel CPU than on an AMD one. sqrtps is exact on all.
template <class P>
P sqrt_packet(const P& x) {
  using S = ScalarOf<P>;
  constexpr int lanes = ei::unpacket_traits<P>::size;
  if constexpr (std::is_same_v<P, S>) {
    return std::sqrt(x);
  } else if constexpr (std::is_same_v<S, double>) {
    return ei::psqrt(x);  // Eigen's double square roots are the exact instruction everywhere
#if defined(EIGEN_VECTORIZE_AVX512)
  } else if constexpr (lanes == 16) {
    return _mm512_sqrt_ps(x);
#endif
#if defined(EIGEN_VECTORIZE_AVX)
  } else if constexpr (lanes == 8) {
    return _mm256_sqrt_ps(x);
#endif
#if defined(EIGEN_VECTORIZE_SSE2)
  } else if constexpr (lanes == 4) {
    return _mm_sqrt_ps(x);
#endif
  } else {
    static_assert(lanes == 0, "sqrt_packet: no exact square root for this float packet; add it");
    return x;
  }
}

/// Lane 0 of `f` applied to a packet holding x in every lane.
template <class S, class F>
S one_lane(S x, F f) {
  if constexpr (ei::packet_traits<S>::Vectorizable) {
    return ei::pfirst(f(ei::pset1<Packet<S>>(x)));
  } else {
    return f(x);
  }
}

}  // namespace detail

// --- the functions: one list, three forms ----------------------------------------------------
//
// APES_MATH_FUNCTIONS(X) calls X(Name, fn, cost) once per function; from it come the scalar
// math::fn(S) (one lane of the packet algorithm detail::fn_packet), the Eigen functor NameOp (the
// packet algorithm on an expression's bulk, the scalar on its tail), math::fn(array) and the
// functor's traits.
#define APES_MATH_FUNCTIONS(X) \
  X(Sqrt, sqrt, 10)            \
  X(Exp, exp, 20)              \
  X(Log, log, 20)              \
  X(Log1p, log1p, 30)          \
  X(Expm1, expm1, 40)          \
  X(Tanh, tanh, 30)            \
  X(Sigmoid, sigmoid, 30)

#define APES_MATH_SCALAR(Name, fn, cost)                                                   \
  template <std::floating_point S>                                                         \
  S fn(S x) {                                                                              \
    return detail::one_lane(x, [](const auto& p) { return detail::fn##_packet(p); });      \
  }
APES_MATH_FUNCTIONS(APES_MATH_SCALAR)
#undef APES_MATH_SCALAR

/// atanh(x) = log1p(2x / (1 - x)) / 2.
template <std::floating_point S>
S atanh(S x) {
  return S(0.5) * log1p(S(2) * x / (S(1) - x));
}
/// log(1 + e^x), stable for large |x|: max(x, 0) + log1p(e^-|x|).
template <std::floating_point S>
S softplus(S x) {
  return (x > S(0) ? x : S(0)) + log1p(exp(-(x < S(0) ? -x : x)));
}
/// log(2 pi) / 2, the Gaussian log-density's constant.
template <class S>
inline constexpr S half_log_2pi = S(0.91893853320467274178);

/// b^n for an integer n >= 0 by repeated squaring: the same multiplications everywhere.
inline double pow_int(double b, unsigned long long n) {
  double r = 1.0;
  while (n != 0) {
    if (n & 1ULL) r *= b;
    b *= b;
    n >>= 1;
  }
  return r;
}

#define APES_MATH_ARRAY(Name, fn, cost)                 \
  struct Name##Op {                                     \
    template <class S>                                  \
    S operator()(const S& x) const {                    \
      return math::fn(x);                               \
    }                                                   \
    template <class P>                                  \
    P packetOp(const P& x) const {                      \
      return detail::fn##_packet(x);                    \
    }                                                   \
  };                                                    \
  template <class D>                                    \
  auto fn(const Eigen::ArrayBase<D>& x) {               \
    return x.unaryExpr(Name##Op{});                     \
  }
APES_MATH_FUNCTIONS(APES_MATH_ARRAY)
#undef APES_MATH_ARRAY

}  // namespace apes::math

// Eigen vectorises a custom functor only when its traits say it has a packet form.
namespace Eigen::internal {
#define APES_MATH_TRAITS(Name, fn, cost)   \
  template <>                              \
  struct functor_traits<apes::math::Name##Op> { \
    enum { Cost = cost, PacketAccess = 1 };  \
  };
APES_MATH_FUNCTIONS(APES_MATH_TRAITS)
#undef APES_MATH_TRAITS
}  // namespace Eigen::internal

#undef APES_MATH_FUNCTIONS
