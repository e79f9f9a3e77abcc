// The source of the build's apes_precompiled library: the explicit instantiation definitions of the
// trainers that apes/paper/corridor.hpp lists (stage 1 of methods::Stage1Priors and stage 2 of
// every method on CorridorMaze), and of their save_state() and load_state() for io's checkpoint
// types (state.hpp). The command, the examples and the tests link the library and see the same
// lists as declarations (so does this unit, before the definitions below), so each trainer is
// compiled once (docs/performance.md, "Compile time"). All eleven are one translation unit: they
// share most of their code (the critic, the tape's operations, Eigen's kernels), which one unit
// compiles once; with the command and the Stack domain, the Stack domain's eleven (stack.cpp) join
// them in the same unit (a unity group).
#include "state.hpp"

namespace apes {
APES_CORRIDOR_TRAINERS(APES_TRAINER_DEFINE)
APES_CORRIDOR_TRAINERS(APES_TRAINER_STATE_DEFINE)
}  // namespace apes
