// The one generator all randomness of a run comes from (planner choices and
// the scripted world's random outcomes), seeded by --seed.
#pragma once

#include <cstdint>
#include <random>

namespace marie::runtime {

using Random = std::mt19937_64;

// A uniform index in [0, n); draws nothing when n is 1 (docs/runtime.md, "The on-line planner").
inline std::uint64_t drawIndex(Random& random, std::uint64_t n) {
  if (n <= 1) return 0;
  return std::uniform_int_distribution<std::uint64_t>(0, n - 1)(random);
}

// A uniform real in [0, 1).
inline double drawUnit(Random& random) {
  return std::uniform_real_distribution<double>(0.0, 1.0)(random);
}

}  // namespace marie::runtime
