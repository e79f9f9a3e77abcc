// A downstream program using apes through an installed package.
#include <apes/apes.hpp>
#include <cstdio>

int main() {
  apes::Rng rng(1);
  apes::MatrixR m = apes::MatrixR::Constant(2, 3, static_cast<apes::Real>(rng.uniform()));
  std::printf("consumer: apes %s, a %ldx%ld matrix, sum %.3f\n", APES_VERSION_STRING,
              static_cast<long>(m.rows()), static_cast<long>(m.cols()),
              static_cast<double>(m.sum()));
  return m.rows() == 2 ? 0 : 1;
}
