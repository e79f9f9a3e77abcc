// SAC's automatic temperature (Haarnoja et al. 2018, softlearning): alpha = exp(log alpha), learnt
// by Adam on
//
//   J(log alpha) = -log alpha (E[log pi(a|x)] + target entropy),
//
// whose gradient with respect to log alpha is -(E[log pi] + target). The policy's term for one
// action is min_i Q_i(x, a) - alpha log pi(a|x) (term()). algo::Sac and the SAC methods of stage 2
// (RecSAC, Hier-RecSAC) use this one type; its parameter and optimiser are checkpointed by the
// trainer under the names it chooses ("log_alpha", "adam-alpha").
#pragma once

#include <string_view>

#include "apes/algo/fault.hpp"
#include "apes/autodiff.hpp"
#include "apes/core/error.hpp"
#include "apes/core/math.hpp"
#include "apes/core/types.hpp"
#include "apes/nn/adam.hpp"
#include "apes/nn/parameter.hpp"

namespace apes::algo {

template <class S>
class Temperature {
 public:
  /// alpha starts at `initial_alpha` (> 0); `target_entropy` is usually -|A| (softlearning).
  Temperature(double initial_alpha, double target_entropy, double lr)
      : optimizer_(nn::AdamConfig{.lr = lr}),
        log_alpha_("log_alpha", Matrix<S>::Constant(1, 1, S(math::log(positive(initial_alpha))))),
        parameters_{&log_alpha_},
        target_entropy_(target_entropy) {}

  // The parameter list points into this object: no copies, no moves.
  Temperature(const Temperature&) = delete;
  Temperature& operator=(const Temperature&) = delete;

  double alpha() const { return math::exp(double(log_alpha_.value(0, 0))); }
  double target_entropy() const { return target_entropy_; }

  /// The policy's objective for one action (to be maximised): q - alpha log pi.
  static ad::Var<S> term(ad::Var<S> q, ad::Var<S> logp, S alpha) { return q - logp * alpha; }

  /// One Adam step on J given the batch's mean log pi(a|x); `when` names the update in a fault
  /// message (a non-finite log alpha or gradient stops training before the step). Returns the new
  /// alpha.
  double step(double mean_logp, std::string_view when) {
    log_alpha_.grad(0, 0) = S(-(mean_logp + target_entropy_));
    check_finite("temperature",
                 {{"log alpha", double(log_alpha_.value(0, 0))},
                  {"gradient", double(log_alpha_.grad(0, 0))}},
                 when);
    optimizer_.step(parameters_);
    return alpha();
  }

  /// {log alpha}, for a checkpoint.
  nn::ParameterList<S>& parameters() { return parameters_; }
  nn::Adam<S>& optimizer() { return optimizer_; }

 private:
  static double positive(double initial_alpha) {
    check(initial_alpha > 0, "the SAC temperature's initial_alpha must be positive");
    return initial_alpha;
  }

  nn::Adam<S> optimizer_;
  nn::Parameter<S> log_alpha_;
  nn::ParameterList<S> parameters_;
  double target_entropy_;
};

}  // namespace apes::algo
