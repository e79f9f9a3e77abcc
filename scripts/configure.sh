# Sourced by the build scripts: apes_configure BUILD [CMAKE_ARGS...] configures this checkout into
# the build folder BUILD, quietly. A new folder gets the Ninja generator when ninja is installed
# (scripts/install-deps.sh installs Debian's ninja-build): it starts compiling a target's sources
# while the libraries it links are still being built, and it has no recursive make. The clean
# build of scripts/test.sh took 233 s with Ninja against 253 s with Makefiles on the same quiet
# machine (docs/performance.md, "Compile time"). A folder that CMake has configured already keeps
# its generator, so an existing build folder still works.
apes_configure() {
  local build="$1"
  shift
  local generator=()
  if [[ ! -f "$build/CMakeCache.txt" ]] && command -v ninja >/dev/null 2>&1; then
    generator=(-G Ninja)
  fi
  cmake -S "$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)" -B "$build" "${generator[@]}" "$@" >/dev/null
}
