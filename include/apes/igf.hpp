// Layer igf/: information gating functions (hard masks with their input layouts, and APES's
// learnt soft mask).
#pragma once
#include "apes/igf/inputs.hpp"
#include "apes/igf/mask.hpp"
