// Layer io/: persistence and output, on a low floor (it needs only core/ and nn/): strict JSON
// configs bound to described structs (the stage configs describe themselves with it, in algo/),
// atomic JSON files, progress output and result tables, checkpoints, sweep specs, CorridorMaze's
// settings as runs record them (the one header that needs env/). Needs nlohmann_json.
#pragma once
#include "apes/io/checkpoint.hpp"
#include "apes/io/config.hpp"
#include "apes/io/corridor_settings.hpp"
#include "apes/io/json_file.hpp"
#include "apes/io/progress.hpp"
#include "apes/io/sweep_spec.hpp"
