// CorridorMaze as the paper runs it: pi^H's history depth 24 (paper::kCorridorDepth), its
// policies and trainers by name (CorridorPolicy, CorridorFlatPolicy, CorridorStage1,
// CorridorTransfer<M>), and the trainers that the build's apes_precompiled library compiles once:
// stage 1 of methods::Stage1Priors and stage 2 of every method of methods::All. A target linked
// to apes_precompiled is compiled with APES_PRECOMPILED_TRAINERS, and the list below then becomes
// explicit instantiation declarations, which make it take these trainers' code from the library
// instead of compiling it again (docs/performance.md, "Compile time"). Without the macro (a
// project that includes the headers only) nothing changes: the trainers are instantiated where
// they are used, as every other template.
#pragma once

#include <type_traits>

#include "apes/algo/stage1.hpp"
#include "apes/algo/stage2.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/methods/priors.hpp"
#include "apes/methods/registry.hpp"
#include "apes/paper/presets.hpp"

namespace apes::paper {

/// CorridorMaze's hierarchical policy (pi^H over x_{t-24:t}) and RecSAC's flat policy there.
using CorridorPolicy = methods::PolicyOfDepth<kCorridorDepth>;
using CorridorFlatPolicy = methods::FlatPolicyOfDepth<kCorridorDepth>;
/// Stage 1 on CorridorMaze with every prior of the paper's ablation (methods::Stage1Priors).
using CorridorStage1 =
    methods::trainer_for<Stage1, CorridorMaze<>, CorridorPolicy, methods::Stage1Priors>::type;
/// Stage 2 of method M on CorridorMaze.
template <class M>
using CorridorTransfer = methods::Transfer<CorridorMaze<>, M, kCorridorDepth>;

}  // namespace apes::paper

// One list serves both sides. Under APES_PRECOMPILED_TRAINERS every unit of the build, the
// library's own source included, sees it as explicit instantiation declarations; the library's
// source (precompiled/corridor.cpp) then writes the definitions from the same list, which C++
// allows after a declaration in one unit ([temp.explicit]).
#define APES_CORRIDOR_STAGE1                                                                       \
  Stage1<CorridorMaze<>, paper::CorridorPolicy, methods::Apes, methods::ApesH20, methods::ApesH10, \
         methods::ApesH1, methods::ApesS, methods::ApesH1KlA, methods::ApesH1Flat>
#define APES_CORRIDOR_STAGE2(M) \
  Stage2<CorridorMaze<>, paper::CorridorPolicy, paper::CorridorFlatPolicy, methods::M>
// APES_CORRIDOR_TRAINERS(X) applies X to each trainer's type (stage 1, then stage 2 of every
// method of APES_METHODS): the build's list of their save_state() and load_state() for io's
// checkpoint types (precompiled/state.hpp) uses it too. X receives the type as its one argument.
#define APES_CORRIDOR_STAGE2_OF(M, X) X(APES_CORRIDOR_STAGE2(M))
#define APES_CORRIDOR_TRAINERS(X) X(APES_CORRIDOR_STAGE1) APES_METHODS(APES_CORRIDOR_STAGE2_OF, X)
// X for the list: the explicit instantiation declaration, or (the library's source) definition.
#define APES_TRAINER_DECLARE(T) extern template class T;
#define APES_TRAINER_DEFINE(T) template class T;

namespace apes {
static_assert(std::is_same_v<paper::CorridorStage1, APES_CORRIDOR_STAGE1>,
              "the stage-1 trainer listed above is methods::Stage1Priors's");
#ifdef APES_PRECOMPILED_TRAINERS
APES_CORRIDOR_TRAINERS(APES_TRAINER_DECLARE)
#endif
}  // namespace apes
