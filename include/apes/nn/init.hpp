// Weight initialisers. Every one takes the Rng explicitly and fills in storage order, so a seed
// fixes a network's initial weights exactly.
//
// Weights of a Linear layer are stored in x out (forward is X W + b), so fan_in = rows and
// fan_out = cols.
#pragma once

#include <cmath>
#include <string_view>

#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"

namespace apes::nn {

/// Fills `m` with independent draws from U(-bound, bound).
template <class S>
void uniform_init(Matrix<S>& m, double bound, Rng& rng) {
  S* data = m.data();
  for (Index i = 0; i < m.size(); ++i) data[i] = static_cast<S>(rng.uniform(-bound, bound));
}

/// Glorot / Xavier uniform: U(-sqrt(6 / (fan_in + fan_out)), +...). The Keras and TensorFlow
/// default for Dense kernels, hence softlearning's (the paper's code base, appendix D).
template <class S>
void glorot_uniform(Matrix<S>& w, Rng& rng) {
  check(w.size() > 0, "glorot_uniform needs a non-empty matrix");
  uniform_init(w, std::sqrt(6.0 / static_cast<double>(w.rows() + w.cols())), rng);
}

/// He / Kaiming uniform for ReLU (gain sqrt 2): U(-sqrt(6 / fan_in), +...).
template <class S>
void he_uniform(Matrix<S>& w, Rng& rng) {
  check(w.size() > 0, "he_uniform needs a non-empty matrix");
  uniform_init(w, std::sqrt(6.0 / static_cast<double>(w.rows())), rng);
}

/// PyTorch's nn.Linear default: kaiming_uniform_(a = sqrt 5) for the weight, which is
/// U(-1/sqrt(fan_in), +1/sqrt(fan_in)); the bias uses the same bound.
template <class S>
void torch_linear_init(Matrix<S>& w, Matrix<S>& b, Rng& rng) {
  check(w.size() > 0, "torch_linear_init needs a non-empty weight");
  const double bound = 1.0 / std::sqrt(static_cast<double>(w.rows()));
  uniform_init(w, bound, rng);
  uniform_init(b, bound, rng);
}

template <class S>
void zeros_init(Matrix<S>& m) {
  m.setZero();
}

/// How a Linear layer's weight and bias start.
enum class Init {
  GlorotUniform,  ///< Glorot-uniform weight, zero bias (Keras / softlearning default)
  HeUniform,      ///< He-uniform weight, zero bias
  TorchDefault,   ///< PyTorch nn.Linear default (weight and bias U(+-1/sqrt(fan_in)))
  Zeros,          ///< everything zero (e.g. a last layer that must start at the origin)
};

constexpr std::string_view to_string(Init init) {
  switch (init) {
    case Init::GlorotUniform:
      return "glorot_uniform";
    case Init::HeUniform:
      return "he_uniform";
    case Init::TorchDefault:
      return "torch_default";
    case Init::Zeros:
      return "zeros";
  }
  return "?";
}

/// Initialises a Linear layer's weight (in x out) and bias (1 x out).
template <class S>
void init_linear(Init init, Matrix<S>& w, Matrix<S>& b, Rng& rng) {
  switch (init) {
    case Init::GlorotUniform:
      glorot_uniform(w, rng);
      b.setZero();
      return;
    case Init::HeUniform:
      he_uniform(w, rng);
      b.setZero();
      return;
    case Init::TorchDefault:
      torch_linear_init(w, b, rng);
      return;
    case Init::Zeros:
      w.setZero();
      b.setZero();
      return;
  }
}

}  // namespace apes::nn
