// Layer nn/: parameters, initialisers, Linear, Mlp, Adam, Polyak averaging, gradient clipping,
// parameter (de)serialisation.
#pragma once
#include "apes/nn/activation.hpp"
#include "apes/nn/adam.hpp"
#include "apes/nn/clip.hpp"
#include "apes/nn/init.hpp"
#include "apes/nn/linear.hpp"
#include "apes/nn/mlp.hpp"
#include "apes/nn/parameter.hpp"
#include "apes/nn/polyak.hpp"
#include "apes/nn/serialize.hpp"
