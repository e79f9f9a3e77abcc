// apes: the umbrella header. It includes every layer in dependency order; a header includes
// only headers of its own layer or of layers listed above it (see docs/architecture.md).
#pragma once

// The order of the layers is the point of this file: keep clang-format from sorting it.
// clang-format off
#include "apes/core.hpp"      // aliases, Error, Rng
#include "apes/autodiff.hpp"  // tape, Var, differentiable ops, gemm, gradcheck
#include "apes/nn.hpp"        // Parameter, Linear, Mlp, Adam, Polyak, clipping, (de)serialisation
#include "apes/io.hpp"        // JSON configs, files, progress, checkpoints
#include "apes/dist.hpp"      // Categorical<K>, Tanh, mixture log-density
#include "apes/env.hpp"       // environment concepts, CorridorMaze, Pendulum, history, rollouts
#include "apes/igf.hpp"       // information gating functions, the learnt attention mask
#include "apes/policy.hpp"    // HighLevel, LowLevel, Flat, policy<>, priors, their networks
#include "apes/data.hpp"      // episode replay, batch assembly
#include "apes/algo.hpp"      // stage 1 (BC with DAgger, all priors), stage 2 (transfer RL), SAC
#include "apes/methods.hpp"   // the ten methods (Apes ... ApesH1Flat), the registry
#include "apes/paper.hpp"     // the paper's presets for CorridorMaze and Stack, by name
// clang-format on
