// The one registry from a method's run-time name ("apes-h20") to its type: adding a method is one
// entry in a methods::List (for a method of the paper, in APES_METHODS, apes/methods/priors.hpp).
// `with_method(list, name, f)` calls f(std::type_identity<M>{}) for the method named `name`, or
// throws apes::Error listing the valid names.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "apes/algo/stage2.hpp"
#include "apes/core/error.hpp"
#include "apes/methods/priors.hpp"

namespace apes::methods {

template <class... M>
std::vector<std::string_view> names(List<M...>) {
  return {M::name...};
}

template <class... M, class F>
void with_method(List<M...> list, std::string_view name, F&& f) {
  bool found = false;
  ((!found && M::name == name ? (found = true, f(std::type_identity<M>{}), 0) : 0), ...);
  if (!found) {
    std::string valid;
    for (std::string_view n : names(list)) valid += (valid.empty() ? "" : ", ") + std::string(n);
    throw Error("unknown method '" + std::string(name) + "'; valid methods: " + valid,
                "apes::methods");
  }
}

/// The stage-1 trainer type for a method list: Stage1<E, Policy, M...>.
template <template <class, class, class...> class Trainer, class E, class Pol, class L>
struct trainer_for;
template <template <class, class, class...> class Trainer, class E, class Pol, class... M>
struct trainer_for<Trainer, E, Pol, List<M...>> {
  using type = Trainer<E, Pol, M...>;
};

/// The stage-2 trainer of method M on environment E with pi^H's (and the critic's) history depth
/// D: pi = PolicyOfDepth<D>, RecSAC's flat pi = FlatPolicyOfDepth<D> (CorridorMaze's, depth 24:
/// paper::CorridorTransfer<M>).
template <class E, class M, std::size_t D>
using Transfer = Stage2<E, PolicyOfDepth<D>, FlatPolicyOfDepth<D>, M>;

}  // namespace apes::methods
