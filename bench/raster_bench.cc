// Core CPU rasteriser: a 10,000-triangle closed UV sphere at 512² (depth + mask + face id +
// barycentrics), with 1 and 2 threads. Figures go to docs/performance.md ("Core rasteriser").
#include <benchmark/benchmark.h>

#include <cmath>

#include "core/camera.h"
#include "core/raster.h"

namespace {

using paw4d::MatX3d;
using paw4d::MatX3i;

// UV sphere with `slices` around and `stacks` from pole to pole:
// 2·slices·(stacks − 2) + 2·slices triangles (slices = 100, stacks = 51 → 10,000).
void UvSphere(int slices, int stacks, double radius, MatX3d& V, MatX3i& F) {
  const int rings = stacks - 1;  // rings of vertices between the poles
  V.resize(2 + rings * slices, 3);
  V.row(0) << 0, 0, radius;
  for (int r = 0; r < rings; ++r) {
    const double theta = M_PI * (r + 1) / stacks;
    for (int s = 0; s < slices; ++s) {
      const double phi = 2 * M_PI * s / slices;
      V.row(1 + r * slices + s) << radius * std::sin(theta) * std::cos(phi), radius * std::sin(theta) * std::sin(phi),
          radius * std::cos(theta);
    }
  }
  V.row(1 + rings * slices) << 0, 0, -radius;
  F.resize(2 * slices * (rings - 1) + 2 * slices, 3);
  int f = 0;
  for (int s = 0; s < slices; ++s) F.row(f++) << 0, 1 + s, 1 + (s + 1) % slices;
  for (int r = 0; r + 1 < rings; ++r)
    for (int s = 0; s < slices; ++s) {
      const int a = 1 + r * slices + s, b = 1 + r * slices + (s + 1) % slices;
      const int c = a + slices, d = b + slices;
      F.row(f++) << a, c, b;
      F.row(f++) << b, c, d;
    }
  const int south = 1 + rings * slices, last = 1 + (rings - 1) * slices;
  for (int s = 0; s < slices; ++s) F.row(f++) << south, last + (s + 1) % slices, last + s;
}

void BM_RasterizeSphere512(benchmark::State& state) {
  MatX3d V;
  MatX3i F;
  UvSphere(100, 51, 1.0, V, F);
  // The sphere fills about 60% of the image width.
  const paw4d::Camera camera = paw4d::LookAt(paw4d::Vec3d(0.3, -3.2, 0.8), paw4d::Vec3d(0, 0, 0),
                                             paw4d::Intrinsics::FromFocal(512.0, 512, 512));
  paw4d::RasterOptions options;
  options.num_threads = static_cast<int>(state.range(0));
  options.cull_backfaces = state.range(1) != 0;
  const bool reuse = state.range(2) != 0;
  int64_t covered = 0;
  paw4d::RasterResult reused;
  for (auto _ : state) {
    if (reuse) {
      paw4d::RasterizeInto(camera, V, F, options, reused);
      covered = cv::countNonZero(reused.Mask());
    } else {
      paw4d::RasterResult r = paw4d::Rasterize(camera, V, F, options);
      cv::Mat mask = r.Mask();
      covered = cv::countNonZero(mask);
      benchmark::DoNotOptimize(r.depth.data);
    }
  }
  state.counters["triangles"] = static_cast<double>(F.rows());
  state.counters["covered_px"] = static_cast<double>(covered);
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RasterizeSphere512)
    ->ArgNames({"threads", "cull", "reuse"})
    ->Args({1, 0, 0})
    ->Args({2, 0, 0})
    ->Args({1, 1, 0})
    ->Args({2, 1, 0})
    ->Args({1, 0, 1})
    ->Args({2, 0, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
