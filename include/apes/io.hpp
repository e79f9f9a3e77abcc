// Layer io/: strict JSON configs bound to described structs, atomic JSON files, progress output
// and result tables, run directories with checkpoints. Needs nlohmann_json.
#pragma once
#include "apes/io/checkpoint.hpp"
#include "apes/io/config.hpp"
#include "apes/io/json_file.hpp"
#include "apes/io/progress.hpp"
#include "apes/io/stage1_config.hpp"
#include "apes/io/stage2_config.hpp"
#include "apes/io/sweep_spec.hpp"
