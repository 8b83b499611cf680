// Stateless, platform-independent hashing to uniform numbers (internal): for effects that must
// not draw from a random stream (a static property of a place, or a choice that may not shift
// the stream the rest of the world is drawn from).
#pragma once

#include <cmath>
#include <cstdint>

namespace fusemap::sim::detail {

inline uint64_t SplitMix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

/// Uniform in [0, 1) from three integers.
inline double HashUnit(uint64_t a, uint64_t b, uint64_t c) {
  const uint64_t h = SplitMix(SplitMix(SplitMix(a) ^ b) ^ c);
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

/// Uniform in [0, 1) from a place (quantized to 1 cm) and a salt.
inline double HashPlace(double x, double y, uint64_t salt) {
  return HashUnit(static_cast<uint64_t>(std::llround(x * 100.0)),
                  static_cast<uint64_t>(std::llround(y * 100.0)), salt);
}

}  // namespace fusemap::sim::detail
