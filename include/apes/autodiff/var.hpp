// apes::ad::Var: a cheap handle to one node of a Tape (a tape pointer and a node index).
//
// A Var is valid until its tape is cleared or destroyed. Copying a Var copies the handle, not
// the matrix.
#pragma once

#include <cstdint>

#include "apes/core/types.hpp"

namespace apes::ad {

template <class S>
class Tape;

template <class S>
class Var {
 public:
  using Scalar = S;

  /// An empty handle (belongs to no tape); only assignment and `valid()` may be used on it.
  Var() = default;
  Var(Tape<S>* tape, Index index, std::uint64_t epoch)
      : tape_(tape), index_(index), epoch_(epoch) {}

  /// The forward value.
  const Matrix<S>& value() const { return tape_->value_of(index_); }
  /// The adjoint d loss / d this after `Tape::backward` (zeros if no gradient reached it).
  /// For a leaf it is the parameter's own gradient matrix, accumulated over backward calls.
  const Matrix<S>& grad() const { return tape_->grad_of(index_); }
  Index rows() const { return value().rows(); }
  Index cols() const { return value().cols(); }
  Tape<S>& tape() const { return *tape_; }

  /// The node's position on its tape (recording order).
  Index index() const { return index_; }
  bool valid() const { return tape_ != nullptr; }
  /// The tape's clear() count when this Var was recorded (stale Vars are rejected by ops).
  std::uint64_t epoch() const { return epoch_; }

 private:
  Tape<S>* tape_ = nullptr;
  Index index_ = -1;
  std::uint64_t epoch_ = 0;
};

}  // namespace apes::ad

#include "apes/autodiff/tape.hpp"
