#!/usr/bin/env bash
# The main job: installs what is missing, builds the `apes` command and runs the embedded default
# experiment, APES end to end on CorridorMaze with the quick preset: stage 1 clones the expert
# with DAgger while all seven priors distil it (runs/main/bc/), then stage 2 transfers to the
# sparse-2 task with APES and with RecSAC, the baseline without priors or hierarchy
# (runs/main/apes/, runs/main/rec-sac/). Both stages show progress; the run ends with a table of
# both methods' returns beside the paper's Table 2.
# Usage: scripts/main.sh [extra `apes run` options, e.g. --seed 3 or --task semi-sparse-4]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build"
bash "$root/scripts/install-deps.sh" --mpi
source "$root/scripts/configure.sh"
apes_configure "$build" -DCMAKE_BUILD_TYPE=Release -DAPES_WITH_MPI=ON
cmake --build "$build" -j "$(nproc)" --target apes_cli
exec "$build/bin/apes" run --env corridor --task sparse-2 --method apes --method rec-sac \
  --preset quick --seed 0 --out "$root/runs/main" "$@"
