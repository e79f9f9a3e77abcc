// Layer dist/: Categorical<K>, the tanh-squashed Gaussian Tanh, the mixture log-density.
#pragma once
#include "apes/dist/categorical.hpp"
#include "apes/dist/mixture.hpp"
#include "apes/dist/tanh_gaussian.hpp"
