// apes: the umbrella header. It includes every layer in dependency order; a header includes
// only headers of its own layer or of layers listed above it (see docs/architecture.md).
#pragma once

#include "apes/core.hpp"      // aliases, Error, Rng
#include "apes/autodiff.hpp"  // tape, Var, differentiable ops, gemm, gradcheck
#include "apes/nn.hpp"        // Parameter, Linear, Mlp, Adam, Polyak, clipping, (de)serialisation
#include "apes/dist.hpp"      // Categorical<K>, Tanh, mixture log-density
#include "apes/env.hpp"       // environment concepts, CorridorMaze, Pendulum, history, rollouts
#include "apes/io.hpp"        // strict JSON configs, atomic JSON files, progress, checkpoints
