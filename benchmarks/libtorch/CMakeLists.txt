# The libtorch twin of bench_attention_prior (issue 8, section 2), built only with
# -DAPES_BENCH_LIBTORCH=ON and Debian's libtorch-dev (scripts/install-deps.sh --libtorch).
# scripts/bench_vs_libtorch.sh builds and runs both and prints apes / libtorch per case.
find_package(Torch QUIET)
if(NOT Torch_FOUND)
  message(WARNING "APES_BENCH_LIBTORCH is ON but Torch was not found (scripts/install-deps.sh "
                  "--libtorch installs libtorch-dev): bench_attention_prior_libtorch is not built")
  return()
endif()
add_executable(bench_attention_prior_libtorch bench_attention_prior_libtorch.cpp)
# attention_prior.hpp (the shared workload) sits one folder up.
target_include_directories(bench_attention_prior_libtorch PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(bench_attention_prior_libtorch
  PRIVATE apes::apes apes_build_flags benchmark::benchmark ${TORCH_LIBRARIES})
