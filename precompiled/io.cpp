// The second source of the build's apes_precompiled library: the JSON file functions of
// apes/io/json_file.hpp (their definitions, json_file-inl.hpp), the CBOR functions of
// apes/nn/serialize.hpp (serialize-inl.hpp) and the config binder's functions for
// Stage1Config and Stage2Config, compiled once. Every unit of the build, this one
// included, sees declarations (APES_PRECOMPILED_TRAINERS, docs/performance.md, "Compile time");
// this unit then gives the definitions. A unit of its own, so that it compiles beside the trainers
// (corridor.cpp) on a second core.
#include "apes/algo/stage1_config.hpp"
#include "apes/algo/stage2_config.hpp"
#include "apes/io/json_file-inl.hpp"
#include "apes/nn/serialize-inl.hpp"

namespace apes::io {
APES_IO_CONFIG_FUNCTIONS(template, ::apes::Stage1Config)
APES_IO_CONFIG_FUNCTIONS(template, ::apes::Stage2Config)
}  // namespace apes::io
