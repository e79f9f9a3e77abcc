# A downstream project: it knows apes only through find_package.
cmake_minimum_required(VERSION 3.25)
project(apes_consumer LANGUAGES CXX)
find_package(apes 0.1 CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE apes::apes)
# apes::stack exists when apes was installed with the Stack domain (apesConfig sets APES_WITH_STACK).
if(APES_WITH_STACK)
  add_executable(consumer_stack stack_main.cpp)
  target_link_libraries(consumer_stack PRIVATE apes::stack)
endif()
# The example of both stages on an environment of the user's own (examples/own_env_both_stages.cpp,
# examples/reach.hpp), built from the installed package alone (run.cmake turns it on for the bare
# checkout's install).
option(CONSUMER_OWN_ENV "Build examples/own_env_both_stages.cpp against the package" OFF)
if(CONSUMER_OWN_ENV)
  add_executable(own_env_both_stages ${CMAKE_CURRENT_SOURCE_DIR}/../../examples/own_env_both_stages.cpp)
  target_include_directories(own_env_both_stages PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../examples)
  target_link_libraries(own_env_both_stages PRIVATE apes::apes)
endif()
