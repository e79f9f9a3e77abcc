find_package(Catch2 2 REQUIRED)
include(Catch)

option(APES_UNITY_TESTS "Compile each test layer (tests/<layer>/) as one translation unit" ON)

# One Catch2 main, compiled once.
add_library(apes_catch_main STATIC catch_main.cpp)
target_link_libraries(apes_catch_main PUBLIC Catch2::Catch2 apes::apes apes_trainers apes_build_flags)
# The tests' own code (and Catch2's main) at -O1, the sanitizer build's level, after the build
# type's -O3: a test layer's unit then compiles in about a quarter less CPU (docs/performance.md,
# "Compile time"). The code they test that the command runs, the trainers of apes_trainers, keeps
# the build type's level; the command's tests (tests/cli) run the command itself.
set(APES_TEST_OPTIMIZATION "-O1" CACHE STRING
    "Optimisation flag of the tests' own code, after the build type's (empty: the build type's)")
target_compile_options(apes_catch_main PUBLIC ${APES_TEST_OPTIMIZATION})

# Each folder under tests/ that holds test_*.cpp files is one test executable, named for the layer
# (tests/autodiff/*.cpp -> apes_test_autodiff). Adding a test file needs no edit here.
file(GLOB apes_test_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${apes_test_dirs})
  if(NOT IS_DIRECTORY ${dir})
    continue()
  endif()
  get_filename_component(layer ${dir} NAME)
  if(layer STREQUAL "stack" AND NOT TARGET apes::stack)
    continue()  # the Bullet Stack domain's tests need apes::stack (APES_WITH_STACK=ON)
  endif()
  file(GLOB sources CONFIGURE_DEPENDS ${dir}/test_*.cpp)
  if(NOT sources)
    continue()
  endif()
  add_executable(apes_test_${layer} ${sources})
  target_link_libraries(apes_test_${layer} PRIVATE apes_catch_main)
  # One translation unit per layer (APES_UNITY_TESTS): the layer's files instantiate the same
  # templates (Eigen's kernels, the tape, the trainers), which a unity build compiles once.
  set_target_properties(apes_test_${layer} PROPERTIES UNITY_BUILD ${APES_UNITY_TESTS}
                        UNITY_BUILD_BATCH_SIZE 0)
  if(EXISTS ${dir}/extra.cmake)
    include(${dir}/extra.cmake)  # a layer's own needs (libraries, definitions)
  endif()
  catch_discover_tests(apes_test_${layer} TEST_PREFIX "${layer}/")
endforeach()

# The consumer project: install apes into a scratch prefix, then build a separate project against it.
add_test(NAME "consumer: find_package(apes) from an install builds and runs"
  COMMAND ${CMAKE_COMMAND}
    -DAPES_SOURCE=${PROJECT_SOURCE_DIR} -DAPES_BUILD=${PROJECT_BINARY_DIR}
    -DWORK=${CMAKE_CURRENT_BINARY_DIR}/consumer-work
    -DGENERATOR=${CMAKE_GENERATOR} -DWITH_STACK=${APES_WITH_STACK}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)

# tools/report.py and tools/collect.py on a synthetic sweep folder (tests/tools/test_report.py), with
# Debian's interpreter, which has python3-matplotlib for the figures (scripts/test.sh installs it).
if(EXISTS /usr/bin/python3)
  add_test(NAME "tools: report.py and collect.py on a synthetic sweep"
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_report.py)
endif()
