// apes::nn::Linear: y = x W + b, with W stored in x out and b a 1 x out row broadcast down the
// batch.
#pragma once

#include <string>
#include <utility>

#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/nn/activation.hpp"
#include "apes/nn/init.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::nn {

template <class S>
struct Linear {
  Parameter<S> weight;  ///< in x out
  Parameter<S> bias;    ///< 1 x out

  Linear() = default;
  /// Parameters are named `name + ".weight"` and `name + ".bias"`.
  Linear(Index in, Index out, Rng& rng, Init init = Init::GlorotUniform,
         const std::string& name = "linear")
      : weight(name + ".weight", in, out), bias(name + ".bias", 1, out) {
    check(in > 0 && out > 0, "Linear needs positive input and output sizes");
    init_linear(init, weight.value, bias.value, rng);
  }

  Index in() const { return weight.rows(); }
  Index out() const { return weight.cols(); }

  /// Batched forward on the tape: x is n x in, the result n x out.
  ad::Var<S> forward(ad::Tape<S>& tape, ad::Var<S> x, Activation activation = Activation::None) {
    return affine_activate(activation, x, weight.on(tape), bias.on(tape));
  }

  /// Tape-free forward into `y` (resized to n x out). Repeated calls with one batch size
  /// allocate nothing: a batch goes through the autodiff's gemm with the caller's persistent
  /// workspace, a single row through Eigen's matrix-vector product (which needs no buffer).
  /// With `activation`, y = activation(x W + b), the bias and the activation in one pass.
  void forward(const Matrix<S>& x, Matrix<S>& y, ad::GemmWorkspace<S>& ws,
               Activation activation = Activation::None) const {
    if (x.cols() != in())
      throw Error("Linear '" + weight.name + "': input has " + std::to_string(x.cols()) +
                  " columns, expected " + std::to_string(in()));
    if (x.rows() == 1) {
      y.resize(1, out());
      y.noalias() = x * weight.value;
    } else {
      ad::gemm(y, x, ad::Trans::No, weight.value, ad::Trans::No, S(1), false, ws);
    }
    add_bias_activate(activation, y, bias.value);
  }

  ParameterList<S> parameters() { return {&weight, &bias}; }
  ConstParameterList<S> parameters() const { return {&weight, &bias}; }
};

}  // namespace apes::nn
