// The C++ side of tests/test_envs.py: one seeded expert episode of CorridorMaze or Pendulum,
// printed as JSON lines (observation, action, reward, terminated, truncated) with every float in
// full precision, stepped exactly as the Python environment steps (Rng(seed, 0), reset, then
// expert_action and step until the episode ends).
//   apes_py_reference corridor TASK SEED | apes_py_reference pendulum - SEED
//   apes_py_reference stack TASK SEED (with the Stack domain)
#include <cstdio>
#include <cstdlib>
#include <string>

#include "apes/env/corridor_maze.hpp"
#include "apes/env/pendulum.hpp"
#ifdef APES_PYTHON_STACK
#include "apes/stack.hpp"
#endif

namespace {
template <class A>
void print(const char* key, const A& values) {
  std::printf("\"%s\": [", key);
  for (std::size_t i = 0; i < values.size(); ++i)
    std::printf("%s%.9g", i ? ", " : "", static_cast<double>(values[i]));
  std::printf("]");
}

template <class E>
int episode(E env, unsigned long long seed) {
  apes::Rng rng(seed, 0);
  auto obs = env.reset(rng);
  std::printf("{");
  print("observation", obs);
  std::printf("}\n");
  for (;;) {
    const auto a = env.expert_action(rng);
    const auto s = env.step(a);
    std::printf("{");
    print("action", a);
    std::printf(", ");
    print("observation", s.observation);
    std::printf(", \"reward\": %.9g, \"terminated\": %s, \"truncated\": %s}\n",
                static_cast<double>(s.reward), s.terminated ? "true" : "false",
                s.truncated ? "true" : "false");
    if (s.done()) return 0;
  }
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s corridor|pendulum|stack TASK SEED\n", argv[0]);
    return 2;
  }
  const std::string env = argv[1];
  const unsigned long long seed = std::strtoull(argv[3], nullptr, 10);
  if (env == "corridor") {
    using C = apes::CorridorMaze<>;
    return episode(C(C::transfer_task(argv[2])), seed);
  }
  if (env == "pendulum") return episode(apes::Pendulum(), seed);
#ifdef APES_PYTHON_STACK
  if (env == "stack") {
    using S = apes::stack::Stack;
    for (const auto& t : S::source_tasks())
      if (S::task_name(t) == argv[2]) return episode(S(t), seed);
    return episode(S(S::transfer_task(argv[2])), seed);
  }
#endif
  std::fprintf(stderr, "unknown environment %s\n", argv[1]);
  return 2;
}
