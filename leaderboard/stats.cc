#include "leaderboard/stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/errors.h"
#include "core/random.h"

namespace paw4d::board {
namespace {

// Linear interpolation between order statistics (numpy's default "linear" percentile).
double Percentile(std::vector<double> sorted, double q) {
  std::sort(sorted.begin(), sorted.end());
  double position = q * (sorted.size() - 1);
  std::size_t lo = static_cast<std::size_t>(std::floor(position));
  std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (position - lo) * (sorted[hi] - sorted[lo]);
}

}  // namespace

double Mean(const std::vector<double>& values) {
  PAW4D_CHECK(!values.empty(), "mean of no values");
  return std::accumulate(values.begin(), values.end(), 0.0) / values.size();
}

Interval BootstrapMeanInterval(const std::vector<double>& values, double level, int resamples, std::uint64_t seed) {
  PAW4D_CHECK(!values.empty() && resamples > 0 && level > 0 && level < 1, "bad bootstrap arguments");
  if (values.size() == 1) return {values[0], values[0]};
  SplitMix64 rng{seed};
  std::vector<double> means(resamples);
  for (int r = 0; r < resamples; ++r) {
    double sum = 0;
    for (std::size_t i = 0; i < values.size(); ++i) sum += values[rng.Below(values.size())];
    means[r] = sum / values.size();
  }
  return {Percentile(means, (1 - level) / 2), Percentile(means, (1 + level) / 2)};
}

double PairedPermutationPValue(const std::vector<double>& a, const std::vector<double>& b, int samples,
                               std::uint64_t seed) {
  PAW4D_CHECK(a.size() == b.size(), "paired test needs pairs");
  std::vector<double> d(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  const std::size_t n = d.size();
  const double observed = std::abs(std::accumulate(d.begin(), d.end(), 0.0));
  if (n == 0 || observed == 0) return 1.0;
  // A flipped sum counts as "at least as extreme" with a relative tolerance, so that exact ties
  // (e.g. the identity pattern) are not lost to rounding.
  const double threshold = observed * (1 - 1e-12);
  auto extreme = [&](std::uint64_t signs_bits, SplitMix64* rng) {
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i) {
      bool flip = rng ? (rng->Next() >> 63) != 0 : ((signs_bits >> i) & 1u) != 0;
      sum += flip ? -d[i] : d[i];
    }
    return std::abs(sum) >= threshold;
  };
  if (n <= 16) {
    std::uint64_t patterns = 1ull << n, count = 0;
    for (std::uint64_t bits = 0; bits < patterns; ++bits) count += extreme(bits, nullptr);
    return static_cast<double>(count) / patterns;
  }
  SplitMix64 rng{seed};
  int count = 1;  // the observed pattern itself (Phipson & Smyth: p never 0)
  for (int s = 0; s < samples; ++s) count += extreme(0, &rng);
  return static_cast<double>(count) / (samples + 1);
}

}  // namespace paw4d::board
