// The register tile of apes's product kernel (gemm_kernel.hpp), written once for both instruction
// sets: gemm_kernel.hpp includes this file twice, in namespace detail::avx2 (8 lanes) and in
// namespace detail::avx512 with AVX-512F enabled for everything defined there (16 lanes, the last
// packet of a block masked). Each namespace first defines `Lanes`: the vector type T, its width,
// the tile's rows, a Mask for the last packet (AVX2: none, every packet is whole), and zero, load,
// load_last, set1, fma, store, store_last. No include guard: the second inclusion is the point.

/// R rows of C by V packets of Lanes::width columns, over kn of the depth, in plain order: a
/// points at A(i0, k0), b at B(k0, j0), c at C(i0, j0); the last packet holds the columns `last`
/// selects.
template <int R, int V>
void nn_tile(Index kn, const float* a, AStride sa, const float* b, Index ldb, float* c, Index ldc,
             float alpha, typename Lanes::Mask last, bool load_c) {
  using T = typename Lanes::T;
  constexpr Index W = Lanes::width;
  T acc[R][V];
  APES_UNROLL
  for (int r = 0; r < R; ++r)
    APES_UNROLL
    for (int v = 0; v < V; ++v) acc[r][v] = Lanes::zero();
  for (Index k = 0; k < kn; ++k) {
    T w[V];
    APES_UNROLL
    for (int v = 0; v + 1 < V; ++v) w[v] = Lanes::load(b + k * ldb + W * v);
    w[V - 1] = Lanes::load_last(last, b + k * ldb + W * (V - 1));
    APES_UNROLL
    for (int r = 0; r < R; ++r) {
      const T x = Lanes::set1(a[r * sa.row + k * sa.depth]);
      APES_UNROLL
      for (int v = 0; v < V; ++v) acc[r][v] = Lanes::fma(w[v], x, acc[r][v]);
    }
  }
  const T al = Lanes::set1(alpha);
  APES_UNROLL
  for (int r = 0; r < R; ++r) {
    APES_UNROLL
    for (int v = 0; v + 1 < V; ++v) {
      float* p = c + r * ldc + W * v;
      Lanes::store(p, Lanes::fma(acc[r][v], al, load_c ? Lanes::load(p) : Lanes::zero()));
    }
    float* p = c + r * ldc + W * (V - 1);
    Lanes::store_last(
        last, p,
        Lanes::fma(acc[r][V - 1], al, load_c ? Lanes::load_last(last, p) : Lanes::zero()));
  }
}

/// `rows` (1 .. Lanes::rows) rows of C by V packets: the tile of that height.
template <int V, int R = 1>
void nn_rows(int rows, Index kn, const float* a, AStride sa, const float* b, Index ldb, float* c,
             Index ldc, float alpha, typename Lanes::Mask last, bool load_c) {
  if constexpr (R < Lanes::rows) {
    if (rows == R) return nn_tile<R, V>(kn, a, sa, b, ldb, c, ldc, alpha, last, load_c);
    return nn_rows<V, R + 1>(rows, kn, a, sa, b, ldb, c, ldc, alpha, last, load_c);
  } else {
    nn_tile<R, V>(kn, a, sa, b, ldb, c, ldc, alpha, last, load_c);
  }
}
