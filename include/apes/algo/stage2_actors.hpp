// The three shapes pi takes in stage 2, each a small type with the same members, so that
// apes::Stage2 composes a shape with an objective (algo/stage2_objectives.hpp) instead of
// branching on a method's flags:
//
//   FlatActor           one tanh Gaussian on x_k, new (RecSAC): one action per row
//   FrozenLowActor      a new pi^H over stage 1's pi^L, which stays frozen (the latent-level
//                       methods: APES and its H/S variants, APES without a prior)
//   HierarchicalActor   a new pi^H and a new pi^L (the action-level hierarchical methods)
//
// A method names its shape with a tag (actor::Flat, actor::FrozenLow, actor::Hierarchical);
// Stage2<E, PolicySpec, FlatSpec, M> uses `M::actor::type<E, PolicySpec, FlatSpec>`. Every
// member keeps the order of its random draws and of its tape's operations: a trainer composed of
// these is bit-identical to the one that branched (scripts/same-numbers.sh).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "apes/algo/stage2_config.hpp"
#include "apes/algo/stage2_types.hpp"
#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/data.hpp"
#include "apes/dist.hpp"
#include "apes/igf.hpp"
#include "apes/nn.hpp"
#include "apes/policy.hpp"

namespace apes::algo {

/// pi's values at every batch row; Var members are on the update's tape.
struct ActorForward {
  ad::Var<Real> logits;                // n x K (hierarchical)
  GaussianHeads<ad::Var<Real>> heads;  // n x K d each (new low level) or n x d (flat)
};

namespace actor_detail {
inline std::vector<Index> to_index(const std::vector<std::int64_t>& v) {
  return std::vector<Index>(v.begin(), v.end());
}
inline ModuleConfig module(const std::vector<std::int64_t>& hidden, double ls_min = -20,
                           double ls_max = 2) {
  ModuleConfig m;
  m.hidden = to_index(hidden);
  m.tanh = Tanh{ls_min, ls_max};
  return m;
}
/// Writes igf I's input at the last step of `ep` into `x` (1 row).
template <class I, class E>
void write_last(const data::Episode<E>& ep, MatrixR& x) {
  constexpr auto n = igf::input_size_v<I, E>;
  x.resize(1, static_cast<Index>(n));
  igf::Input<I, E>::write(ep.actions.size(), ep.observations, ep.actions, ep.task,
                          std::span<Real>(x.data(), n));
}
/// The stored action's pre-squash value as an update sees it (clipped before atanh), so that the
/// ratio pi / mu compares the same value.
template <class E>
std::array<Real, E::action_dim> stored_target(const typename E::Action& a, double clip) {
  std::array<Real, E::action_dim> uc{};
  ActionMap<E>::target(a, clip, std::span<Real>(uc));
  return uc;
}
}  // namespace actor_detail

template <class E, class PolicySpec, class FlatSpec>
class FlatActor;
template <class E, class PolicySpec, class FlatSpec>
class FrozenLowActor;
template <class E, class PolicySpec, class FlatSpec>
class HierarchicalActor;

/// The tags a method names its shape with (methods/priors.hpp): the shape's flags, which its
/// class takes from here, and the class.
namespace actor {
struct Flat {
  static constexpr bool flat = true;
  static constexpr bool reuses_low_level = false;
  template <class E, class PolicySpec, class FlatSpec>
  using type = FlatActor<E, PolicySpec, FlatSpec>;
};
struct FrozenLow {
  static constexpr bool flat = false;
  static constexpr bool reuses_low_level = true;
  template <class E, class PolicySpec, class FlatSpec>
  using type = FrozenLowActor<E, PolicySpec, FlatSpec>;
};
struct Hierarchical {
  static constexpr bool flat = false;
  static constexpr bool reuses_low_level = false;
  template <class E, class PolicySpec, class FlatSpec>
  using type = HierarchicalActor<E, PolicySpec, FlatSpec>;
};
}  // namespace actor

/// What pi^H and pi^L share whichever of them is new: the mixture, its weights at the batch's
/// rows (tape-free), acting, and the latent-weighted expectations.
template <class E, class PolicySpec>
class HierarchicalBase {
 public:
  static constexpr int K = PolicySpec::latents;
  static constexpr int actions = K;  ///< actions per row an update evaluates Q at
  static constexpr Index d = static_cast<Index>(E::action_dim);
  using Net = HierarchicalPolicy<PolicySpec, E, Real>;
  using HighIgf = typename PolicySpec::high::igf;
  using LowIgf = typename PolicySpec::low::igf;

  Net& net() { return pi_; }
  const Tanh& distribution() const { return pi_.distribution(); }
  nn::ParameterList<Real> all_parameters() { return pi_.all_parameters(); }
  /// pi^H(z|x) at the batch's rows, from the last forward() (n x K).
  const MatrixR& weights() const { return weights_; }

  /// V(x) = sum_z pi^H(z|x) Q(x, a_z) from Q at each latent's action (n x K).
  void value(const MatrixR& q, MatrixR& out) const {
    out = (weights_.array() * q.array()).rowwise().sum().matrix();
  }

  /// The action at the last step of `ep` (batch 1, tape-free): z ~ pi^H (or its mode), then
  /// pi^L's sample (or mean); the exact mixture density of the stored action into *log_mu.
  typename E::Action act(const data::Episode<E>& ep, bool deterministic, Rng& rng, Real* log_mu,
                         double action_clip) {
    actor_detail::write_last<HighIgf>(ep, xh1_);
    actor_detail::write_last<LowIgf>(ep, xl1_);
    std::array<Real, E::action_dim> u{};
    const Tanh& dist = distribution();
    const MatrixR& logits = pi_.high().forward(xh1_, act_ws_.high);
    const MatrixR& heads = pi_.low().forward(xl1_, act_ws_.low);
    const Index z =
        deterministic ? Categorical<K>::mode(logits, 0) : Categorical<K>::sample(logits, 0, rng);
    sample_component(dist, heads, 0, z, deterministic, rng, std::span<Real>(u));
    const typename E::Action a = ActionMap<E>::to_env(std::span<const Real>(u));
    if (log_mu) {
      const auto uc = actor_detail::stored_target<E>(a, action_clip);
      *log_mu =
          mixture_log_prob_packed_row<Real>(dist, logits, heads, 0, std::span<const Real>(uc));
    }
    return a;
  }

 protected:
  static std::span<const Real> row_of(const MatrixR& u, Index row) {
    return std::span<const Real>(u.row(row).data(), std::size_t(d));
  }
  void build(const ModuleConfig& high, const ModuleConfig& low, Rng& init,
             const Stage2Config& config, const Stage1Modules* stage1) {
    pi_ = Net(high, low, init, "pi");
    if (config.pretrained_high_level)
      nn::load_parameters(stage1->checkpoint / "pi_h.params", pi_.high().all_parameters());
  }
  static ModuleConfig high_module(const Stage2Config& config, const Stage1Modules* stage1) {
    check(!config.pretrained_high_level || stage1 != nullptr,
          "pretrained_high_level reuses stage 1's pi^H: give the stage-1 run (--from)");
    // Table 5's covariate-shift variant starts pi^H from stage 1's (and trains it); pi^H then
    // has stage 1's sizes and stage 1's validity flags.
    ModuleConfig m = actor_detail::module(config.pretrained_high_level ? stage1->high_hidden
                                                                       : config.high_hidden);
    m.drop_validity_flags =
        config.pretrained_high_level ? stage1->drop_policy_flags : config.validity_flags == "drop";
    return m;
  }

  Net pi_;
  MatrixR weights_, xh1_, xl1_;
  typename Net::Workspace act_ws_;
};

/// A new pi^H over stage 1's pi^L, frozen: only pi^H trains, and pi^L's heads are computed
/// tape-free once per update.
template <class E, class PolicySpec, class FlatSpec>
class FrozenLowActor : public HierarchicalBase<E, PolicySpec> {
  using Base = HierarchicalBase<E, PolicySpec>;

 public:
  using Base::d;
  using Base::K;
  static constexpr bool flat = actor::FrozenLow::flat;
  /// pi^L is stage 1's: the shape needs a stage-1 run whatever the method's prior.
  static constexpr bool reuses_low_level = actor::FrozenLow::reuses_low_level;

  FrozenLowActor() = default;
  FrozenLowActor(const Stage2Config& config, const Stage1Modules* stage1, Rng& init,
                 std::string_view) {
    ModuleConfig low =
        actor_detail::module(stage1->low_hidden, stage1->low_log_std_min, stage1->low_log_std_max);
    low.drop_validity_flags = stage1->drop_policy_flags;  // as stage 1 trained it
    this->build(Base::high_module(config, stage1), low, init, config, stage1);
    nn::load_parameters(stage1->checkpoint / "pi_l.params", this->pi_.low().all_parameters());
  }

  nn::ParameterList<Real> trainable() { return this->pi_.high().all_parameters(); }

  ActorForward forward(ad::Tape<Real>& tape, const data::Batch<E>& batch) {
    ActorForward f;
    f.logits = this->pi_.high().forward(tape, batch.template input<typename Base::HighIgf>());
    this->weights_ = ad::eval::softmax_rows(f.logits.value());
    low_heads_ = this->pi_.low().forward(batch.template input<typename Base::LowIgf>(), low_ws_);
    return f;
  }

  /// The pre-squash mean and log-std of action component (z, j) at row i.
  std::pair<Real, Real> head(const ActorForward&, Index i, Index z, Index j) const {
    const Index w = K * d;
    return {low_heads_(i, z * d + j), low_heads_(i, w + z * d + j)};
  }

  /// log pi(a | x) at batch row `row` of the last forward(); `u` holds the batch's pre-squash
  /// actions (one row per batch row).
  Real log_prob_row(const ActorForward& f, const MatrixR& u, Index row) {
    return mixture_log_prob_packed_row<Real>(this->distribution(), f.logits.value(), low_heads_,
                                             row, Base::row_of(u, row));
  }

  /// pi^H's parameters (pi^L is stage 1's: its files are not written again).
  void save_checkpoint(const std::filesystem::path& dir, const nlohmann::json& meta) {
    nn::save_parameters(dir / "pi_h.params", this->pi_.high().all_parameters(), meta);
  }
  /// What save_checkpoint() wrote (pi^L came from stage 1 at construction).
  void load_checkpoint(const std::filesystem::path& dir) {
    nn::load_parameters(dir / "pi_h.params", this->pi_.high().all_parameters());
  }

 private:
  MatrixR low_heads_;
  typename Base::Net::Low::Workspace low_ws_;
};

/// A new pi^H and a new pi^L, both trained; the action-level objectives reparameterise each
/// latent's action through pi^L's heads.
template <class E, class PolicySpec, class FlatSpec>
class HierarchicalActor : public HierarchicalBase<E, PolicySpec> {
  using Base = HierarchicalBase<E, PolicySpec>;

 public:
  using Base::d;
  using Base::K;
  static constexpr bool flat = actor::Hierarchical::flat;
  static constexpr bool reuses_low_level = actor::Hierarchical::reuses_low_level;

  HierarchicalActor() = default;
  HierarchicalActor(const Stage2Config& config, const Stage1Modules* stage1, Rng& init,
                    std::string_view) {
    ModuleConfig low =
        actor_detail::module(config.low_hidden, config.low_log_std_min, config.low_log_std_max);
    low.drop_validity_flags = config.validity_flags == "drop";
    this->build(Base::high_module(config, stage1), low, init, config, stage1);
  }

  nn::ParameterList<Real> trainable() { return this->pi_.all_parameters(); }

  ActorForward forward(ad::Tape<Real>& tape, const data::Batch<E>& batch) {
    ActorForward f;
    f.logits = this->pi_.high().forward(tape, batch.template input<typename Base::HighIgf>());
    this->weights_ = ad::eval::softmax_rows(f.logits.value());
    f.heads = this->pi_.low().forward(tape, batch.template input<typename Base::LowIgf>());
    return f;
  }

  std::pair<Real, Real> head(const ActorForward& f, Index i, Index z, Index j) const {
    return {f.heads.mean.value()(i, z * d + j), f.heads.log_std.value()(i, z * d + j)};
  }

  Real log_prob_row(const ActorForward& f, const MatrixR& u, Index row) {
    packed_.resize(1, 2 * K * d);
    packed_.leftCols(K * d) = f.heads.mean.value().row(row);
    packed_.rightCols(K * d) = f.heads.log_std.value().row(row);
    logit_row_ = f.logits.value().row(row);
    return mixture_log_prob_packed_row<Real>(this->distribution(), logit_row_, packed_, 0,
                                             Base::row_of(u, row));
  }

  /// Latent z's reparameterised pre-squash action u_z = mu_z + sigma_z eps (n x d, on the tape).
  ad::Var<Real> reparameterised(ad::Tape<Real>& t, const ActorForward& f, std::size_t z,
                                const MatrixR& eps) const {
    const Tanh& dist = this->distribution();
    return ad::slice_cols(f.heads.mean, Index(z) * d, d) +
           ad::exp(dist.clip_log_std(ad::slice_cols(f.heads.log_std, Index(z) * d, d))) *
               policy_detail::view(t, eps);
  }
  /// log pi(tanh(u) | x) per row: the exact mixture density.
  ad::Var<Real> log_prob(const ActorForward& f, ad::Var<Real> u) const {
    return mixture_log_prob(this->distribution(), f.logits, f.heads, u);
  }
  /// sum_z pi^H(z|x) terms_z averaged over valid rows, differentiable through pi^H.
  ad::Var<Real> expectation(const ActorForward& f, const std::vector<ad::Var<Real>>& terms,
                            const MatrixR& valid) const {
    const auto q = ad::softmax_rows(f.logits);
    return ad::masked_mean(ad::row_sum(q * ad::concat_cols(terms)), valid);
  }
  /// pi^H's weights at the batch's rows as a constant on the tape, for weighted_mean().
  ad::Var<Real> constant_weights(ad::Tape<Real>& t) const {
    return policy_detail::view(t, this->weights_);
  }
  /// sum_z w_z parts_z averaged over valid rows (for reporting: w from constant_weights()).
  static ad::Var<Real> weighted_mean(ad::Var<Real> w, const std::vector<ad::Var<Real>>& parts,
                                     const MatrixR& valid) {
    return ad::masked_mean(ad::row_sum(w * ad::concat_cols(parts)), valid);
  }

  void save_checkpoint(const std::filesystem::path& dir, const nlohmann::json& meta) {
    nn::save_parameters(dir / "pi_h.params", this->pi_.high().all_parameters(), meta);
    nn::save_parameters(dir / "pi_l.params", this->pi_.low().all_parameters(), meta);
  }
  void load_checkpoint(const std::filesystem::path& dir) {
    nn::load_parameters(dir / "pi_h.params", this->pi_.high().all_parameters());
    nn::load_parameters(dir / "pi_l.params", this->pi_.low().all_parameters());
  }

 private:
  MatrixR packed_, logit_row_;
};

/// RecSAC's flat pi: one tanh Gaussian on x_k (pi^H's input), new.
template <class E, class PolicySpec, class FlatSpec>
class FlatActor {
 public:
  static constexpr bool flat = actor::Flat::flat;
  static constexpr bool reuses_low_level = actor::Flat::reuses_low_level;
  static constexpr int actions = 1;
  static constexpr Index d = static_cast<Index>(E::action_dim);
  using Net = FlatNet<FlatSpec, E, Real>;
  using Igf = typename FlatSpec::igf;

  FlatActor() = default;
  /// `method` names the method in an error message.
  FlatActor(const Stage2Config& config, const Stage1Modules*, Rng& init, std::string_view method) {
    check(!config.pretrained_high_level,
          "method " + std::string(method) +
              " has no high level to take from stage 1 (pretrained_high_level)");
    ModuleConfig m =
        actor_detail::module(config.low_hidden, config.low_log_std_min, config.low_log_std_max);
    m.drop_validity_flags = config.validity_flags == "drop";
    pi_ = Net(m, init, "pi");
  }

  Net& net() { return pi_; }
  const Tanh& distribution() const { return pi_.distribution(); }
  nn::ParameterList<Real> all_parameters() { return pi_.all_parameters(); }
  nn::ParameterList<Real> trainable() { return pi_.all_parameters(); }

  ActorForward forward(ad::Tape<Real>& tape, const data::Batch<E>& batch) {
    ActorForward f;
    f.heads = pi_.forward(tape, batch.template input<Igf>());
    return f;
  }
  std::pair<Real, Real> head(const ActorForward& f, Index i, Index z, Index j) const {
    return {f.heads.mean.value()(i, z * d + j), f.heads.log_std.value()(i, z * d + j)};
  }
  /// V(x) = Q(x, a) at the one action.
  static void value(const MatrixR& q, MatrixR& out) { out = q; }
  Real log_prob_row(const ActorForward& f, const MatrixR& u, Index row) {
    return pi_.distribution().log_prob_row(f.heads.mean.value(), f.heads.log_std.value(), u, row);
  }

  ad::Var<Real> reparameterised(ad::Tape<Real>& t, const ActorForward& f, std::size_t,
                                const MatrixR& eps) const {
    return f.heads.mean +
           ad::exp(distribution().clip_log_std(f.heads.log_std)) * policy_detail::view(t, eps);
  }
  ad::Var<Real> log_prob(const ActorForward& f, ad::Var<Real> u) const {
    return distribution().log_prob(f.heads.mean, f.heads.log_std, u);
  }
  ad::Var<Real> expectation(const ActorForward&, const std::vector<ad::Var<Real>>& terms,
                            const MatrixR& valid) const {
    return ad::masked_mean(terms[0], valid);
  }
  /// One action: no weights.
  static ad::Var<Real> constant_weights(ad::Tape<Real>&) { return {}; }
  static ad::Var<Real> weighted_mean(ad::Var<Real>, const std::vector<ad::Var<Real>>& parts,
                                     const MatrixR& valid) {
    return ad::masked_mean(parts[0], valid);
  }

  typename E::Action act(const data::Episode<E>& ep, bool deterministic, Rng& rng, Real* log_mu,
                         double action_clip) {
    actor_detail::write_last<Igf>(ep, x1_);
    std::array<Real, E::action_dim> u{};
    const Tanh& dist = distribution();
    // A flat head is a packed low level with one component.
    const MatrixR& heads = pi_.forward(x1_, ws_);
    sample_component(dist, heads, 0, 0, deterministic, rng, std::span<Real>(u));
    const typename E::Action a = ActionMap<E>::to_env(std::span<const Real>(u));
    if (log_mu) {
      const auto uc = actor_detail::stored_target<E>(a, action_clip);
      Real lp = 0;
      for (Index j = 0; j < d; ++j) {
        const Real lsd = dist.clip_log_std(heads(0, d + j));
        const Real e = (uc[std::size_t(j)] - heads(0, j)) * math::exp(-lsd);
        lp += Real(-0.5) * e * e - lsd - math::half_log_2pi<Real> -
              dist::detail::log_dtanh(uc[std::size_t(j)]);
      }
      *log_mu = lp;
    }
    return a;
  }

  void save_checkpoint(const std::filesystem::path& dir, const nlohmann::json& meta) {
    nn::save_parameters(dir / "pi.params", pi_.all_parameters(), meta);
  }
  void load_checkpoint(const std::filesystem::path& dir) {
    nn::load_parameters(dir / "pi.params", pi_.all_parameters());
  }

 private:
  Net pi_;
  MatrixR x1_;
  typename Net::Workspace ws_;
};

}  // namespace apes::algo
