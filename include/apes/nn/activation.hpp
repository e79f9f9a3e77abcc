// Activations of the feedforward module: ReLU, tanh or none (linear), on the tape and in place.
#pragma once

#include <string_view>

#include "apes/autodiff.hpp"
#include "apes/core/math.hpp"
#include "apes/core/types.hpp"

namespace apes::nn {

enum class Activation { None, Relu, Tanh };

constexpr std::string_view to_string(Activation a) {
  switch (a) {
    case Activation::None:
      return "none";
    case Activation::Relu:
      return "relu";
    case Activation::Tanh:
      return "tanh";
  }
  return "?";
}

template <class S>
ad::Var<S> activate(Activation a, ad::Var<S> x) {
  switch (a) {
    case Activation::None:
      return x;
    case Activation::Relu:
      return ad::relu(x);
    case Activation::Tanh:
      return ad::tanh(x);
  }
  return x;
}

/// activation(x w + b) on the tape: one node for ReLU (ad::affine_relu), else the activation of
/// ad::affine; the bits of activate(a, ad::affine(x, w, b)) either way.
template <class S>
ad::Var<S> affine_activate(Activation a, ad::Var<S> x, ad::Var<S> w, ad::Var<S> b) {
  if (a == Activation::Relu) return ad::affine_relu(x, w, b);
  return activate(a, ad::affine(x, w, b));
}

/// Applies the activation in place (tape-free inference path; no allocation).
template <class S>
void activate_inplace(Activation a, Matrix<S>& x) {
  switch (a) {
    case Activation::None:
      return;
    case Activation::Relu:
      x = x.cwiseMax(S(0));
      return;
    case Activation::Tanh:
      x = math::tanh(x.array()).matrix();
      return;
  }
}

/// x <- a(x + bias) with bias (1 x cols) added to every row: one pass for ReLU and None, the
/// same operations as `x.rowwise() += bias; activate_inplace(a, x)`.
template <class S>
void add_bias_activate(Activation a, Matrix<S>& x, const Matrix<S>& bias) {
  if (a == Activation::Relu) {
    x = (x.rowwise() + bias.row(0)).cwiseMax(S(0));
    return;
  }
  x.rowwise() += bias.row(0);
  activate_inplace(a, x);
}

}  // namespace apes::nn
