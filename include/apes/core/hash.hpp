// 64-bit FNV-1a: the checksum of parameter files and checkpoint manifests.
#pragma once

#include <cstdint>
#include <span>

namespace apes {

inline constexpr std::uint64_t kFnv1a64Offset = 0xcbf29ce484222325ULL;

/// The checksum of `bytes`; pass a previous result as `h` to continue it over more bytes.
inline std::uint64_t fnv1a64(std::span<const std::uint8_t> bytes,
                             std::uint64_t h = kFnv1a64Offset) {
  for (std::uint8_t b : bytes) {
    h ^= b;
    h *= 0x100000001b3ULL;
  }
  return h;
}

}  // namespace apes
