# Installs apes from the build tree into WORK/prefix, configures tests/consumer against that
# prefix only, builds it and runs the program. Any failing step fails the test.
file(REMOVE_RECURSE ${WORK})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "consumer step failed (${rc}): ${ARGN}")
  endif()
endfunction()
run(${CMAKE_COMMAND} --install ${APES_BUILD} --prefix ${WORK}/prefix)
run(${CMAKE_COMMAND} -S ${APES_SOURCE}/tests/consumer -B ${WORK}/build -G ${GENERATOR}
    -DCMAKE_PREFIX_PATH=${WORK}/prefix -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)
run(${CMAKE_COMMAND} --build ${WORK}/build)
run(${WORK}/build/consumer)
if(WITH_STACK)
  run(${WORK}/build/consumer_stack)
endif()
