// Scalar and matrix aliases used across apes.
//
// Matrices are row-major: a batch is a matrix whose rows are samples and whose columns are
// features, so one sample (or one time step of one episode) is contiguous in memory.
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace apes {

using Index = Eigen::Index;

/// The scalar used for training unless a template says otherwise (gradient tests use double).
using Real = float;

template <class S>
using Matrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class S>
using RowVector = Eigen::Matrix<S, 1, Eigen::Dynamic, Eigen::RowMajor>;
template <class S>
using Vector = Eigen::Matrix<S, Eigen::Dynamic, 1>;

using MatrixR = Matrix<Real>;
using RowVectorR = RowVector<Real>;
using VectorR = Vector<Real>;

}  // namespace apes
