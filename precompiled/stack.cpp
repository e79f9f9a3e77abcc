// A source of the build's apes_precompiled library when the command and the Stack domain are built:
// the explicit instantiation definitions of the Stack domain's trainers that stack.hpp lists, after
// the declarations this unit sees too. It compiles in one unity group with corridor.cpp, whose
// trainers share most of its code (the top-level CMakeLists.txt; docs/performance.md, "Compile
// time").
#include "stack.hpp"

namespace apes {
APES_STACK_TRAINERS(APES_TRAINER_DEFINE)
APES_STACK_TRAINERS(APES_TRAINER_STATE_DEFINE)
}  // namespace apes
