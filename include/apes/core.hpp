// Layer core/: aliases, errors, random numbers.
#pragma once
#include "apes/core/clock.hpp"
#include "apes/core/error.hpp"
#include "apes/core/file.hpp"
#include "apes/core/hash.hpp"
#include "apes/core/math.hpp"
#include "apes/core/rng.hpp"
#include "apes/core/types.hpp"
#include "apes/core/version.hpp"
