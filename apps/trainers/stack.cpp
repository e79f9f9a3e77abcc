// The source of the build's apes_stack_trainers library: the explicit instantiation definitions
// of the Stack domain's trainers that stack.hpp lists (docs/performance.md, "Compile time").
#define APES_STACK_TRAINERS_DEFINE 1
#include "stack.hpp"
