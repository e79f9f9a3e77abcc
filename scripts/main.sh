#!/usr/bin/env bash
# The main job: installs what is missing, builds the `apes` command and runs the embedded default
# experiment — APES stage 1 on CorridorMaze with the quick preset: one hierarchical policy clones
# the expert with DAgger while all seven priors (APES and its ablations) distil it. It shows
# progress while it trains and ends with the result table (KL per prior, mask entropy, the
# cloned policy's return). Results land in runs/main/ (config.json, result.json,
# attention.json, checkpoint/).
# Usage: scripts/main.sh [extra `apes bc` options, e.g. --seed 3 or --preset paper]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build"
bash "$root/scripts/install-deps.sh"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j "$(nproc)" --target apes_cli
exec "$build/bin/apes" bc --env corridor --preset quick --seed 0 --out "$root/runs/main" "$@"
