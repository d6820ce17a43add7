// SplitMix64 against the published stream (Vigna's splitmix64.c, seed 0) and its helpers.
#include <gtest/gtest.h>

#include <set>

#include "core/random.h"

namespace paw4d {
namespace {

TEST(SplitMix64, ReproducesTheReferenceStream) {
  SplitMix64 rng(0);
  EXPECT_EQ(rng.Next(), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(rng.Next(), 0x6E789E6AA1B965F4ull);
  EXPECT_EQ(rng.Next(), 0x06C45D188009454Full);
  // The hash is the first output of the stream seeded with its argument.
  for (uint64_t seed : {0ull, 1ull, 0x123456789ABCDEFull, ~0ull}) EXPECT_EQ(SplitMix64Hash(seed), SplitMix64(seed).Next());
  static_assert(SplitMix64Hash(0) == 0xE220A8397B1DCDAFull, "usable at compile time");
}

TEST(SplitMix64, UniformsAndBelowStayInRange) {
  EXPECT_EQ(UnitIntervalFromBits(0), 0.0);
  EXPECT_LT(UnitIntervalFromBits(~0ull), 1.0);
  EXPECT_EQ(UnitIntervalFromBits(1ull << 63), 0.5);
  SplitMix64 rng(42);
  std::set<std::size_t> seen;
  double sum = 0;
  for (int i = 0; i < 20000; ++i) {
    const double u = rng.Uniform(), s = rng.Symmetric();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    ASSERT_GE(s, -1.0);
    ASSERT_LT(s, 1.0);
    sum += u;
    const std::size_t b = rng.Below(7);
    ASSERT_LT(b, 7u);
    seen.insert(b);
  }
  EXPECT_NEAR(sum / 20000, 0.5, 0.01);  // σ of the mean ≈ 0.002
  EXPECT_EQ(seen.size(), 7u);
}

}  // namespace
}  // namespace paw4d
