#pragma once
// Statistics the paper's tables lack: bootstrap confidence intervals over sequences and a
// paired test between two methods on the sequences they share. Deterministic for a seed, on
// every platform (own integer sampling, no std:: distributions).
#include <cstdint>
#include <vector>

namespace paw4d::board {

struct Interval {
  double low = 0, high = 0;
};

// Percentile bootstrap of the mean of `values` (one value per sequence): `resamples` draws of
// n values with replacement, interval at [(1-level)/2, (1+level)/2]. n = 1 gives [x, x].
Interval BootstrapMeanInterval(const std::vector<double>& values, double level = 0.95, int resamples = 2000,
                               std::uint64_t seed = 0);

// Two-sided paired sign-flip permutation test of H0 "mean difference is 0" for paired values
// a[i], b[i]: exact over all 2^n sign patterns for n ≤ 16, else `samples` random patterns.
// Returns the p-value (1 when n = 0 or every difference is 0).
double PairedPermutationPValue(const std::vector<double>& a, const std::vector<double>& b, int samples = 20000,
                               std::uint64_t seed = 0);

double Mean(const std::vector<double>& values);

}  // namespace paw4d::board
