// Layer methods/: APES and its ablations as named compile-time configurations, and the registry.
#pragma once
#include "apes/methods/priors.hpp"
#include "apes/methods/registry.hpp"
#include "apes/methods/trained.hpp"
