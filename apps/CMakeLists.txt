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
  target_link_libraries(apes_cli PRIVATE apes::apes apes_trainers apes_build_flags CLI11::CLI11 nlohmann_json::nlohmann_json)
  # Every source of the command parses CLI11, nlohmann/json and Eigen: parse them once. A
  # precompiled header changes no generated code.
  target_precompile_headers(apes_cli PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp> <Eigen/Core>
                            <filesystem> <string> <vector>)
  if(TARGET apes_stack)
    # The Stack domain's eleven trainers, compiled once beside the rest of the command
    # (trainers/stack.hpp); every unit that links it, stack.cpp itself included, sees them as
    # declarations, and stack.cpp then writes the definitions.
    add_library(apes_stack_trainers STATIC ${CMAKE_CURRENT_SOURCE_DIR}/trainers/stack.cpp)
    target_link_libraries(apes_stack_trainers PUBLIC apes::stack apes_trainers apes_build_flags)
    target_compile_definitions(apes_stack_trainers PUBLIC APES_PRECOMPILED_STACK_TRAINERS=1)
    target_link_libraries(apes_cli PRIVATE apes::stack apes_stack_trainers)
    target_compile_definitions(apes_cli PRIVATE APES_CLI_WITH_STACK=1)
  endif()
  if(apes_cli_render)
    set_property(GLOBAL PROPERTY APES_CLI_RENDER ON)  # tests/cli/extra.cmake
    target_include_directories(apes_cli PRIVATE ${APES_STB_INCLUDE_DIR})
    target_link_libraries(apes_cli PRIVATE ${APES_STB_LIBRARY})
  endif()
  # Unity groups (APES_UNITY_CLI): sources that share the same CLI11, JSON and checkpoint code are
  # compiled as one translation unit per group, so that code is generated once per group instead
  # of once per file; sac.cpp stays alone (docs/performance.md, "Compile time").
  option(APES_UNITY_CLI "Compile the apes command's sources in three unity groups" ON)
  set_target_properties(apes_cli PROPERTIES UNITY_BUILD ${APES_UNITY_CLI} UNITY_BUILD_MODE GROUP)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/apes/main.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/apes/run.cpp ${CMAKE_CURRENT_SOURCE_DIR}/apes/expert.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/apes/sweep.cpp PROPERTIES UNITY_GROUP glue)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/apes/transfer.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/apes/bc.cpp PROPERTIES UNITY_GROUP corridor)
  set_source_files_properties(${apes_cli_stack_sources} ${apes_cli_render_sources}
    PROPERTIES UNITY_GROUP stack)
  install(TARGETS apes_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
