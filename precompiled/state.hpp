// save_state() and load_state() of the precompiled trainers (apes/paper/corridor.hpp, and
// stack.hpp beside this file) for io's checkpoint types, the ones the `apes` command writes and
// reads its training state with. They are member templates, which an explicit instantiation of
// the class leaves out; without this list every translation unit that saves or resumes a run
// compiles them again for each trainer (docs/performance.md, "Compile time"). Every unit linked to
// apes_precompiled sees declarations; the library's source (corridor.cpp) then gives the definitions.
#pragma once

#include "apes/io/checkpoint.hpp"
#include "apes/paper/corridor.hpp"

// Variadic: a trainer's type holds commas, which split it into several arguments here.
#define APES_TRAINER_STATE(KEYWORD, ...)                                              \
  KEYWORD void __VA_ARGS__::save_state<io::CheckpointWriter>(io::CheckpointWriter&); \
  KEYWORD void __VA_ARGS__::load_state<io::Checkpoint>(const io::Checkpoint&);
#define APES_TRAINER_STATE_DECLARE(T) APES_TRAINER_STATE(extern template, T)
#define APES_TRAINER_STATE_DEFINE(T) APES_TRAINER_STATE(template, T)

namespace apes {
#ifdef APES_PRECOMPILED_TRAINERS
APES_CORRIDOR_TRAINERS(APES_TRAINER_STATE_DECLARE)
#endif
}  // namespace apes
