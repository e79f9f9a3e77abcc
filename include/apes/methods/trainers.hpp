// The trainers that the build's apes_trainers library compiles once: stage 1 of
// methods::Stage1Priors and stage 2 of every method of methods::All, on CorridorMaze with
// methods::Policy. A target linked to apes_trainers is compiled with APES_PRECOMPILED_TRAINERS, and
// the explicit instantiation declarations below then make it take these trainers' code from the
// library instead of compiling it again (docs/performance.md, "Compile time"). Without the macro
// (a project that includes the headers only) nothing changes: the trainers are instantiated
// where they are used, as every other template.
#pragma once

#include <type_traits>

#include "apes/algo/stage1.hpp"
#include "apes/algo/stage2.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/methods/priors.hpp"
#include "apes/methods/registry.hpp"

#ifdef APES_PRECOMPILED_TRAINERS
// The same lists as apes_stage1_priors and apes_trainer_methods in the top-level CMakeLists.txt: a
// trainer declared here and not compiled there is a link error; one compiled there and not declared
// here is compiled again wherever it is used.
#define APES_CORRIDOR_STAGE2(M) \
  Stage2<CorridorMaze<>, methods::Policy, methods::FlatPolicy, methods::M>
namespace apes {
static_assert(
    std::is_same_v<
        methods::trainer_for<Stage1, CorridorMaze<>, methods::Policy, methods::Stage1Priors>::type,
        Stage1<CorridorMaze<>, methods::Policy, methods::Apes, methods::ApesH20, methods::ApesH10,
               methods::ApesH1, methods::ApesS, methods::ApesH1KlA, methods::ApesH1Flat>>,
    "the stage-1 trainer declared below is methods::Stage1Priors's");
extern template class Stage1<CorridorMaze<>, methods::Policy, methods::Apes, methods::ApesH20,
                             methods::ApesH10, methods::ApesH1, methods::ApesS, methods::ApesH1KlA,
                             methods::ApesH1Flat>;
extern template class APES_CORRIDOR_STAGE2(Apes);
extern template class APES_CORRIDOR_STAGE2(ApesH20);
extern template class APES_CORRIDOR_STAGE2(ApesH10);
extern template class APES_CORRIDOR_STAGE2(ApesH1);
extern template class APES_CORRIDOR_STAGE2(ApesS);
extern template class APES_CORRIDOR_STAGE2(ApesNoPrior);
extern template class APES_CORRIDOR_STAGE2(HierRecSac);
extern template class APES_CORRIDOR_STAGE2(RecSac);
extern template class APES_CORRIDOR_STAGE2(ApesH1KlA);
extern template class APES_CORRIDOR_STAGE2(ApesH1Flat);
}  // namespace apes
#undef APES_CORRIDOR_STAGE2
#endif
