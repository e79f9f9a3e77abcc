# Sourced by the build scripts: apes_generator DIR prints the CMake generator option for a new build
# folder DIR. Ninja when it is installed (scripts/install-deps.sh installs Debian's ninja-build):
# it starts compiling a target's sources while the libraries it links are still being built, and
# it has no recursive make. The clean build of scripts/test.sh took 233 s with Ninja against
# 253 s with Makefiles on the same quiet machine (docs/performance.md, "Compile time"). A folder
# that CMake has configured already keeps its generator, so an existing build folder still works.
apes_generator() {
  if [[ ! -f "$1/CMakeCache.txt" ]] && command -v ninja >/dev/null 2>&1; then
    echo "-G Ninja"
  fi
}
