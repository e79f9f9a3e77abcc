# The CLI tests run the built `apes` executable: its path is a compile definition, and the test
# executable (the group it is in: apes_tests_commands) depends on it, so that building that target
# builds both.
if(TARGET apes_cli)
  target_compile_definitions(${apes_test_target} PRIVATE APES_CLI="$<TARGET_FILE:apes_cli>"
                             APES_SWEEPS_DIR="${PROJECT_SOURCE_DIR}/sweeps")
  add_dependencies(${apes_test_target} apes_cli)
  # test_stack_cli.cpp needs the Stack subcommands (apes::stack and libstb-dev, apps/CMakeLists.txt).
  # test_stack_stages.cpp needs `apes bc` and `apes transfer` with --env stack (apes::stack).
  if(TARGET apes_stack)
    target_compile_definitions(${apes_test_target} PRIVATE APES_CLI_WITH_STACK=1)
  endif()
  get_property(apes_cli_render GLOBAL PROPERTY APES_CLI_RENDER)
  if(apes_cli_render)
    target_compile_definitions(${apes_test_target} PRIVATE APES_CLI_STACK=1)
  endif()
endif()
# test_sweep_cli.cpp's MPI case (`mpirun -n 2 apes sweep` against the same sweep without MPI)
# needs an `apes` built with -DAPES_WITH_MPI=ON.
if(TARGET apes_cli AND APES_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  target_compile_definitions(${apes_test_target} PRIVATE APES_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
