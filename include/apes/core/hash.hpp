// 64-bit FNV-1a: the checksum of parameter files and checkpoint manifests.
#pragma once

#include <cstdint>
#include <span>

namespace apes {

inline std::uint64_t fnv1a64(std::span<const std::uint8_t> bytes) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (std::uint8_t b : bytes) {
    h ^= b;
    h *= 0x100000001b3ULL;
  }
  return h;
}

}  // namespace apes
