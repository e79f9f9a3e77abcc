#!/usr/bin/env bash
# Installs, from Debian's packages, whatever apes needs that is not there yet.
# Idempotent: a second run installs nothing and says so.
set -euo pipefail
# libstb-dev: stb_image_write for `apes render` (PNG snapshots of the Stack domain, -lstb).
packages=(build-essential cmake g++ pkg-config libeigen3-dev libbullet-dev catch2 libcli11-dev
          nlohmann-json3-dev libbenchmark-dev libopenblas-dev libstb-dev)
# --plots adds what the drawing scripts in tools/ need (Debian's matplotlib; run them with
# /usr/bin/python3, which is Debian's interpreter).
[ "${1:-}" = "--plots" ] && packages+=(python3-matplotlib)
# --fuzz adds what scripts/fuzz.sh needs: clang and its libFuzzer and sanitizer runtimes.
[ "${1:-}" = "--fuzz" ] && packages+=(clang libclang-rt-14-dev)
# --libtorch adds what benchmarks/libtorch/ needs (scripts/bench_vs_libtorch.sh).
[ "${1:-}" = "--libtorch" ] && packages+=(libtorch-dev)
# --mpi adds OpenMPI, for `mpirun -n K apes sweep` (-DAPES_WITH_MPI=ON; scripts/test.sh runs a
# sweep on two ranks).
[ "${1:-}" = "--mpi" ] && packages+=(openmpi-bin libopenmpi-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
