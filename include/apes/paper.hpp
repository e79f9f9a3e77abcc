// Layer paper/: what names the toolkit's environments and tasks (the paper's presets for
// CorridorMaze and Stack, their depths, CorridorMaze's policies and precompiled trainers);
// nothing below it knows an environment by name.
#pragma once
#include "apes/paper/corridor.hpp"
#include "apes/paper/presets.hpp"
