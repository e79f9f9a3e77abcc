// Stopping training on a numerical fault: check_finite throws an apes::Error naming the module,
// the losses and the step when a loss or a gradient norm is not finite. Every trainer and every
// objective that steps an optimiser calls it before the step, so a fault never reaches the
// parameters or a checkpoint.
#pragma once

#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>

#include "apes/core/error.hpp"

namespace apes::algo {

/// Throws apes::Error unless every value is finite: "numerical fault in <module>: <name> = <value>,
/// ... at <step>; training stopped". `values` are the module's losses and its gradient norm.
inline void check_finite(std::string_view module,
                         std::initializer_list<std::pair<std::string_view, double>> values,
                         std::string_view step) {
  bool ok = true;
  for (const auto& v : values) ok = ok && std::isfinite(v.second);
  if (ok) return;
  std::string what = "numerical fault in ";
  what.append(module).append(": ");
  bool first = true;
  for (const auto& [name, value] : values) {
    if (!first) what.append(", ");
    first = false;
    char text[32];
    std::snprintf(text, sizeof text, "%.6g", value);  // nan, inf, -inf for the faults
    what.append(name).append(" = ").append(text);
  }
  what.append(" at ").append(step).append("; training stopped");
  throw Error(what, module);
}

}  // namespace apes::algo
