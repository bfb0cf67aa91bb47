// Reproducible randomness: one seed per run, one stream per particle, so a particle's
// random numbers do not depend on which thread updates it. The generators are written
// here because standard-library distributions differ between implementations.
#pragma once

#include <cstdint>

namespace agplan::detail {

inline std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Seed of particle p's stream; never 0 (xorshift's fixed point).
inline std::uint32_t particle_stream(std::uint64_t seed, std::uint64_t p) {
  std::uint64_t s = seed ^ (0xD1B54A32D192ED03ull * (p + 1));
  std::uint32_t v = std::uint32_t(splitmix64(s) >> 32);
  return v ? v : 0x6A09E667u;
}

// xorshift32: cheap enough to run per lane inside the vectorised swarm update.
inline std::uint32_t xorshift32(std::uint32_t& s) {
  s ^= s << 13;
  s ^= s >> 17;
  s ^= s << 5;
  return s;
}

// Uniform in [0, 1) from the top 24 bits (exact in float).
inline float unit_float(std::uint32_t v) { return float(v >> 8) * (1.0f / 16777216.0f); }

}  // namespace agplan::detail
