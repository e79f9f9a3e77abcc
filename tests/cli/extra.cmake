# The CLI tests run the built `apes` executable: its path is a compile definition, and the test
# executable depends on it so that `cmake --build --target apes_test_cli` builds both.
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(apes_test_cli PRIVATE nlohmann_json::nlohmann_json)
if(TARGET apes_cli)
  target_compile_definitions(apes_test_cli PRIVATE APES_CLI="$<TARGET_FILE:apes_cli>")
  add_dependencies(apes_test_cli apes_cli)
endif()
