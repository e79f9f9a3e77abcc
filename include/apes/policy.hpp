// Layer policy/: compile-time specs of policies and priors (HighLevel, LowLevel, Flat, policy,
// SharedLowLevelPrior, OwnLowLevelPrior, FlatPrior), their networks, and the action map.
#pragma once
#include "apes/policy/action_map.hpp"
#include "apes/policy/hierarchical.hpp"
#include "apes/policy/modules.hpp"
#include "apes/policy/priors.hpp"
#include "apes/policy/spec.hpp"
