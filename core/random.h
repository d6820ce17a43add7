#pragma once
// The toolkit's one pseudo-random generator: SplitMix64 (Steele, Lea & Flood 2014, as in
// Vigna's splitmix64.c). Fully specified integer arithmetic, so every platform and standard
// library produces the same stream (std distributions do not). Used for seeds derived from
// names (eval sampling seeds, generator plans), the procedural animals and bootstrap statistics.
#include <cstddef>
#include <cstdint>

namespace paw4d {

// One SplitMix64 output for the state `x`: the finaliser applied to x + golden gamma.
// SplitMix64Hash(s) is the first output of the stream seeded with s.
constexpr uint64_t SplitMix64Hash(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// The top 53 bits of `bits` as a double in [0, 1).
constexpr double UnitIntervalFromBits(uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1p-53; }

class SplitMix64 {
 public:
  explicit constexpr SplitMix64(uint64_t seed) : state_(seed) {}
  constexpr uint64_t Next() {
    const uint64_t out = SplitMix64Hash(state_);
    state_ += 0x9E3779B97F4A7C15ull;
    return out;
  }
  constexpr double Uniform() { return UnitIntervalFromBits(Next()); }  // [0, 1)
  constexpr double Symmetric() { return 2.0 * Uniform() - 1.0; }      // [-1, 1)
  // n > 0; Next() mod n (the bias is below n / 2^64).
  constexpr std::size_t Below(std::size_t n) { return static_cast<std::size_t>(Next() % n); }

 private:
  uint64_t state_;
};

}  // namespace paw4d
