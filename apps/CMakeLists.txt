# The apes command-line front end: apps/apes/*.cpp.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
file(GLOB apes_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apes/*.cpp)
# The Stack domain's translation units (expert_stack.cpp, bc_stack.cpp, transfer_stack.cpp,
# render.cpp) are the only sources that include Bullet; without apes::stack (APES_WITH_STACK=OFF)
# they are left out and `--env stack` says so. render.cpp also needs Debian's libstb-dev
# (stb_image_write, -lstb).
set(apes_cli_stack_sources ${CMAKE_CURRENT_SOURCE_DIR}/apes/expert_stack.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/apes/bc_stack.cpp ${CMAKE_CURRENT_SOURCE_DIR}/apes/transfer_stack.cpp)
set(apes_cli_render_sources ${CMAKE_CURRENT_SOURCE_DIR}/apes/render.cpp)
find_path(APES_STB_INCLUDE_DIR stb/stb_image_write.h)
find_library(APES_STB_LIBRARY stb)
set(apes_cli_render OFF)
if(TARGET apes_stack AND APES_STB_INCLUDE_DIR AND APES_STB_LIBRARY)
  set(apes_cli_render ON)
endif()
if(NOT TARGET apes_stack)
  list(REMOVE_ITEM apes_cli_sources ${apes_cli_stack_sources})
endif()
if(NOT apes_cli_render)
  list(REMOVE_ITEM apes_cli_sources ${apes_cli_render_sources})
  if(TARGET apes_stack)
    message(STATUS "apes render left out: libstb-dev (stb/stb_image_write.h, libstb) not found")
  endif()
endif()
if(apes_cli_sources)
  add_executable(apes_cli ${apes_cli_sources})
  set_target_properties(apes_cli PROPERTIES OUTPUT_NAME apes RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  target_link_libraries(apes_cli PRIVATE apes::apes apes_precompiled apes_build_flags CLI11::CLI11 nlohmann_json::nlohmann_json)
  # One translation unit (APES_UNITY_CLI, on by default): every source of the command generates
  # the same CLI11 code (option parsing, the virtual members of its formatter and config classes),
  # the same JSON and checkpoint code and, for the Stack sources, Bullet's; one unit compiles it
  # once. The eleven sources took 51 s of CPU as one unit against 91 s as the three groups and
  # sac.cpp before (docs/performance.md, "Compile time"). The price is in rebuilds: an edit to any
  # source of the command recompiles the whole unit.
  option(APES_UNITY_CLI "Compile the apes command's sources as one translation unit" ON)
  set_target_properties(apes_cli PROPERTIES UNITY_BUILD ${APES_UNITY_CLI} UNITY_BUILD_BATCH_SIZE 0)
  if(NOT APES_UNITY_CLI)
    # Each source then parses CLI11, nlohmann/json and Eigen: parse them once. A precompiled
    # header changes no generated code. (One unity unit would build the header for itself alone.)
    target_precompile_headers(apes_cli PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp> <Eigen/Core>
                              <filesystem> <string> <vector>)
  endif()
  if(TARGET apes_stack)
    # apes_precompiled holds the Stack domain's trainers too (the top-level CMakeLists.txt).
    target_link_libraries(apes_cli PRIVATE apes::stack)
    target_compile_definitions(apes_cli PRIVATE APES_CLI_WITH_STACK=1)
  endif()
  if(apes_cli_render)
    set_property(GLOBAL PROPERTY APES_CLI_RENDER ON)  # tests/cli/extra.cmake
    target_include_directories(apes_cli PRIVATE ${APES_STB_INCLUDE_DIR})
    target_link_libraries(apes_cli PRIVATE ${APES_STB_LIBRARY})
  endif()
  install(TARGETS apes_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
