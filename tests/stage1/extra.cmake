# test_bc_cli.cpp runs the built `apes bc`: its path is a compile definition, and the test
# executable depends on it so that `cmake --build --target apes_test_stage1` builds both.
if(TARGET apes_cli)
  target_compile_definitions(apes_test_stage1 PRIVATE APES_CLI="$<TARGET_FILE:apes_cli>")
  add_dependencies(apes_test_stage1 apes_cli)
endif()
