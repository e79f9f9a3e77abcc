// `apes expert --env stack`: the Bullet Stack domain's expert, in its own translation unit so that
// expert.cpp and the rest of the command do not include Bullet.
//
//   apes expert --env stack --task blocks-4 --episodes 100 [--seed S] [--json]
//   apes expert --env stack --task source-0-1 --episodes 100
#include "expert.hpp"
#include "stack_cli.hpp"

namespace apes::cli {

int evaluate_stack_expert(const ExpertOptions& o) {
  check_stack_task_names();
  stack::StackConfig config;
  if (o.noise) config.expert_noise = *o.noise;
  stack::Stack env(config);
  return evaluate_expert(env, o);
}

}  // namespace apes::cli
