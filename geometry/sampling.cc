#include "geometry/sampling.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/errors.h"

namespace paw4d::geometry {

namespace {
// A uniform double in [0, 1) from one 64-bit engine output, by the arithmetic that libstdc++'s
// std::generate_canonical<double, 53> applies to a 64-bit engine (one call, x / 2^64, results
// that round up to 1 replaced by the largest double below 1). Written out because the
// standard fixes the engine (std::mt19937_64) but not the distributions: libc++ and MSVC would
// otherwise give other samples, and therefore other Chamfer values, for the same seed.
double CanonicalDouble(uint64_t bits) {
  const double u = static_cast<double>(bits) * 0x1p-64;
  return u < 1.0 ? u : std::nextafter(1.0, 0.0);
}
}  // namespace

MatX3d SampleSurface(const MatX3d& vertices, const MatX3i& faces, int count, uint64_t seed) {
  PAW4D_CHECK_VALUE(count > 0, "sample count must be positive, got {}", count);
  const Eigen::Index nf = faces.rows();
  std::vector<double> cdf(nf);
  double total = 0;
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Vec3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)), c = vertices.row(faces(f, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    cdf[f] = total;
  }
  if (!(total > 0) || !std::isfinite(total))
    throw ValueError("", fmt::format("cannot sample a surface of area {} ({} faces)", total, nf),
                     "the mesh is empty, degenerate or has non-finite vertices");
  // Face lookup = std::upper_bound(cdf, r) (the first face with cdf > r), found by a guide
  // table: guide[b] = upper_bound of bucket b's lower edge b·total/B. Starting one bucket early
  // keeps the start at or before the answer whatever the rounding, then a short forward scan.
  const Eigen::Index buckets = std::max<Eigen::Index>(1, nf);
  std::vector<int32_t> guide(buckets);
  {
    Eigen::Index f = 0;
    for (Eigen::Index b = 0; b < buckets; ++b) {
      const double edge = static_cast<double>(b) * total / static_cast<double>(buckets);
      while (f < nf && cdf[f] <= edge) ++f;
      guide[b] = static_cast<int32_t>(f);
    }
  }
  const double bucket_scale = static_cast<double>(buckets) / total;
  std::mt19937_64 rng(seed);
  auto uniform = [](std::mt19937_64& engine) { return CanonicalDouble(engine()); };
  MatX3d out(count, 3);
  for (int i = 0; i < count; ++i) {
    const double r = uniform(rng) * total;
    const Eigen::Index bucket = std::clamp<Eigen::Index>(static_cast<Eigen::Index>(r * bucket_scale) - 1, 0, buckets - 1);
    Eigen::Index f = guide[bucket];
    while (f < nf && cdf[f] <= r) ++f;
    if (f >= nf) f = nf - 1;
    double r1 = std::sqrt(uniform(rng)), r2 = uniform(rng);
    const Vec3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)), c = vertices.row(faces(f, 2));
    out.row(i) = (1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c;
  }
  return out;
}

}  // namespace paw4d::geometry
