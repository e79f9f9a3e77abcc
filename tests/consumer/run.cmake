# Installs apes into WORK/prefix, configures tests/consumer against that prefix only, builds it and
# runs its programs. Any failing step fails the test.
#
# FROM_SOURCE OFF: installs the build tree APES_BUILD. FROM_SOURCE ON: a bare checkout's install,
# as the README gives it: configures APES_SOURCE into WORK/apes with tests, examples and benchmarks
# off, where looking for Catch2, Google Benchmark, CLI11, MPI, OpenMP or BLAS fails the configure
# (CMAKE_DISABLE_FIND_PACKAGE_<name> makes a REQUIRED find an error), installs it, and configures
# the consumer with Catch2 and benchmark disabled too, with examples/own_env_both_stages.cpp (both
# stages on an environment of the user's own) built and run (--smoke). It then checks the package config's
# build-type warning: none for a Release consumer, one for a consumer with no build type.
# PROCESSOR x86_64: the consumer must report the instruction set apes passes on (AVX2 and FMA).
file(REMOVE_RECURSE ${WORK})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer step failed (${rc}): ${ARGN}")
  endif()
endfunction()
# Like run, and `out` holds the step's stdout and stderr.
function(run_capture out)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE text ERROR_VARIABLE text)
  message("${text}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer step failed (${rc}): ${ARGN}")
  endif()
  set(${out} "${text}" PARENT_SCOPE)
endfunction()

set(not_found)
set(consumer_args -G ${GENERATOR} --no-warn-unused-cli -DCMAKE_PREFIX_PATH=${WORK}/prefix
    -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
if(FROM_SOURCE)
  foreach(package Catch2 benchmark CLI11 MPI OpenMP BLAS)
    list(APPEND not_found -DCMAKE_DISABLE_FIND_PACKAGE_${package}=ON)
  endforeach()
  run(${CMAKE_COMMAND} -S ${APES_SOURCE} -B ${WORK}/apes -G ${GENERATOR} --no-warn-unused-cli
      -DCMAKE_BUILD_TYPE=Release -DAPES_BUILD_TESTS=OFF -DAPES_BUILD_EXAMPLES=OFF
      -DAPES_BUILD_BENCHMARKS=OFF -DAPES_WITH_STACK=${WITH_STACK}
      -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF ${not_found})
  run(${CMAKE_COMMAND} --install ${WORK}/apes --prefix ${WORK}/prefix)
  list(APPEND consumer_args -DCMAKE_DISABLE_FIND_PACKAGE_Catch2=ON
       -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON)
else()
  run(${CMAKE_COMMAND} --install ${APES_BUILD} --prefix ${WORK}/prefix)
endif()

set(warning "apes: CMAKE_BUILD_TYPE is empty")
set(own_env OFF)
if(FROM_SOURCE)
  set(own_env ON)  # both stages on an environment of the consumer's own, from the package alone
endif()
run_capture(text ${CMAKE_COMMAND} -S ${APES_SOURCE}/tests/consumer -B ${WORK}/build
            -DCMAKE_BUILD_TYPE=Release -DCONSUMER_OWN_ENV=${own_env} ${consumer_args})
string(FIND "${text}" "${warning}" at)
if(NOT at EQUAL -1)
  message(FATAL_ERROR "a Release consumer got the build-type warning")
endif()
run(${CMAKE_COMMAND} --build ${WORK}/build)
run_capture(text ${WORK}/build/consumer)
if(PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND NOT text MATCHES "AVX2 and FMA: yes")
  message(FATAL_ERROR "the consumer was not compiled for x86-64-v3 (APES_ISA_FLAGS)")
endif()
if(WITH_STACK)
  run(${WORK}/build/consumer_stack)
endif()
if(own_env)
  run_capture(text ${WORK}/build/own_env_both_stages --smoke)
  if(NOT text MATCHES "APES +return" OR NOT text MATCHES "RecSAC +return")
    message(FATAL_ERROR "own_env_both_stages did not print both methods' returns")
  endif()
endif()

if(FROM_SOURCE)
  run_capture(text ${CMAKE_COMMAND} -S ${APES_SOURCE}/tests/consumer -B ${WORK}/build-no-type
              ${consumer_args})
  string(FIND "${text}" "${warning}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "a consumer with no build type got no warning from the package config")
  endif()
endif()
