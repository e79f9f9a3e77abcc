// Adam's update of float arrays in explicit operations (adam.hpp), written once for both
// instruction sets: adam.hpp includes this file twice, in namespace detail::adam_avx2 (8 lanes)
// and, between APES_AVX512_BEGIN and APES_AVX512_END, in detail::adam_avx512 (16 lanes). Each
// namespace first names its `Lanes`: the product kernel's (autodiff/gemm_kernel.hpp: Lanes8 and
// avx512::Lanes). No include guard: the second inclusion is the point.

/// Updates the first n - n % Lanes::width scalars; returns how many. Every scalar takes the
/// operations of adam_scalar (adam.hpp) in the same order, so the width never changes a bit.
inline Index update(float* w, const float* g, float* m, float* v, Index n, const AdamScalars& s,
                    bool coupled, bool decoupled) {
  using T = typename Lanes::T;
  const T b1 = Lanes::set1(s.b1), c1 = Lanes::set1(s.c1), b2 = Lanes::set1(s.b2),
          c2 = Lanes::set1(s.c2), step = Lanes::set1(s.step_size),
          inv = Lanes::set1(s.inv_sqrt_bc2), eps = Lanes::set1(s.eps), wd = Lanes::set1(s.wd),
          decay = Lanes::set1(s.decay);
  const Index end = n - n % Lanes::width;
  for (Index i = 0; i < end; i += Lanes::width) {
    T wi = Lanes::load(w + i), gi = Lanes::load(g + i);
    if (decoupled) wi = Lanes::mul(wi, decay);
    if (coupled) gi = Lanes::fma(wd, wi, gi);
    const T mi = Lanes::fma(c1, gi, Lanes::mul(b1, Lanes::load(m + i)));
    const T vi = Lanes::fma(c2, Lanes::mul(gi, gi), Lanes::mul(b2, Lanes::load(v + i)));
    const T den = Lanes::fma(Lanes::sqrt(vi), inv, eps);
    Lanes::store(m + i, mi);
    Lanes::store(v + i, vi);
    Lanes::store(w + i, Lanes::sub(wi, Lanes::div(Lanes::mul(step, mi), den)));
  }
  return end;
}
