// The Stack domain's trainers, compiled once in the build's apes_precompiled library: stage 1
// of methods::Stage1Priors and stage 2 of every method of methods::All on stack::Stack, pi^H's
// history depth paper::kStackDepth, with their save_state() and load_state() for io's checkpoint
// types. The library and every unit that links it (the command's two Stack trainer sources,
// bc_stack.cpp and transfer_stack.cpp, among them) are compiled with
// APES_PRECOMPILED_STACK_TRAINERS and see declarations, as
// apes/paper/corridor.hpp does for CorridorMaze; the library's source, stack.cpp, then writes the
// definitions. Only the command uses these trainers, so the list is the build's, not the installed
// toolkit's.
#pragma once

#include <type_traits>

#include "apes/methods.hpp"
#include "apes/stack.hpp"
#include "state.hpp"

#define APES_STACK_STAGE1                                                                         \
  Stage1<stack::Stack, methods::PolicyOfDepth<paper::kStackDepth>, methods::Apes,               \
         methods::ApesH20, methods::ApesH10, methods::ApesH1, methods::ApesS, methods::ApesH1KlA, \
         methods::ApesH1Flat>
#define APES_STACK_STAGE2(M)                                         \
  Stage2<stack::Stack, methods::PolicyOfDepth<paper::kStackDepth>, \
         methods::FlatPolicyOfDepth<paper::kStackDepth>, methods::M>
#define APES_STACK_STAGE2_OF(M, X) X(APES_STACK_STAGE2(M))
#define APES_STACK_TRAINERS(X) X(APES_STACK_STAGE1) APES_METHODS(APES_STACK_STAGE2_OF, X)

namespace apes {
static_assert(std::is_same_v<methods::trainer_for<Stage1, stack::Stack,
                                                  methods::PolicyOfDepth<paper::kStackDepth>,
                                                  methods::Stage1Priors>::type,
                             APES_STACK_STAGE1>,
              "the Stack stage-1 trainer listed here is methods::Stage1Priors's");
#ifdef APES_PRECOMPILED_STACK_TRAINERS
APES_STACK_TRAINERS(APES_TRAINER_DECLARE)
APES_STACK_TRAINERS(APES_TRAINER_STATE_DECLARE)
#endif
}  // namespace apes
