// The third source of the build's apes_precompiled library: the autodiff ops of
// apes/autodiff/precompiled.hpp for float and double, compiled once. Every unit of the build, this
// one included, sees their explicit instantiation declarations (APES_PRECOMPILED_TRAINERS); this
// unit then gives the definitions. A unit of its own, so that it compiles beside the trainers
// (corridor.cpp) on a second core.
#include "apes/autodiff.hpp"

namespace apes::ad {
APES_AD_FUNCTIONS(template, float)
APES_AD_FUNCTIONS(template, double)
}  // namespace apes::ad
