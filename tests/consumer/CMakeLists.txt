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
