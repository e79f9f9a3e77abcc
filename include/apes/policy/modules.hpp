// Networks for the specs of policy/spec.hpp. Every module is the paper's feedforward module
// (appendix D table "Feedforward Module": an MLP, relu hidden layers, linear output) behind its
// information gating function, and runs two ways on the same parameters:
//   - batched on the tape (training): `forward(tape, x)` with x n x input_size;
//   - tape-free (rollouts, batch 1): `forward(x, workspace)`; after the first call with a given
//     batch size it allocates nothing.
// Inputs are the raw IGF values (igf::Input<G, E>::write); an attentive IGF applies its mask here.
//
//   HighLevelNet<HighLevel<Categorical<K>, G>, E>   x -> K logits (IGF None: K free logits)
//   LowLevelNet<LowLevel<Tanh, G>, E, K>            x -> K means and K log-stds at once
//                                                   (n x 2 K d: means in columns [z d, (z+1) d),
//                                                   log-stds after them), so the mixture over z
//                                                   is exact in one forward pass
//   FlatNet<Flat<Tanh, G>, E>                       x -> mean and log-std (n x 2 d)
// Parameters are named `<name>.<layer>.weight`, `<name>.mask.logits`, ... for checkpoints.
#pragma once

#include <algorithm>
#include <string>
#include <vector>

#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/dist/tanh_gaussian.hpp"
#include "apes/env/concepts.hpp"
#include "apes/igf.hpp"
#include "apes/nn/mlp.hpp"
#include "apes/nn/parameter.hpp"
#include "apes/policy/spec.hpp"

namespace apes {

/// Sizes and initialisation of one module.
struct ModuleConfig {
  std::vector<Index> hidden = {512, 512};  // appendix D: (512, 512), relu
  nn::Init init = nn::Init::GlorotUniform;
  Tanh tanh{};  // log-std bounds of an action distribution (ignored by high levels)
  igf::MaskForm mask_form = igf::MaskForm::Rescaled;  // an attentive IGF's mask (igf/mask.hpp)
  // Multiply the input by igf::input_scale<G, E>() before the mask (the environment must state
  // its observation scale); off: the raw values.
  bool scale_inputs = false;
  // Leave the history's validity flags out (the paper's input: zero padding alone,
  // docs/fidelity.md section 8): a fixed window multiplies them by 0, an attentive IGF's mask
  // leaves them outside its support. Off: the flags are inputs like any other.
  bool drop_validity_flags = false;
};

namespace policy_detail {

/// A matrix that lives outside the tape, recorded without a copy (it must outlive backward).
template <class S>
ad::Var<S> view(ad::Tape<S>& tape, const Matrix<S>& x) {
  return tape.var(tape.push_view(x));
}

/// The IGF in front of a network: checks widths and applies an attentive IGF's mask.
template <class G, Environment E, class S>
class Gate {
 public:
  static constexpr Index size = static_cast<Index>(igf::input_size_v<G, E>);
  static constexpr bool attentive = igf::Attentive<G>;

  Gate() = default;
  Gate(const std::string& name, const ModuleConfig& config) {
    std::vector<bool> flags;  // true at the validity flags, when they are dropped
    if (config.drop_validity_flags) {
      const auto cols = igf::validity_columns<G, E>();
      if (!cols.empty()) {
        flags.assign(static_cast<std::size_t>(size), false);
        for (const Index j : cols) flags[static_cast<std::size_t>(j)] = true;
      }
    }
    if constexpr (attentive) mask_ = igf::Mask<S>(size, name + ".mask", config.mask_form, flags);
    if (config.scale_inputs) {
      if constexpr (size > 0 && igf::ScaledObservations<E>) {
        const auto scale = igf::input_scale<G, E>();
        scale_.resize(1, size);
        for (Index j = 0; j < size; ++j) scale_(0, j) = static_cast<S>(scale[j]);
      } else if constexpr (size > 0) {
        throw Error("scale_inputs needs the environment to state its observation_scale", name);
      }
    }
    if (!attentive && !flags.empty()) {
      if (scale_.size() == 0) scale_ = Matrix<S>::Ones(1, size);
      for (Index j = 0; j < size; ++j)
        if (flags[static_cast<std::size_t>(j)]) scale_(0, j) = 0;
      kept_ = size - static_cast<Index>(std::count(flags.begin(), flags.end(), true));
    }
  }

  ad::Var<S> forward(ad::Tape<S>& tape, const Matrix<S>& x, const std::string& who) {
    check_width(x, who);
    ad::Var<S> in = view(tape, x);
    if (scale_.size() > 0) in = in * view(tape, scale_);
    if constexpr (attentive) {
      return mask_.apply(tape, in);
    } else {
      return in;
    }
  }
  /// Tape-free: x itself, or x scaled and under the mask, copied into `buffer`.
  const Matrix<S>& forward(const Matrix<S>& x, Matrix<S>& buffer, const std::string& who) const {
    check_width(x, who);
    if (!attentive && scale_.size() == 0) return x;
    buffer = x;
    if (scale_.size() > 0) buffer.array().rowwise() *= scale_.row(0).array();
    if constexpr (attentive) mask_.apply_inplace(buffer);
    return buffer;
  }

  igf::Mask<S>& mask() requires attentive { return mask_; }
  const igf::Mask<S>& mask() const requires attentive { return mask_; }
  nn::ParameterList<S> parameters() {
    if constexpr (attentive) return mask_.parameters();
    return {};
  }
  /// H(m) in log10 units: the learnt mask's, or log10(inputs) for a hard mask (Table 4): every
  /// input, or those left after dropping the validity flags.
  double entropy_log10() const {
    if constexpr (attentive) {
      return mask_.entropy_log10();
    } else {
      if (kept_ != size) return math::log(static_cast<double>(kept_)) / math::log(10.0);
      return igf::hard_mask_entropy_log10<G, E>();
    }
  }

 private:
  static void check_width(const Matrix<S>& x, const std::string& who) {
    if (x.cols() != size)
      throw Error("input has " + std::to_string(x.cols()) + " columns, the IGF " + igf::name<G>() +
                      " gives " + std::to_string(size),
                  who);
  }
  struct Empty {};
  [[no_unique_address]] std::conditional_t<attentive, igf::Mask<S>, Empty> mask_{};
  Matrix<S> scale_;    // 1 x size, or empty (no scaling)
  Index kept_ = size;  // a hard mask's inputs after dropping the validity flags
};

inline nn::MlpConfig mlp_config(Index in, Index out, const ModuleConfig& c) {
  nn::MlpConfig m;
  m.in = in;
  m.hidden = c.hidden;
  m.out = out;
  m.init = c.init;
  return m;
}

}  // namespace policy_detail

// --- high level --------------------------------------------------------------------------------

template <HighLevelSpec H, Environment E, class S = Real>
class HighLevelNet {
 public:
  using Spec = H;
  using G = typename H::igf;
  static constexpr Index latents = H::latents;
  static constexpr Index input_size = static_cast<Index>(igf::input_size_v<G, E>);
  static constexpr bool attentive = igf::Attentive<G>;
  static constexpr bool input_free = input_size == 0;

  struct Workspace {
    nn::MlpWorkspace<S> mlp;
    Matrix<S> masked;
    Matrix<S> logits;
  };

  HighLevelNet() = default;
  HighLevelNet(const ModuleConfig& config, Rng& rng, const std::string& name)
      : name_(name), gate_(name, config) {
    if constexpr (input_free) {
      logits_ = nn::Parameter<S>(name + ".logits", Matrix<S>::Zero(1, latents));
    } else {
      mlp_ = nn::Mlp<S>(policy_detail::mlp_config(input_size, latents, config), rng, name);
    }
  }

  /// Logits of pi^H(z | x) on the tape: n x K. x is n x input_size (n x 0 for IGF None).
  ad::Var<S> forward(ad::Tape<S>& tape, const Matrix<S>& x) {
    if constexpr (input_free) {
      return tape.constant(Matrix<S>::Zero(x.rows(), latents)) + logits_.on(tape);
    } else {
      return mlp_.forward(tape, gate_.forward(tape, x, name_));
    }
  }
  /// Tape-free logits (n x K), valid until the workspace's next use.
  const Matrix<S>& forward(const Matrix<S>& x, Workspace& ws) const {
    if constexpr (input_free) {
      ws.logits.resize(x.rows(), latents);
      ws.logits.rowwise() = logits_.value.row(0);
      return ws.logits;
    } else {
      return mlp_.forward(gate_.forward(x, ws.masked, name_), ws.mlp);
    }
  }

  /// The network's parameters (without the mask's).
  nn::ParameterList<S> parameters() {
    if constexpr (input_free) {
      return {&logits_};
    } else {
      return mlp_.parameters();
    }
  }
  /// The mask's logits (empty for a hard IGF).
  nn::ParameterList<S> mask_parameters() { return gate_.parameters(); }
  nn::ParameterList<S> all_parameters() { return nn::concat(parameters(), mask_parameters()); }

  igf::Mask<S>& mask() requires attentive { return gate_.mask(); }
  const igf::Mask<S>& mask() const requires attentive { return gate_.mask(); }
  double mask_entropy_log10() const { return gate_.entropy_log10(); }
  const std::string& name() const { return name_; }

 private:
  std::string name_;
  policy_detail::Gate<G, E, S> gate_;
  nn::Mlp<S> mlp_;
  nn::Parameter<S> logits_;
};

// --- low level ---------------------------------------------------------------------------------

/// Means and log-stds of all K latents' Gaussians (pre-squash), each n x (K d).
template <class T>
struct GaussianHeads {
  T mean;
  T log_std;
};

template <LowLevelSpec L, Environment E, int K, class S = Real>
class LowLevelNet {
 public:
  using Spec = L;
  using G = typename L::igf;
  static constexpr Index latents = K;
  static constexpr Index action_dim = static_cast<Index>(E::action_dim);
  static constexpr Index input_size = static_cast<Index>(igf::input_size_v<G, E>);
  static constexpr Index width = latents * action_dim;

  struct Workspace {
    nn::MlpWorkspace<S> mlp;
    Matrix<S> masked;
  };

  LowLevelNet() = default;
  LowLevelNet(const ModuleConfig& config, Rng& rng, const std::string& name)
      : name_(name),
        tanh_(config.tanh),
        gate_(name, config),
        mlp_(policy_detail::mlp_config(input_size, 2 * width, config), rng, name) {
    tanh_.validate();
  }

  GaussianHeads<ad::Var<S>> forward(ad::Tape<S>& tape, const Matrix<S>& x) {
    const ad::Var<S> y = mlp_.forward(tape, gate_.forward(tape, x, name_));
    return {ad::slice_cols(y, 0, width), ad::slice_cols(y, width, width)};
  }
  /// Tape-free: n x 2 K d (means, then log-stds), valid until the workspace's next use.
  const Matrix<S>& forward(const Matrix<S>& x, Workspace& ws) const {
    return mlp_.forward(gate_.forward(x, ws.masked, name_), ws.mlp);
  }

  const Tanh& distribution() const { return tanh_; }
  nn::ParameterList<S> parameters() { return mlp_.parameters(); }
  nn::ParameterList<S> mask_parameters() { return gate_.parameters(); }
  nn::ParameterList<S> all_parameters() { return nn::concat(parameters(), mask_parameters()); }
  const std::string& name() const { return name_; }

 private:
  std::string name_;
  Tanh tanh_;
  policy_detail::Gate<G, E, S> gate_;
  nn::Mlp<S> mlp_;
};

// --- flat --------------------------------------------------------------------------------------

template <FlatSpec F, Environment E, class S = Real>
class FlatNet {
 public:
  using Spec = F;
  using G = typename F::igf;
  static constexpr Index action_dim = static_cast<Index>(E::action_dim);
  static constexpr Index input_size = static_cast<Index>(igf::input_size_v<G, E>);
  static constexpr bool attentive = igf::Attentive<G>;

  struct Workspace {
    nn::MlpWorkspace<S> mlp;
    Matrix<S> masked;
  };

  FlatNet() = default;
  FlatNet(const ModuleConfig& config, Rng& rng, const std::string& name)
      : name_(name),
        tanh_(config.tanh),
        gate_(name, config),
        mlp_(policy_detail::mlp_config(input_size, 2 * action_dim, config), rng, name) {
    tanh_.validate();
  }

  GaussianHeads<ad::Var<S>> forward(ad::Tape<S>& tape, const Matrix<S>& x) {
    const ad::Var<S> y = mlp_.forward(tape, gate_.forward(tape, x, name_));
    return {ad::slice_cols(y, 0, action_dim), ad::slice_cols(y, action_dim, action_dim)};
  }
  /// Tape-free: n x 2 d (mean, then log-std).
  const Matrix<S>& forward(const Matrix<S>& x, Workspace& ws) const {
    return mlp_.forward(gate_.forward(x, ws.masked, name_), ws.mlp);
  }
  /// log pi(tanh(u) | x) per row (n x 1), on the tape.
  ad::Var<S> log_prob(ad::Tape<S>& tape, const Matrix<S>& x, ad::Var<S> u) {
    const auto h = forward(tape, x);
    return tanh_.log_prob(h.mean, h.log_std, u);
  }

  const Tanh& distribution() const { return tanh_; }
  nn::ParameterList<S> parameters() { return mlp_.parameters(); }
  nn::ParameterList<S> mask_parameters() { return gate_.parameters(); }
  nn::ParameterList<S> all_parameters() { return nn::concat(parameters(), mask_parameters()); }
  double mask_entropy_log10() const { return gate_.entropy_log10(); }
  igf::Mask<S>& mask() requires attentive { return gate_.mask(); }
  const std::string& name() const { return name_; }

 private:
  std::string name_;
  Tanh tanh_;
  policy_detail::Gate<G, E, S> gate_;
  nn::Mlp<S> mlp_;
};

}  // namespace apes
