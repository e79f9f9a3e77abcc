// apes::ad::Tape: a reverse-mode tape of matrix-valued nodes with an arena reused across steps.
//
// Every op appends one Node holding its forward value, its adjoint, the indices of its operands,
// a few parameter slots and a plain function pointer to its backward step (no std::function, so
// recording allocates nothing). `backward(loss)` seeds d loss / d loss = 1 and walks the tape
// once in reverse; each backward step adds into its operands' adjoints.
//
// Memory: `clear()` forgets the graph but keeps every node and its matrices. Recording the same
// graph again reuses node k's matrices for the new node k (an Eigen matrix reallocates only when
// its size changes), so from the second iteration on a training step allocates nothing. Matrix
// products use the tape's persistent GemmWorkspace (see gemm.hpp) for the same reason. A graph
// whose node shapes change between iterations (another batch size) reallocates those nodes.
//
// Parameters live outside the tape: `leaf(value, grad)` references `value` (no copy) and the
// backward pass ADDS into `grad`, so gradients accumulate over backward calls until the owner
// zeroes them.
//
// Writing an op (see elementwise.hpp for examples): `push` a node with its backward function and
// operands, write the node's `value`, return `tape.var(node)`. The backward function reads
// `node.grad()` and calls `accumulate(operand_node, expression)` for every operand with
// `needs_grad`; the first contribution of a backward pass assigns (no zero fill), later ones
// add. Nodes whose operands need no gradient (constants only) are skipped by backward.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "apes/autodiff/gemm.hpp"
#include "apes/autodiff/var.hpp"
#include "apes/core/error.hpp"
#include "apes/core/types.hpp"

namespace apes::ad {

template <class S>
struct Node;

/// A node's backward step: reads node.grad(), adds into its operands' adjoints.
template <class S>
using BackwardFn = void (*)(Tape<S>&, Node<S>&);

template <class S>
struct Node {
  Matrix<S> value;                       // forward value (unused when ext_value is set)
  Matrix<S> adjoint;                     // d loss / d value (unused when ext_grad is set)
  const Matrix<S>* ext_value = nullptr;  // leaf / view: the value lives elsewhere
  Matrix<S>* ext_grad = nullptr;         // leaf: the gradient accumulates into this matrix
  BackwardFn<S> backward = nullptr;      // nullptr for constants and leaves
  std::array<Index, 2> in{-1, -1};       // operand node indices
  Index aux_begin = 0, aux_count = 0;    // further operands / indices in the tape's index pool
  std::array<S, 2> s{};                  // scalar parameters (e.g. clamp bounds)
  std::array<Index, 3> k{};              // integer parameters (e.g. slice start)
  Index index = 0;                       // position on the tape
  bool needs_grad = false;               // some leaf upstream wants a gradient
  bool live = false;                     // adjoint holds a contribution in this backward pass

  const Matrix<S>& val() const { return ext_value ? *ext_value : value; }
  Matrix<S>& grad() { return ext_grad ? *ext_grad : adjoint; }
  const Matrix<S>& grad() const { return ext_grad ? *ext_grad : adjoint; }
  Index rows() const { return val().rows(); }
  Index cols() const { return val().cols(); }
};

namespace detail {

inline std::string shape_str(Index r, Index c) {
  return std::to_string(r) + "x" + std::to_string(c);
}
template <class S>
std::string shape_str(const Matrix<S>& m) {
  return shape_str(m.rows(), m.cols());
}

/// Throws apes::Error naming the op (place "apes::ad::<op>").
[[noreturn]] inline void fail(const std::string& op, const std::string& what) {
  throw Error(op + ": " + what, "apes::ad::" + op);
}

}  // namespace detail

template <class S>
class Tape {
 public:
  using Scalar = S;

  Tape() = default;
  Tape(const Tape&) = delete;
  Tape& operator=(const Tape&) = delete;
  /// Moving keeps node storage (Vars of the moved-from tape must be re-obtained).
  Tape(Tape&&) noexcept = default;
  Tape& operator=(Tape&&) noexcept = default;

  // --- recording inputs ---------------------------------------------------------------------

  /// A constant copied into the arena; no gradient leaves it.
  Var<S> constant(const Matrix<S>& m) {
    Node<S>& n = push_node(nullptr);
    n.value = m;
    return var(n);
  }
  template <class Expr>
  Var<S> constant(const Eigen::MatrixBase<Expr>& e) {
    Node<S>& n = push_node(nullptr);
    n.value = e;
    return var(n);
  }
  /// A parameter living outside the tape: `value` is referenced, not copied (it must outlive
  /// the backward call), and backward ADDS d loss / d value into `grad`. An empty `grad` is
  /// resized to value's shape and zeroed; otherwise shapes must match.
  Var<S> leaf(const Matrix<S>& value, Matrix<S>& grad) {
    if (grad.size() == 0 && value.size() != 0) grad.setZero(value.rows(), value.cols());
    if (grad.rows() != value.rows() || grad.cols() != value.cols())
      detail::fail("leaf", "the gradient is " + detail::shape_str(grad) + " but the value is " +
                               detail::shape_str(value));
    Node<S>& n = push_node(nullptr);
    n.ext_value = &value;
    n.ext_grad = &grad;
    n.needs_grad = true;
    return var(n);
  }

  // --- running ------------------------------------------------------------------------------

  /// Seeds d loss / d loss = 1 (loss must be 1x1) and walks the tape once in reverse.
  void backward(Var<S> loss) {
    if (!loss.valid() || &loss.tape() != this)
      detail::fail("backward", "the loss does not belong to this tape");
    own(loss, "backward");
    Node<S>& l = node(loss.index());
    if (l.rows() != 1 || l.cols() != 1)
      detail::fail("backward", "the loss must be 1x1 but is " + detail::shape_str(l.val()));
    const Index last = loss.index();
    for (Index i = 0; i <= last; ++i) {
      Node<S>& n = node(i);
      n.live = n.ext_grad != nullptr;
    }
    if (l.ext_grad) {
      (*l.ext_grad)(0, 0) += S(1);
    } else {
      l.adjoint.resize(1, 1);
      l.adjoint(0, 0) = S(1);
      l.live = true;
    }
    for (Index i = last; i >= 0; --i) {
      Node<S>& n = node(i);
      if (n.backward && n.live && n.needs_grad) n.backward(*this, n);
    }
  }

  /// Forgets the graph; keeps every node's matrices, the index pool and the gemm workspace.
  void clear() {
    size_ = 0;
    ++epoch_;
    aux_.clear();
  }
  /// Number of nodes recorded since the last clear().
  std::size_t size() const { return std::size_t(size_); }
  /// Number of nodes whose storage the arena holds (the largest graph recorded so far).
  std::size_t capacity() const { return chunks_.size() * kChunk; }

  // --- for Var and for op authors -----------------------------------------------------------

  Node<S>& node(Index i) { return chunks_[std::size_t(i >> kChunkBits)][std::size_t(i & kMask)]; }
  const Node<S>& node(Index i) const {
    return chunks_[std::size_t(i >> kChunkBits)][std::size_t(i & kMask)];
  }
  Var<S> var(const Node<S>& n) { return Var<S>(this, n.index, epoch_); }

  const Matrix<S>& value_of(Index i) const { return node(i).val(); }
  /// The adjoint of node i; a node no gradient reached reads as zeros.
  const Matrix<S>& grad_of(Index i) {
    Node<S>& n = node(i);
    if (!n.ext_grad && !n.live) n.adjoint.setZero(n.rows(), n.cols());
    return n.grad();
  }

  /// Appends a node with operands `inputs` (at most two; see push_many for more).
  Node<S>& push(BackwardFn<S> fn, std::initializer_list<Var<S>> inputs, const char* op) {
    for (const Var<S>& v : inputs) own(v, op);
    Node<S>& n = push_node(fn);
    int slot = 0;
    for (const Var<S>& v : inputs) {
      n.in[std::size_t(slot++)] = v.index();
      n.needs_grad = n.needs_grad || node(v.index()).needs_grad;
    }
    return n;
  }
  /// Appends a node whose operands are stored in the index pool (aux_begin, aux_count).
  Node<S>& push_many(BackwardFn<S> fn, std::span<const Var<S>> inputs, const char* op) {
    for (const Var<S>& v : inputs) own(v, op);
    Node<S>& n = push_node(fn);
    n.aux_begin = Index(aux_.size());
    n.aux_count = Index(inputs.size());
    for (const Var<S>& v : inputs) {
      aux_.push_back(v.index());
      n.needs_grad = n.needs_grad || node(v.index()).needs_grad;
    }
    return n;
  }
  /// Appends a view node whose value is another matrix (e.g. detach): no copy, no gradient.
  Node<S>& push_view(const Matrix<S>& value) {
    Node<S>& n = push_node(nullptr);
    n.ext_value = &value;
    return n;
  }
  /// Stores integers for a node's backward step (e.g. gather indices); returns the pool offset.
  Index store_indices(std::span<const Index> idx) {
    const Index at = Index(aux_.size());
    aux_.insert(aux_.end(), idx.begin(), idx.end());
    return at;
  }
  Index aux(Index i) const { return aux_[std::size_t(i)]; }
  const Index* aux_data(Index i) const { return aux_.data() + i; }

  GemmWorkspace<S>& gemm_workspace() { return gemm_; }

  /// Throws unless v is a Var of this tape.
  void own(const Var<S>& v, const char* op) const {
    if (!v.valid()) detail::fail(op, "an operand is an empty Var");
    if (&v.tape() != this) detail::fail(op, "operands belong to different tapes");
    if (v.epoch() != epoch_ || v.index() >= size_)
      detail::fail(op, "an operand was recorded before the tape was cleared");
  }

 private:
  static constexpr int kChunkBits = 8;
  static constexpr std::size_t kChunk = std::size_t(1) << kChunkBits;
  static constexpr Index kMask = Index(kChunk) - 1;

  Node<S>& push_node(BackwardFn<S> fn) {
    if (std::size_t(size_) == capacity()) chunks_.push_back(std::make_unique<Node<S>[]>(kChunk));
    Node<S>& n = node(size_);
    n.ext_value = nullptr;
    n.ext_grad = nullptr;
    n.backward = fn;
    n.in = {-1, -1};
    n.aux_begin = n.aux_count = 0;
    n.s = {};
    n.k = {};
    n.index = size_;
    n.needs_grad = false;
    n.live = false;
    ++size_;
    return n;
  }

  std::vector<std::unique_ptr<Node<S>[]>> chunks_;  // stable node addresses
  std::vector<Index> aux_;                          // operand lists and index parameters
  Index size_ = 0;
  std::uint64_t epoch_ = 0;  // clear() count, to reject stale Vars
  GemmWorkspace<S> gemm_;
};

namespace detail {
/// The tape of an operand, checking that the Var is not empty.
template <class S>
Tape<S>& tape_of(const Var<S>& v, const char* op) {
  if (!v.valid()) fail(op, "an operand is an empty Var");
  Tape<S>& t = v.tape();
  t.own(v, op);
  return t;
}
}  // namespace detail

// --- helpers for backward steps -------------------------------------------------------------

/// x.grad (+)= e: assigns on the first contribution of a backward pass, adds afterwards.
template <class S, class E>
void accumulate(Node<S>& x, const Eigen::ArrayBase<E>& e) {
  Matrix<S>& g = x.grad();
  if (x.live) {
    g.array() += e;
  } else {
    g.resize(e.rows(), e.cols());
    g.array() = e;
    x.live = true;
  }
}
template <class S, class E>
void accumulate(Node<S>& x, const Eigen::MatrixBase<E>& e) {
  accumulate(x, e.array());
}
/// x.grad ready for scattered `+=` updates: zero-filled on its first contribution.
template <class S>
Matrix<S>& grad_for_update(Node<S>& x) {
  if (!x.live) {
    x.adjoint.setZero(x.rows(), x.cols());
    x.live = true;
  }
  return x.grad();
}

/// Stops gradients: the result has a's value (not copied) and no gradient flows into a.
template <class S>
Var<S> detach(Var<S> a) {
  Tape<S>& t = detail::tape_of(a, "detach");
  return t.var(t.push_view(a.value()));
}

}  // namespace apes::ad
