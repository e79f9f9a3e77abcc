// A downstream program using apes through an installed package.
#include <apes/apes.hpp>
#include <cstdio>

int main() {
  apes::Rng rng(1);
  apes::MatrixR m = apes::MatrixR::Constant(2, 3, static_cast<apes::Real>(rng.uniform()));
  // -march=x86-64-v3 comes from the package (APES_ISA_FLAGS); tests/consumer/run.cmake checks it.
#if defined(__AVX2__) && defined(__FMA__)
  const char* v3 = "yes";
#else
  const char* v3 = "no";
#endif
  std::printf("consumer: apes %s, a %ldx%ld matrix, sum %.3f, AVX2 and FMA: %s\n",
              APES_VERSION_STRING, static_cast<long>(m.rows()), static_cast<long>(m.cols()),
              static_cast<double>(m.sum()), v3);
  return m.rows() == 2 ? 0 : 1;
}
