// The autodiff ops compiled once, for float and double, in this project's own build.
//
// APES_AD_FUNCTIONS(KEYWORD, S) lists the ops of this layer (and gemm, behind matmul) for the
// scalar S. Under APES_PRECOMPILED_TRAINERS (the build's one switch for code compiled once: see
// apes/paper/corridor.hpp) every unit sees the list as explicit instantiation declarations for
// float and double, so that a unit which records a graph calls the ops instead of instantiating
// and optimising them again; the build's apes_precompiled library (precompiled/autodiff.cpp) writes
// the definitions from the same list. The ops' code is the same either way. Without the macro (a
// project that includes the headers only) nothing is declared and the ops are instantiated where
// they are used. What it saves per unit: docs/performance.md, "Compile time".
#pragma once

#include "apes/autodiff/activations.hpp"
#include "apes/autodiff/elementwise.hpp"
#include "apes/autodiff/gemm.hpp"
#include "apes/autodiff/linear.hpp"
#include "apes/autodiff/reduce.hpp"
#include "apes/autodiff/shape.hpp"
#include "apes/autodiff/softmax.hpp"

#define APES_AD_FUNCTIONS(KEYWORD, S)                                                         \
  KEYWORD void gemm<S, Matrix<S>, Matrix<S>>(Matrix<S>&, const Matrix<S>&, Trans,            \
                                             const Matrix<S>&, Trans, S, bool,                \
                                             GemmWorkspace<S>&);                              \
  KEYWORD Var<S> matmul<S>(Var<S>, Var<S>, Trans, Trans);                                     \
  KEYWORD Var<S> matmul<S>(Var<S>, Var<S>);                                                   \
  KEYWORD Var<S> affine<S>(Var<S>, Var<S>, Var<S>);                                           \
  KEYWORD Var<S> affine_relu<S>(Var<S>, Var<S>, Var<S>);                                      \
  KEYWORD Var<S> operator+<S>(Var<S>, Var<S>);                                                \
  KEYWORD Var<S> operator-<S>(Var<S>, Var<S>);                                                \
  KEYWORD Var<S> operator*<S>(Var<S>, Var<S>);                                                \
  KEYWORD Var<S> operator/<S>(Var<S>, Var<S>);                                                \
  KEYWORD Var<S> operator+<S>(Var<S>, S);                                                     \
  KEYWORD Var<S> operator+<S>(S, Var<S>);                                                     \
  KEYWORD Var<S> operator-<S>(Var<S>, S);                                                     \
  KEYWORD Var<S> operator-<S>(S, Var<S>);                                                     \
  KEYWORD Var<S> operator*<S>(Var<S>, S);                                                     \
  KEYWORD Var<S> operator*<S>(S, Var<S>);                                                     \
  KEYWORD Var<S> operator/<S>(Var<S>, S);                                                     \
  KEYWORD Var<S> operator/<S>(S, Var<S>);                                                     \
  KEYWORD Var<S> operator-<S>(Var<S>);                                                        \
  KEYWORD Var<S> exp<S>(Var<S>);                                                              \
  KEYWORD Var<S> log<S>(Var<S>);                                                              \
  KEYWORD Var<S> square<S>(Var<S>);                                                           \
  KEYWORD Var<S> sqrt<S>(Var<S>);                                                             \
  KEYWORD Var<S> minimum<S>(Var<S>, Var<S>);                                                  \
  KEYWORD Var<S> maximum<S>(Var<S>, Var<S>);                                                  \
  KEYWORD Var<S> relu<S>(Var<S>);                                                             \
  KEYWORD Var<S> tanh<S>(Var<S>);                                                             \
  KEYWORD Var<S> sigmoid<S>(Var<S>);                                                          \
  KEYWORD Var<S> softplus<S>(Var<S>);                                                         \
  KEYWORD Var<S> clamp<S>(Var<S>, S, S);                                                      \
  KEYWORD Var<S> sum<S>(Var<S>);                                                              \
  KEYWORD Var<S> mean<S>(Var<S>);                                                             \
  KEYWORD Var<S> row_sum<S>(Var<S>);                                                          \
  KEYWORD Var<S> row_mean<S>(Var<S>);                                                         \
  KEYWORD Var<S> col_sum<S>(Var<S>);                                                          \
  KEYWORD Var<S> col_mean<S>(Var<S>);                                                         \
  KEYWORD Var<S> masked_mean<S>(Var<S>, const Matrix<S>&);                                    \
  KEYWORD Var<S> concat_cols<S>(std::initializer_list<Var<S>>);                               \
  KEYWORD Var<S> concat_cols<S>(std::span<const Var<S>>);                                     \
  KEYWORD Var<S> detail::concat_cols_impl<S>(std::span<const Var<S>>);                        \
  KEYWORD Var<S> slice_cols<S>(Var<S>, Index, Index);                                         \
  KEYWORD Var<S> gather_rows<S>(Var<S>, std::span<const Index>);                              \
  KEYWORD Var<S> select<S>(const Matrix<S>&, Var<S>, Var<S>);                                 \
  KEYWORD Var<S> softmax_rows<S>(Var<S>);                                                     \
  KEYWORD Var<S> log_softmax_rows<S>(Var<S>);                                                 \
  KEYWORD Var<S> logsumexp_rows<S>(Var<S>);                                                   \
  KEYWORD Var<S> detach<S>(Var<S>);

#ifdef APES_PRECOMPILED_TRAINERS
namespace apes::ad {
APES_AD_FUNCTIONS(extern template, float)
APES_AD_FUNCTIONS(extern template, double)
}  // namespace apes::ad
#endif
