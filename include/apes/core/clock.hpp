// Wall-clock seconds for progress displays and result files (never for anything a result's
// numbers depend on).
#pragma once

#include <chrono>

namespace apes {

/// Seconds of the steady clock since `t`.
inline double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace apes
