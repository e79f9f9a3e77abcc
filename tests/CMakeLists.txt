find_package(Catch2 2 REQUIRED)
include(Catch)

option(APES_UNITY_TESTS "Compile each test executable (a group of layers) as one translation unit" ON)

# One Catch2 main, compiled once.
add_library(apes_catch_main STATIC catch_main.cpp)
target_link_libraries(apes_catch_main PUBLIC Catch2::Catch2 apes::apes apes_precompiled apes_build_flags)
# The tests' own code (and Catch2's main) at -Og, after the build type's -O3: GCC's cheapest level
# that still optimises. The four test units and Catch2's main compiled in 83 s of CPU at -Og
# against 107 s at -O1 (the level before 2026-12-23), and ctest took the same time
# (54.5 s against 53.8 s; docs/performance.md, "Compile time"). The code they test that the command
# runs, the trainers of apes_precompiled, keeps the build type's level; the command's tests
# (tests/cli) run the command itself. The sanitizer build's -O1 comes after this flag and wins.
set(APES_TEST_OPTIMIZATION "-Og" CACHE STRING
    "Optimisation flag of the tests' own code, after the build type's (empty: the build type's)")
target_compile_options(apes_catch_main PUBLIC ${APES_TEST_OPTIMIZATION})

# Each folder under tests/ that holds test_*.cpp files is a layer, whose test cases ctest names
# "<layer>/<test case>". Layers are compiled in groups: one test executable per group
# (apes_tests_<group>), and with APES_UNITY_TESTS one translation unit, because the layers of a
# group instantiate the same code (Catch2's assertions, Eigen's kernels, the tape, the networks, the
# JSON and checkpoint code), which one unit compiles once: core to policy took 17 s of CPU as one
# unit against 36 s as six, nn to stage2 32 s against 60 s (docs/performance.md, "Compile
# time"). A layer named in no group is an executable of its own (apes_test_<layer>), so adding a
# test file or folder needs no edit here. autodiff_alloc stays alone: it replaces operator new
# for its whole executable. nn and dist are in different groups: each includes
# nn/allocation_counter.hpp, which replaces malloc for its executable.
set(apes_test_groups
  "training: nn io stage1 stage2"
  "units: core data igf env dist policy autodiff"
  "commands: cli stack")
file(GLOB apes_test_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
set(apes_test_layers)
foreach(dir ${apes_test_dirs})
  get_filename_component(layer ${dir} NAME)
  file(GLOB sources CONFIGURE_DEPENDS ${dir}/test_*.cpp)
  if(NOT IS_DIRECTORY ${dir} OR NOT sources)
    continue()
  endif()
  if(layer STREQUAL "stack" AND NOT TARGET apes::stack)
    continue()  # the Bullet Stack domain's tests need apes::stack (APES_WITH_STACK=ON)
  endif()
  list(APPEND apes_test_layers ${layer})
  set(apes_sources_${layer} ${sources})
endforeach()
# Each executable's layers (apes_layers_<target>), the groups first and the largest first: Ninja
# starts their compiles first (the top-level CMakeLists.txt).
set(apes_test_targets)
set(apes_grouped_layers)
foreach(group ${apes_test_groups})
  string(REGEX REPLACE ":.*" "" name "${group}")
  string(REGEX REPLACE ".*: *" "" members "${group}")
  separate_arguments(members)
  set(layers)
  foreach(layer ${members})
    if(layer IN_LIST apes_test_layers)
      list(APPEND layers ${layer})
    endif()
  endforeach()
  if(layers)
    list(APPEND apes_test_targets apes_tests_${name})
    set(apes_layers_apes_tests_${name} ${layers})
    list(APPEND apes_grouped_layers ${layers})
  endif()
endforeach()
foreach(layer ${apes_test_layers})
  if(NOT layer IN_LIST apes_grouped_layers)
    list(APPEND apes_test_targets apes_test_${layer})
    set(apes_layers_apes_test_${layer} ${layer})
  endif()
endforeach()

foreach(apes_test_target ${apes_test_targets})
  set(sources)
  set(stems)
  foreach(layer ${apes_layers_${apes_test_target}})
    list(APPEND sources ${apes_sources_${layer}})
    # The layer's test cases: Catch2 tags each with its file's name (-#, "[#test_rng]").
    set(tags)
    foreach(src ${apes_sources_${layer}})
      get_filename_component(stem ${src} NAME_WE)
      if(stem IN_LIST stems)
        message(FATAL_ERROR "tests/${layer}/${stem}.cpp: another layer of ${apes_test_target} has "
                "a file of the same name, and ctest tells the layers' tests apart by file name: "
                "rename one of them")
      endif()
      list(APPEND stems ${stem})
      list(APPEND tags "[#${stem}]")
    endforeach()
    list(JOIN tags "," apes_spec_${layer})
  endforeach()
  add_executable(${apes_test_target} ${sources})
  target_link_libraries(${apes_test_target} PRIVATE apes_catch_main)
  set_target_properties(${apes_test_target} PROPERTIES UNITY_BUILD ${APES_UNITY_TESTS}
                        UNITY_BUILD_BATCH_SIZE 0)
  foreach(layer ${apes_layers_${apes_test_target}})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/extra.cmake)
      include(${CMAKE_CURRENT_SOURCE_DIR}/${layer}/extra.cmake)  # a layer's own needs
    endif()
    # --warn NoTests: a ctest entry that matches no test case fails instead of passing empty
    # (a ';' in a test case's name cuts ctest's copy of it short: such a test never ran).
    catch_discover_tests(${apes_test_target} TEST_PREFIX "${layer}/" TEST_SPEC "-#"
                         "${apes_spec_${layer}}" EXTRA_ARGS --warn NoTests)
  endforeach()
endforeach()

# The consumer project: install apes into a scratch prefix, then build a separate project against
# it; from this build tree, and from the source tree configured as a bare checkout's install
# (tests, examples and benchmarks off; Catch2, benchmark, CLI11, MPI, OpenMP and BLAS not looked
# for; tests/consumer/run.cmake).
add_test(NAME "consumer: find_package(apes) from an install builds and runs"
  COMMAND ${CMAKE_COMMAND}
    -DAPES_SOURCE=${PROJECT_SOURCE_DIR} -DAPES_BUILD=${PROJECT_BINARY_DIR}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer-work
    -DGENERATOR=${CMAKE_GENERATOR} -DWITH_STACK=${APES_WITH_STACK}
    -DPROCESSOR=${CMAKE_SYSTEM_PROCESSOR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
add_test(NAME "consumer: a bare checkout's install (tests, examples, benchmarks off) builds and runs, with both stages on an environment of its own, and warns a consumer with no build type"
  COMMAND ${CMAKE_COMMAND}
    -DAPES_SOURCE=${PROJECT_SOURCE_DIR} -DFROM_SOURCE=ON
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer-bare-work
    -DGENERATOR=${CMAKE_GENERATOR} -DWITH_STACK=${APES_WITH_STACK}
    -DPROCESSOR=${CMAKE_SYSTEM_PROCESSOR}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)

# tools/report.py and tools/collect.py on a synthetic sweep folder (tests/tools/test_report.py), with
# Debian's interpreter, which has python3-matplotlib for the figures (scripts/test.sh installs it).
if(EXISTS /usr/bin/python3)
  add_test(NAME "tools: report.py and collect.py on a synthetic sweep"
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_report.py)
  add_test(NAME "tools: paper_protocol.py picks alpha_m and the stage-1 seed by the declared rule"
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_paper_protocol.py)
  add_test(NAME "tools: stack_episodes.py says where Stack episodes stop and what became of the next block"
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_stack_episodes.py)
endif()

# The numerical fingerprint (tools/fingerprint.py): short runs of both stages on CorridorMaze, stage 1
# on Stack and SAC on Pendulum, whose files must hash to the committed tests/fingerprint.json, on
# this CPU with one and two threads, with glibc told to hide AVX-512, AVX2 and FMA from its own
# dispatch (libm then takes its SSE2 variants), and on QEMU's emulated Haswell (AVX2 and FMA only,
# other cache sizes; Debian's qemu-user, which scripts/test.sh installs). The committed hashes hold
# for the portable build (x86-64-v3) of one toolchain: another compiler, Eigen or Bullet skips the
# tests (exit 77) rather than compare bits that were never meant to agree (docs/reproduce.md, "Same
# seed, another CPU"). tools/fingerprint.py --write makes the file anew after a change that is meant
# to change the numbers.
if(TARGET apes_cli AND EXISTS /usr/bin/python3 AND CMAKE_BUILD_TYPE STREQUAL "Release"
   AND NOT APES_SANITIZE AND NOT APES_NATIVE AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(apes_toolchain "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}, Eigen ${Eigen3_VERSION}")
  if(APES_WITH_STACK)
    string(APPEND apes_toolchain ", Bullet ${BULLET_VERSION}")
  endif()
  string(APPEND apes_toolchain ", ${apes_isa_flags}")
  set(apes_fingerprint /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tools/fingerprint.py
      --apes $<TARGET_FILE:apes_cli> --toolchain "${apes_toolchain}"
      --check ${CMAKE_CURRENT_SOURCE_DIR}/fingerprint.json)
  add_test(NAME "fingerprint: the committed hashes, one thread" COMMAND ${apes_fingerprint})
  add_test(NAME "fingerprint: the committed hashes, two threads"
    COMMAND ${apes_fingerprint} --threads 2)
  add_test(NAME "fingerprint: the committed hashes, glibc dispatch without AVX-512, AVX2 and FMA"
    COMMAND ${apes_fingerprint}
      --setenv GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX512F,-AVX512VL,-AVX512BW,-AVX512DQ,-AVX512CD,-AVX2,-FMA,-FMA4)
  add_test(NAME "fingerprint: the committed hashes on QEMU's emulated Haswell (AVX2 only)"
    COMMAND ${apes_fingerprint} --wrap "qemu-x86_64 -cpu Haswell")
  set_tests_properties("fingerprint: the committed hashes, one thread"
    "fingerprint: the committed hashes, two threads"
    "fingerprint: the committed hashes, glibc dispatch without AVX-512, AVX2 and FMA"
    "fingerprint: the committed hashes on QEMU's emulated Haswell (AVX2 only)"
    PROPERTIES SKIP_RETURN_CODE 77)
endif()
