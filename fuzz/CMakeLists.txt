# libFuzzer targets for the loaders (-DAPES_FUZZ=ON, clang only; scripts/fuzz.sh builds and runs
# them). Each target is built with -fsanitize=fuzzer,address,undefined, so a crash, a sanitizer
# report, an escaped exception, a timeout or an out-of-memory is a finding.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "APES_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
set(apes_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g -O1)
foreach(name config checkpoint sweep_spec)
  add_executable(apes_fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(apes_fuzz_${name} PRIVATE apes::apes)
  target_compile_options(apes_fuzz_${name} PRIVATE -Wall -Wextra -Wpedantic ${apes_fuzz_flags})
  target_link_options(apes_fuzz_${name} PRIVATE ${apes_fuzz_flags})
  set_target_properties(apes_fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endforeach()
