// The losses the trainers are composed from, each a small public type with its own test
// (tests/algo/test_objectives.cpp):
//   PriorDistillation   stage 1: beta_0 KL(pi || pi_0) + alpha_m H(m), latent or action level
//   LatentKl<K>         stage 2: pi^H's objective regularised at the latent level
//   ActionKl            stage 2: one latent's term regularised at the action level
//   Temperature<S>      SAC's automatic temperature (algo::Sac, RecSAC, Hier-RecSAC)
#pragma once

#include "apes/algo/objectives/action_kl.hpp"
#include "apes/algo/objectives/distillation.hpp"
#include "apes/algo/objectives/latent_kl.hpp"
#include "apes/algo/objectives/temperature.hpp"
