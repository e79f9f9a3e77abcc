// Layer env/: the environment concepts, CorridorMaze, Pendulum, history tiling, rollouts and
// vectorised stepping. (The Bullet Stack domain is separate: apes::stack.)
#pragma once
#include "apes/env/concepts.hpp"
#include "apes/env/corridor_maze.hpp"
#include "apes/env/history.hpp"
#include "apes/env/pendulum.hpp"
#include "apes/env/rollout.hpp"
#include "apes/env/vector_env.hpp"
