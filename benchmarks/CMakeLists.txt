# Every benchmarks/bench_*.cpp is one Google Benchmark executable of the same name.
find_package(benchmark REQUIRED)
file(GLOB apes_benchmarks CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${apes_benchmarks})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE apes::apes apes_build_flags benchmark::benchmark)
endforeach()
