#!/usr/bin/env bash
# Installs what is missing (OpenMPI too: a test runs `mpirun -n 2 apes sweep`; and matplotlib:
# tests/tools/ runs the report scripts with their figures; and qemu-user: the fingerprint tests run
# on an emulated Haswell; and pybind11 with pytest: the Python module and its tests), builds apes
# with its tests (-DAPES_WITH_MPI=ON -DAPES_PYTHON=ON), and runs the whole suite with ctest.
# Usage: scripts/test.sh [build-dir]   (default: build)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
bash "$root/scripts/install-deps.sh" --mpi --plots --qemu --python
source "$root/scripts/configure.sh"
jobs="$(nproc)"
apes_configure "$build" -DCMAKE_BUILD_TYPE=Release -DAPES_WITH_MPI=ON -DAPES_PYTHON=ON
cmake --build "$build" -j "$jobs"
ctest --test-dir "$build" --output-on-failure -j "$jobs"
