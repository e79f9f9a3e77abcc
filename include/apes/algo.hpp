// Layer algo/: stage 1 (variational behavioural cloning with DAgger, every prior at once).
#pragma once
#include "apes/algo/stage1.hpp"
#include "apes/algo/stage1_config.hpp"
