#!/usr/bin/env bash
# Installs, from Debian's packages, whatever apes needs that is not there yet.
# Idempotent: a second run installs nothing and says so.
set -euo pipefail
# libstb-dev: stb_image_write for `apes render` (PNG snapshots of the Stack domain, -lstb).
# ninja-build: the build scripts' generator (scripts/configure.sh).
packages=(build-essential cmake g++ pkg-config libeigen3-dev libbullet-dev catch2 libcli11-dev
          nlohmann-json3-dev libbenchmark-dev libopenblas-dev libstb-dev ninja-build)
# Optional extras, any number of them (e.g. `install-deps.sh --mpi --plots`):
#   --plots     what the drawing scripts in tools/ need (Debian's matplotlib; run them with
#               /usr/bin/python3, which is Debian's interpreter); tests/tools/ tests them
#   --fuzz      what scripts/fuzz.sh needs: clang and its libFuzzer and sanitizer runtimes
#   --libtorch  what benchmarks/libtorch/ needs (scripts/bench_vs_libtorch.sh)
#   --qemu      Debian's qemu-user, whose emulated Haswell runs the fingerprint tests on another CPU
#               (tests/CMakeLists.txt; scripts/test.sh installs it)
#   --mpi       OpenMPI, for `mpirun -n K apes sweep` (-DAPES_WITH_MPI=ON; scripts/test.sh runs a
#               sweep on two ranks)
#   --python    what the Python module needs (-DAPES_PYTHON=ON, python/): pybind11, Debian's
#               python3-dev and NumPy, and pytest for its tests (scripts/test.sh builds and tests it)
for flag in "$@"; do
  case "$flag" in
    --plots) packages+=(python3-matplotlib) ;;
    --fuzz) packages+=(clang libclang-rt-14-dev) ;;
    --libtorch) packages+=(libtorch-dev) ;;
    --mpi) packages+=(openmpi-bin libopenmpi-dev) ;;
    --qemu) packages+=(qemu-user) ;;
    --python) packages+=(pybind11-dev python3-dev python3-numpy python3-pytest) ;;
    *) echo "install-deps: unknown option '$flag' (known: --plots --fuzz --libtorch --mpi --qemu --python)" >&2
       exit 2 ;;
  esac
done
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
