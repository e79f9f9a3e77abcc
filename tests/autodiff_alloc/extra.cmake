# GCC 12 on AVX-512 machines warns about its own intrinsics (`__m256d __Y = __Y;` in
# avx512fintrin.h, GCC bug 105593, fixed in GCC 13) whenever Eigen's double-precision gemm is
# inlined; the gradient tests run in double precision.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(apes_test_${layer} PRIVATE -Wno-uninitialized -Wno-maybe-uninitialized)
endif()
