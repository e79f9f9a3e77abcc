# Every benchmarks/bench_*.cpp is one Google Benchmark executable of the same name.
# bench_stack.cpp (the Bullet Stack domain) also links apes::stack, and is left out without it.
find_package(benchmark REQUIRED)
file(GLOB apes_benchmarks CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${apes_benchmarks})
  get_filename_component(name ${src} NAME_WE)
  if(name STREQUAL "bench_stack" AND NOT TARGET apes_stack)
    continue()
  endif()
  add_executable(${name} ${src})
  # apes_precompiled: the autodiff ops compiled once (apes/autodiff/precompiled.hpp), the same code.
  target_link_libraries(${name} PRIVATE apes_precompiled benchmark::benchmark)
  if(name STREQUAL "bench_stack")
    target_link_libraries(${name} PRIVATE apes::stack)
  endif()
endforeach()

# benchmarks/libtorch/: the attention prior's step in libtorch, next to bench_attention_prior
# (scripts/bench_vs_libtorch.sh). Off by default; neither the default build nor CI needs libtorch.
option(APES_BENCH_LIBTORCH "Build benchmarks/libtorch/ (needs libtorch-dev)" OFF)
if(APES_BENCH_LIBTORCH)
  add_subdirectory(libtorch)
endif()
