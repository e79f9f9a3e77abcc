// Layer algo/: stage 1 (variational behavioural cloning with DAgger, every prior at once) and
// the RL core of stage 2 (Retrace targets, the double critic, SAC).
#pragma once
#include "apes/algo/stage1.hpp"
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/critic.hpp"
#include "apes/algo/retrace.hpp"
#include "apes/algo/sac.hpp"
