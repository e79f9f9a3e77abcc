// save_state() and load_state() of the precompiled trainers (apes/methods/trainers.hpp, and
// stack.hpp beside this file) for io's checkpoint types, the ones the `apes` command writes and
// reads its training state with. They are member templates, which an explicit instantiation of
// the class leaves out; without this list every translation unit that saves or resumes a run
// compiles them again for each trainer (docs/performance.md, "Compile time"). The library's
// source (corridor.cpp) defines them; everything else linked to it sees declarations.
#pragma once

#include "apes/io/checkpoint.hpp"
#include "apes/methods/trainers.hpp"

#define APES_TRAINER_STATE_DEFINE(T)                                     \
  template void T::save_state<io::CheckpointWriter>(io::CheckpointWriter&); \
  template void T::load_state<io::Checkpoint>(const io::Checkpoint&);
#define APES_TRAINER_STATE_DECLARE(T)                                           \
  extern template void T::save_state<io::CheckpointWriter>(io::CheckpointWriter&); \
  extern template void T::load_state<io::Checkpoint>(const io::Checkpoint&);

namespace apes {
#if defined(APES_TRAINERS_DEFINE)
APES_CORRIDOR_TRAINERS(APES_TRAINER_STATE_DEFINE)
#elif defined(APES_PRECOMPILED_TRAINERS)
APES_CORRIDOR_TRAINERS(APES_TRAINER_STATE_DECLARE)
#endif
}  // namespace apes
