// `apes bc --env stack`: stage 1 on the Bullet Stack domain (pi^H's history depth 5, appendix D),
// in its own translation unit so that bc.cpp and the rest of the command do not include Bullet.
//
//   apes bc --env stack --preset quick|paper|smoke --seed S --out DIR [--set key=value ...]
#include "../../precompiled/stack.hpp"  // first: the trainers are compiled once, in apes_precompiled
#include "bc_impl.hpp"
#include "stack_cli.hpp"

namespace apes::cli {

int run_bc_stack(const BcOptions& o) {
  check_stack_task_names();
  return run_bc_on<stack::Stack, paper::kStackDepth>(o);
}

}  // namespace apes::cli
