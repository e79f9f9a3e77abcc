# test_bc_cli.cpp runs the built `apes bc`: its path is a compile definition, and the test
# executable (the group it is in: apes_tests_training) depends on it, so that building that target
# builds both.
if(TARGET apes_cli)
  target_compile_definitions(${apes_test_target} PRIVATE APES_CLI="$<TARGET_FILE:apes_cli>")
  add_dependencies(${apes_test_target} apes_cli)
endif()
