cmake_minimum_required(VERSION 3.25)
file(STRINGS include/apes/core/version.hpp apes_version_line REGEX "define APES_VERSION_STRING")
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" apes_version "${apes_version_line}")
project(apes VERSION ${apes_version} LANGUAGES CXX
        DESCRIPTION "Header-only C++20 toolkit for skill transfer in RL with priors, hierarchy and information asymmetry")

# The README's "Install" section says what each option needs. With the first three OFF nothing is
# compiled, and the package needs Eigen and nlohmann_json only (and Bullet with APES_WITH_STACK):
# Catch2, Google Benchmark, CLI11, OpenMP and MPI are looked for only by an option that needs them.
option(APES_BUILD_TESTS "Build the test suite (needs Catch2 2)" ${PROJECT_IS_TOP_LEVEL})
option(APES_BUILD_EXAMPLES "Build the examples and the apes command (needs CLI11)" ${PROJECT_IS_TOP_LEVEL})
option(APES_BUILD_BENCHMARKS "Build the benchmarks (needs libbenchmark-dev)" ${PROJECT_IS_TOP_LEVEL})
option(APES_WITH_STACK "Build and install the Bullet Stack domain (apes::stack; needs Bullet)" ON)
option(APES_USE_BLAS "Route Eigen's gemm to OpenBLAS (EIGEN_USE_BLAS)" OFF)
option(APES_OPENMP "Let Eigen's gemm use both cores through OpenMP in what this project compiles" ON)
option(APES_SANITIZE "Build with -fsanitize=address,undefined (scripts/sanitize.sh)" OFF)
option(APES_FUZZ "Build the libFuzzer targets of fuzz/ (needs clang; scripts/fuzz.sh)" OFF)
option(APES_WITH_MPI "Let `apes sweep` spread runs over MPI ranks (needs libopenmpi-dev)" OFF)
option(APES_PYTHON "Build the Python module apes (python/; needs pybind11-dev and python3-dev)" OFF)
option(APES_NATIVE "Compile for this machine's CPU (-march=native): fastest, but its numbers are this CPU kind's only" OFF)

# A build of apes itself defaults to Release. Added to another project (add_subdirectory,
# FetchContent), apes leaves that project's build type alone and warns as the installed package
# does (cmake/apesBuildTypeCheck.cmake).
if(PROJECT_IS_TOP_LEVEL)
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
else()
  include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/apesBuildTypeCheck.cmake)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/apesIsa.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)

# --- apes::apes: the header-only library --------------------------------------------------------
add_library(apes INTERFACE)
add_library(apes::apes ALIAS apes)
target_compile_features(apes INTERFACE cxx_std_20)
target_include_directories(apes INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(apes INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json)
# A project that adds apes with add_subdirectory or FetchContent compiles apes code for the same
# instruction set as an installed package's consumer (cmake/apesConfig.cmake.in, APES_ISA_FLAGS).
# This project's own targets take it from apes_build_flags instead (in Release builds).
if(NOT PROJECT_IS_TOP_LEVEL)
  apes_isa_flags_for(apes_default_isa_flags "${APES_NATIVE}")
  set(APES_ISA_FLAGS "${apes_default_isa_flags}" CACHE STRING
      "Instruction-set flags for C++ code that links apes::apes (empty: the compiler's default)")
  foreach(flag IN LISTS APES_ISA_FLAGS)
    target_compile_options(apes INTERFACE $<$<COMPILE_LANG_AND_ID:CXX,GNU,Clang>:${flag}>)
  endforeach()
endif()

# --- apes::stack: adds Bullet ---------------------------------------------------------------
if(APES_WITH_STACK)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET GLOBAL bullet)
  add_library(apes_stack INTERFACE)
  add_library(apes::stack ALIAS apes_stack)
  set_target_properties(apes_stack PROPERTIES EXPORT_NAME stack)
  target_link_libraries(apes_stack INTERFACE apes PkgConfig::BULLET)
endif()

# --- build settings shared by everything this project compiles itself -------------------------
add_library(apes_build_flags INTERFACE)
# The instruction set (cmake/apesIsa.cmake): x86-64-v3 by default, -march=native with APES_NATIVE.
apes_isa_flags_for(apes_isa_flags "${APES_NATIVE}")
target_compile_options(apes_build_flags INTERFACE -Wall -Wextra -Wpedantic
  $<$<CONFIG:Release>:${apes_isa_flags}>
  # GCC 12 reports (maybe-)uninitialized variables inside its own AVX-512 intrinsics headers
  # (`__m512 __Y = __Y;` in avx512fintrin.h) whenever Eigen's kernels are inlined: GCC bug
  # 105593, fixed in GCC 13. It says nothing about our code, and it is off for GCC < 13 only.
  $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-uninitialized>
  $<$<AND:$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:-Wno-maybe-uninitialized>)
# Only what this project compiles itself (tests, examples, benchmarks, fuzzers) links these: the
# installed targets carry neither OpenMP nor BLAS, so a package-only build looks for neither.
set(apes_compiles_code OFF)
if(APES_BUILD_TESTS OR APES_BUILD_EXAMPLES OR APES_BUILD_BENCHMARKS OR APES_FUZZ)
  set(apes_compiles_code ON)
endif()
if(APES_OPENMP AND apes_compiles_code)
  find_package(OpenMP REQUIRED)
  target_link_libraries(apes_build_flags INTERFACE OpenMP::OpenMP_CXX)
endif()
if(APES_SANITIZE)
  # Any report aborts the program, so a test with a sanitizer report fails. -O1 (after the build
  # type's -O3) halves the sanitized compile time; -g1 gives the reports their line numbers.
  set(apes_sanitize_flags -fsanitize=address,undefined -fno-omit-frame-pointer
      -fno-sanitize-recover=undefined)
  target_compile_options(apes_build_flags INTERFACE ${apes_sanitize_flags} -O1 -g1)
  target_link_options(apes_build_flags INTERFACE ${apes_sanitize_flags})
endif()
if(APES_USE_BLAS AND apes_compiles_code)
  find_package(BLAS REQUIRED)
  target_compile_definitions(apes_build_flags INTERFACE EIGEN_USE_BLAS)
  target_link_libraries(apes_build_flags INTERFACE ${BLAS_LIBRARIES})
endif()

# --- apes_precompiled: the common trainers, compiled once ------------------------------------------
# Stage 1 of methods::Stage1Priors and stage 2 of every method on CorridorMaze, for the command, the
# examples and the tests: apes/paper/corridor.hpp lists them once, as definitions in
# precompiled/corridor.cpp and as declarations everywhere else. It is a build-time library only:
# the installed toolkit stays header-only. One translation unit for the trainers, one for the JSON
# file and config functions (precompiled/io.cpp) and one for the autodiff ops
# (precompiled/autodiff.cpp), which compile beside it (docs/performance.md, "Compile time"). The
# benchmarks link it too, for the ops.
#
# With the command and the Stack domain, the Stack domain's eleven trainers (precompiled/stack.hpp)
# join CorridorMaze's in that one unit (a unity group): the two lists share the critic, the
# optimiser, the networks and the checkpoint code, which one unit compiles once (51 s of CPU against
# 35 + 38 s as two units). The library then links Bullet, and every unit that links it sees the
# Stack trainers as declarations (APES_PRECOMPILED_STACK_TRAINERS).
if(APES_BUILD_EXAMPLES OR APES_BUILD_TESTS OR APES_BUILD_BENCHMARKS)
  add_library(apes_precompiled STATIC precompiled/corridor.cpp precompiled/io.cpp
              precompiled/autodiff.cpp)
  target_link_libraries(apes_precompiled PUBLIC apes::apes apes_build_flags)
  target_compile_definitions(apes_precompiled PUBLIC APES_PRECOMPILED_TRAINERS=1)
  if(APES_BUILD_EXAMPLES AND APES_WITH_STACK)
    target_sources(apes_precompiled PRIVATE precompiled/stack.cpp)
    target_link_libraries(apes_precompiled PUBLIC apes::stack)
    target_compile_definitions(apes_precompiled PUBLIC APES_PRECOMPILED_STACK_TRAINERS=1)
    set_target_properties(apes_precompiled PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
    set_source_files_properties(precompiled/corridor.cpp precompiled/stack.cpp
                                PROPERTIES UNITY_GROUP trainers)
  endif()
endif()

# The folders in the order Ninja should start their compiles (Ninja 1.11, Debian 12's, starts ready
# compiles in the order of the build file, which follows this one): the command and the test
# executables, the longest units, before the examples and benchmarks, which then fill both cores
# to the end of a -j2 build.
if(APES_BUILD_EXAMPLES)
  add_subdirectory(apps)
  # `mpirun -n K apes sweep ...` (apps/apes/sweep/mpi.hpp): only the sweep touches MPI, and only when
  # started by an MPI launcher.
  if(APES_WITH_MPI AND TARGET apes_cli)
    find_package(MPI REQUIRED COMPONENTS CXX)
    target_link_libraries(apes_cli PRIVATE MPI::MPI_CXX)
    target_compile_definitions(apes_cli PRIVATE APES_WITH_MPI=1)
  endif()
endif()
if(APES_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(APES_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(APES_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(APES_FUZZ)
  add_subdirectory(fuzz)
endif()
if(APES_PYTHON)
  add_subdirectory(python)
endif()

# --- install and package config -------------------------------------------------------------
install(DIRECTORY include/apes DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(apes_targets apes)
if(APES_WITH_STACK)
  list(APPEND apes_targets apes_stack)
endif()
install(TARGETS ${apes_targets} EXPORT apesTargets)
install(EXPORT apesTargets NAMESPACE apes:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/apes)
configure_package_config_file(cmake/apesConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/apesConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/apes)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/apesConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/apesConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/apesConfigVersion.cmake
  cmake/apesBuildTypeCheck.cmake cmake/apesIsa.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/apes)
