// Layer algo/: stage 1 (variational behavioural cloning with DAgger, every prior at once) and
// stage 2 (KL-regularised transfer RL over whole episodes with Retrace and double Q, and SAC).
#pragma once
#include "apes/algo/critic.hpp"
#include "apes/algo/objectives.hpp"
#include "apes/algo/retrace.hpp"
#include "apes/algo/sac.hpp"
#include "apes/algo/stage1.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2.hpp"
#include "apes/algo/stage2_actors.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/algo/stage2_objectives.hpp"
#include "apes/algo/training_state.hpp"
