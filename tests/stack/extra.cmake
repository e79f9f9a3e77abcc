# The Stack domain needs Bullet (apes::stack).
target_link_libraries(${apes_test_target} PRIVATE apes::stack)
# A measuring tool (not a test): the expert's success rate and env steps/s, e.g.
#   build/bin/apes_stack_measure 50 0.1 all
add_executable(apes_stack_measure ${CMAKE_CURRENT_LIST_DIR}/stack_measure.cpp)
target_link_libraries(apes_stack_measure PRIVATE apes::stack apes_build_flags)
