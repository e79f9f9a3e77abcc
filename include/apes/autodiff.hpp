// Layer autodiff/: a reverse-mode tape of Eigen-matrix nodes (tape.hpp, var.hpp), its ops by
// family (linear, elementwise, activations, softmax, reduce, shape), the allocation-free matrix
// product behind matmul (gemm.hpp), a finite-difference gradient checker (gradcheck.hpp) and
// the list of ops this project's build compiles once (precompiled.hpp).
#pragma once
#include "apes/autodiff/activations.hpp"
#include "apes/autodiff/elementwise.hpp"
#include "apes/autodiff/gemm.hpp"
#include "apes/autodiff/gradcheck.hpp"
#include "apes/autodiff/linear.hpp"
#include "apes/autodiff/reduce.hpp"
#include "apes/autodiff/shape.hpp"
#include "apes/autodiff/softmax.hpp"
#include "apes/autodiff/tape.hpp"
#include "apes/autodiff/var.hpp"
// Last: in this project's build, the ops above are declared as compiled once.
#include "apes/autodiff/precompiled.hpp"
