// The source of the build's apes_stack_trainers library: the explicit instantiation definitions
// of the Stack domain's trainers that stack.hpp lists, after the declarations this unit sees too
// (docs/performance.md, "Compile time").
#include "stack.hpp"

namespace apes {
APES_STACK_TRAINERS(APES_TRAINER_DEFINE)
APES_STACK_TRAINERS(APES_TRAINER_STATE_DEFINE)
}  // namespace apes
