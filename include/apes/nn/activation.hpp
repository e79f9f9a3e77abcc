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

}  // namespace apes::nn
