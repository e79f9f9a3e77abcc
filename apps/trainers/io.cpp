// The second source of the build's apes_trainers library: the JSON file functions of
// apes/io/json_file.hpp and the config binder's functions for Stage1ConfigFile and
// Stage2ConfigFile (APES_IO_PRECOMPILED_CONFIG), compiled once. Every other unit of the build sees
// declarations (docs/performance.md, "Compile time"). A unit of its own, so that it compiles beside
// the trainers (corridor.cpp) on a second core.
#define APES_IO_DEFINE 1
#include "apes/io/json_file.hpp"
#include "apes/io/stage1_config.hpp"
#include "apes/io/stage2_config.hpp"
