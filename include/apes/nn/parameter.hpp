// apes::nn::Parameter: a trainable matrix (value and gradient) with a name.
//
// A parameter lives outside the tape. Each training step binds it as a tape leaf with on(tape);
// Tape::backward then ACCUMULATES into grad, so call zero_grad() (or nn::zero_grad(list)) before
// the next backward pass. Names identify parameters in saved files ("policy.0.weight").
#pragma once

#include <concepts>
#include <ranges>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "apes/autodiff.hpp"
#include "apes/core/types.hpp"

namespace apes::nn {

template <class S>
struct Parameter {
  using Scalar = S;

  std::string name;
  Matrix<S> value;
  Matrix<S> grad;

  Parameter() = default;
  Parameter(std::string n, Matrix<S> v)
      : name(std::move(n)),
        value(std::move(v)),
        grad(Matrix<S>::Zero(value.rows(), value.cols())) {}
  Parameter(std::string n, Index rows, Index cols)
      : Parameter(std::move(n), Matrix<S>::Zero(rows, cols)) {}

  Index rows() const { return value.rows(); }
  Index cols() const { return value.cols(); }
  Index size() const { return value.size(); }

  /// Binds this parameter as a leaf of `tape`: the value is referenced, backward adds into grad.
  ad::Var<S> on(ad::Tape<S>& tape) { return tape.leaf(value, grad); }

  void zero_grad() { grad.setZero(value.rows(), value.cols()); }
};

/// The list of parameters of a module, in a fixed order (optimiser state follows this order).
template <class S>
using ParameterList = std::vector<Parameter<S>*>;
template <class S>
using ConstParameterList = std::vector<const Parameter<S>*>;

namespace detail {
template <class T>
struct is_parameter : std::false_type {};
template <class S>
struct is_parameter<Parameter<S>> : std::true_type {};
}  // namespace detail

/// A range of pointers to parameters (ParameterList, ConstParameterList, a span, an array...).
template <class R>
concept ParameterRange = std::ranges::forward_range<R> &&
    std::is_pointer_v<std::ranges::range_value_t<R>> && detail::is_parameter<
        std::remove_cv_t<std::remove_pointer_t<std::ranges::range_value_t<R>>>>::value;

/// A range of pointers to mutable parameters.
template <class R>
concept MutableParameterRange =
    ParameterRange<R> && !std::is_const_v<std::remove_pointer_t<std::ranges::range_value_t<R>>>;

/// The scalar type of the parameters in a ParameterRange.
template <ParameterRange R>
using parameter_scalar_t =
    typename std::remove_cv_t<std::remove_pointer_t<std::ranges::range_value_t<R>>>::Scalar;

template <class R>
requires MutableParameterRange<R>
void zero_grad(R&& params) {
  for (auto* p : params) p->zero_grad();
}

/// Total number of scalars in a parameter list.
template <ParameterRange R>
Index parameter_count(const R& params) {
  Index n = 0;
  for (const auto* p : params) n += p->size();
  return n;
}

/// Concatenates two parameter lists (e.g. an actor's and a critic's).
template <class S>
ParameterList<S> concat(ParameterList<S> a, const ParameterList<S>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

}  // namespace apes::nn
