// apes: the umbrella header. It includes every layer in dependency order; a header includes
// only headers of its own layer or of layers listed above it (see docs/architecture.md).
#pragma once

#include "apes/core.hpp"  // aliases, Error, Rng
