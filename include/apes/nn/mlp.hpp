// apes::nn::Mlp: the paper's feedforward module (appendix D, table "Feedforward Module"):
// hidden layers (512, 512), ReLU hidden activation, linear output. Sizes and activations are
// configurable; weights start Glorot-uniform with zero biases by default (the Keras default that
// softlearning, the paper's code base, uses), or any other nn::Init.
//
// Two forward paths share the same parameters:
//  - forward(tape, x): batched, on the tape, for training;
//  - forward(x, workspace): tape-free inference that writes into the workspace's buffers, so
//    repeated calls with the same batch size (e.g. batch-1 rollouts) allocate nothing after the
//    first call.
#pragma once

#include <span>
#include <string>
#include <utility>
#include <vector>

#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/nn/activation.hpp"
#include "apes/nn/init.hpp"
#include "apes/nn/linear.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::nn {

struct MlpConfig {
  Index in = 0;
  std::vector<Index> hidden = {512, 512};  // appendix D: (512, 512)
  Index out = 0;
  Activation activation = Activation::Relu;  // appendix D: relu hidden activation
  Activation output = Activation::None;      // appendix D: linear output
  Init init = Init::GlorotUniform;
};

/// Buffers of the tape-free forward pass, one per layer. Keep one per caller and reuse it.
template <class S>
struct MlpWorkspace {
  std::vector<Matrix<S>> layers;  ///< layer l's output
  ad::GemmWorkspace<S> gemm;      ///< packing buffers of the products
};

template <class S>
class Mlp {
 public:
  Mlp() = default;
  /// Layer l's parameters are named `name.l.weight` and `name.l.bias`.
  Mlp(MlpConfig config, Rng& rng, const std::string& name = "mlp") : config_(std::move(config)) {
    check(config_.in > 0, "Mlp: config.in must be positive");
    check(config_.out > 0, "Mlp: config.out must be positive");
    Index fan_in = config_.in;
    std::size_t l = 0;
    for (Index h : config_.hidden) {
      check(h > 0, "Mlp: hidden sizes must be positive");
      layers_.emplace_back(fan_in, h, rng, config_.init, name + "." + std::to_string(l++));
      fan_in = h;
    }
    layers_.emplace_back(fan_in, config_.out, rng, config_.init, name + "." + std::to_string(l));
  }

  const MlpConfig& config() const { return config_; }
  Index in() const { return config_.in; }
  Index out() const { return config_.out; }
  std::span<Linear<S>> layers() { return layers_; }
  std::span<const Linear<S>> layers() const { return layers_; }

  /// Batched forward on the tape: x is n x in, the result n x out.
  ad::Var<S> forward(ad::Tape<S>& tape, ad::Var<S> x) {
    check(!layers_.empty(), "Mlp: forward on a default-constructed network");
    for (std::size_t l = 0; l < layers_.size(); ++l)
      x = layers_[l].forward(tape, x, activation_of(l));
    return x;
  }

  /// Tape-free forward: x is n x in; the result (n x out) lives in `ws` until its next use.
  const Matrix<S>& forward(const Matrix<S>& x, MlpWorkspace<S>& ws) const {
    check(!layers_.empty(), "Mlp: forward on a default-constructed network");
    if (ws.layers.size() != layers_.size()) ws.layers.resize(layers_.size());
    layers_[0].forward(x, ws.layers[0], ws.gemm, activation_of(0));
    for (std::size_t l = 1; l < layers_.size(); ++l)
      layers_[l].forward(ws.layers[l - 1], ws.layers[l], ws.gemm, activation_of(l));
    return ws.layers.back();
  }

  /// Convenience: tape-free forward with a fresh workspace (allocates; not for hot loops).
  Matrix<S> predict(const Matrix<S>& x) const {
    MlpWorkspace<S> ws;
    return forward(x, ws);
  }

  ParameterList<S> parameters() {
    ParameterList<S> out;
    for (auto& layer : layers_) {
      out.push_back(&layer.weight);
      out.push_back(&layer.bias);
    }
    return out;
  }
  ConstParameterList<S> parameters() const {
    ConstParameterList<S> out;
    for (const auto& layer : layers_) {
      out.push_back(&layer.weight);
      out.push_back(&layer.bias);
    }
    return out;
  }

 private:
  Activation activation_of(std::size_t l) const {
    return l + 1 == layers_.size() ? config_.output : config_.activation;
  }

  MlpConfig config_;
  std::vector<Linear<S>> layers_;
};

}  // namespace apes::nn
