// `apes transfer --env stack`: stage 2 on the Bullet Stack domain's blocks-4 (pi^H's and the
// critic's history depth 5, appendix D), in its own translation unit so that transfer.cpp and the
// rest of the command do not include Bullet.
//
//   apes transfer --env stack --task blocks-4 --method NAME [--from BCDIR] --preset quick ...
#include "../../precompiled/stack.hpp"  // first: the trainers are compiled once, in apes_precompiled
#include "stack_cli.hpp"
#include "transfer_impl.hpp"

namespace apes::cli {

nlohmann::json run_transfer_stack(const TransferOptions& o) {
  check_stack_task_names();
  return run_transfer_on<stack::Stack, paper::kStackDepth>(o);
}

}  // namespace apes::cli
