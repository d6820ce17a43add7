// Evaluator kernels (docs/performance.md, "## Evaluator"): Chamfer at 10k samples (1 and 2
// threads), IoU3D at the default grid, PSNR + SSIM and all 2-D metrics on a 512×512 frame, and
// a full 60-frame sequence with every metric vs just decoding its files (1 and 2 threads each).
//
//   bench_eval [--export DIR] [google benchmark flags]
// --export writes the exact inputs of the kernels (samples, meshes, voxel centres, images) as
// .npy for bench/eval_vs_python.py, which times the Python stack on the same work.
#include <benchmark/benchmark.h>

#include <cstring>
#include <filesystem>

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/image.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/raster.h"
#include "eval/chamfer.h"
#include "eval/evaluate.h"
#include "eval/image_metrics.h"
#include "eval/iou3d.h"
#include "geometry/kdtree.h"
#include "geometry/sampling.h"
#include "tests/eval/test_meshes.h"

namespace {

using namespace paw4d;
using namespace paw4d::eval;
using namespace paw4d::geometry;

// An animal-sized body: elongated icosphere (5,120 faces) with a bump; the "prediction" is a
// slightly scaled, shifted copy.
testing::TriMesh Body(double scale, const Vec3d& offset) {
  auto m = testing::Icosphere(0.25, Vec3d(0, 0, 0), 4);
  for (int i = 0; i < m.v.rows(); ++i) {
    m.v(i, 0) *= 2.4;
    if (m.v(i, 2) > 0.15 && m.v(i, 0) > 0.3) m.v(i, 2) += 0.15;  // a head
    m.v.row(i) = (m.v.row(i) * scale + offset.transpose()).eval();
  }
  return m;
}
const testing::TriMesh& Gt() { static auto m = Body(1.0, Vec3d(0, 0, 0.4)); return m; }
const testing::TriMesh& Pred() { static auto m = Body(1.04, Vec3d(0.02, -0.01, 0.41)); return m; }
double DefaultVoxel() { return BoundingBoxDiagonal(Gt().v) / 128.0; }

const MatX3d& PredSamples() { static MatX3d s = SampleSurface(Pred().v, Pred().f, 10000, 1); return s; }
const MatX3d& GtSamples() { static MatX3d s = SampleSurface(Gt().v, Gt().f, 10000, 2); return s; }

cv::Mat Frame(int seed, double noise) {
  cv::Mat img(512, 512, CV_8UC3);
  for (int r = 0; r < 512; ++r)
    for (int c = 0; c < 512; ++c) img.at<cv::Vec3b>(r, c) = cv::Vec3b((r / 2) % 256, (c / 2) % 256, ((r + c) / 3) % 256);
  cv::Mat n(img.size(), CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(n, cv::RNG::UNIFORM, 0, noise);
  return img + n;
}

// Chamfer + accuracy/completeness + squared variant + the three F-scores from the 10k/10k
// samples (both directions, grids built inside), on state.range(0) TBB threads.
void BM_Chamfer10k(benchmark::State& state) {
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  for (auto _ : state)
    arena.execute([] { benchmark::DoNotOptimize(ChamferFromSamples(PredSamples(), GtSamples(), FscoreThresholds())); });
}
BENCHMARK(BM_Chamfer10k)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The previous structure (kd-tree, both directions) for reference.
void BM_ChamferOldKdTree10k(benchmark::State& state) {
  tbb::task_arena arena(1);
  for (auto _ : state)
    arena.execute([] {
      const KdTree3 gt_tree(GtSamples()), pred_tree(PredSamples());
      benchmark::DoNotOptimize(ChamferFromDistances(NearestSquaredDistances(PredSamples(), gt_tree),
                                                    NearestSquaredDistances(GtSamples(), pred_tree), FscoreThresholds()));
    });
}
BENCHMARK(BM_ChamferOldKdTree10k)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SampleSurface2x10k(benchmark::State& state) {
  for (auto _ : state) {
    benchmark::DoNotOptimize(SampleSurface(Pred().v, Pred().f, 10000, 1));
    benchmark::DoNotOptimize(SampleSurface(Gt().v, Gt().f, 10000, 2));
  }
}
BENCHMARK(BM_SampleSurface2x10k)->Unit(benchmark::kMillisecond);

void BM_ChamferBrute2k(benchmark::State& state) {
  const MatX3d p = PredSamples().topRows(2000), g = GtSamples().topRows(2000);
  for (auto _ : state) {
    benchmark::DoNotOptimize(NearestSquaredDistancesBrute(p, g));
    benchmark::DoNotOptimize(NearestSquaredDistancesBrute(g, p));
  }
}
BENCHMARK(BM_ChamferBrute2k)->Unit(benchmark::kMillisecond);

void BM_IoU3dDefaultGrid(benchmark::State& state) {
  IoU3dResult r;
  for (auto _ : state) r = VoxelIoU3d(Pred().v, Pred().f, Gt().v, Gt().f, DefaultVoxel());
  state.counters["iou3d"] = r.iou;
  state.counters["evaluated"] = static_cast<double>(r.pred.evaluated + r.gt.evaluated);
}
BENCHMARK(BM_IoU3dDefaultGrid)->Unit(benchmark::kMillisecond);

// PSNR + SSIM (the work skimage does in eval_vs_python.py); one thread (no TBB inside).
void BM_ImageMetrics512(benchmark::State& state) {
  const cv::Mat a = Frame(1, 1), b = Frame(2, 40);
  for (auto _ : state) {
    benchmark::DoNotOptimize(Psnr(b, a));
    benchmark::DoNotOptimize(Ssim(b, a));
  }
}
BENCHMARK(BM_ImageMetrics512)->Unit(benchmark::kMillisecond)->UseRealTime();

// Every 2-D appearance metric of one frame as the evaluator computes them (PSNR, masked PSNR,
// SSIM, MS-SSIM, GMSD).
void BM_AllImageMetrics512(benchmark::State& state) {
  const cv::Mat a = Frame(1, 1), b = Frame(2, 40);
  cv::Mat region = cv::Mat::zeros(a.size(), CV_8UC1);
  cv::circle(region, cv::Point(256, 256), 150, cv::Scalar(255), -1);
  for (auto _ : state) benchmark::DoNotOptimize(ComputeImageMetrics(b, a, region));
}
BENCHMARK(BM_AllImageMetrics512)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_PerceptualProxies512(benchmark::State& state) {
  const cv::Mat a = Frame(1, 1), b = Frame(2, 40);
  for (auto _ : state) {
    benchmark::DoNotOptimize(MsSsim(b, a));
    benchmark::DoNotOptimize(Gmsd(b, a));
  }
}
BENCHMARK(BM_PerceptualProxies512)->Unit(benchmark::kMillisecond);

// --- A 60-frame, 512×512 sequence on disk (dataset + world-frame prediction with renders).
const fs::path& SequenceDir() {
  static fs::path root = [] {
    const fs::path dir = fs::temp_directory_path() / "paw4d_bench_eval";
    if (fs::exists(dir / "pred" / "manifest.json")) return dir;
    fs::remove_all(dir);
    constexpr int kFrames = 60;
    Json dm = MakeManifest("paw4d.dataset", "1.0.0", "bench_eval");
    dm["sequences"] = Json::array({{{"name", "benchA_walk_orbit"}, {"species", "dog"}, {"camera_mode", "orbit"},
                                    {"split", "eval"}, {"num_frames", kFrames}, {"fps", 24.0}}});
    WriteJson(dir / "gt" / "manifest.json", dm);
    Json pm = MakeManifest("paw4d.prediction", "1.0.0", "bench_eval");
    pm["method"] = "bench";
    pm["method_version"] = "1";
    pm["mesh_frame"] = "world";
    pm["uses_gt_cameras"] = true;
    pm["appearance"] = "renders";
    WriteJson(dir / "pred" / "manifest.json", pm);
    CameraSequence cams;
    const fs::path g = dir / "gt" / "benchA_walk_orbit", p = dir / "pred" / "benchA_walk_orbit";
    for (int t = 0; t < kFrames; ++t) {
      const double a = 0.05 * t;
      const Camera cam = LookAt(Vec3d(3 * std::cos(a), 3 * std::sin(a), 1.2), Vec3d(0, 0, 0.4),
                                Intrinsics::FromFocal(600, 512, 512));
      cams.frames.push_back(cam);
      for (const auto& [mesh, out, gt] : {std::tuple{&Gt(), g, true}, std::tuple{&Pred(), p, false}}) {
        Mesh m;
        m.vertices = mesh->v;
        m.faces = mesh->f;
        for (int i = 0; i < m.vertices.rows(); ++i) m.vertices(i, 0) += 0.01 * t;
        WritePly(out / "mesh" / FrameFileName(t, ".ply"), m);
        const cv::Mat shaded = ShadeMesh(cam, m.vertices, m.faces);
        const RasterResult r = Rasterize(cam, m.vertices, m.faces);
        cv::Mat bg = Frame(t, 30), rgb = bg.clone();
        shaded.copyTo(rgb, r.Mask());
        if (gt) {
          WritePng(out / "rgb" / FrameFileName(t, ".png"), rgb);
          WritePng(out / "mask" / FrameFileName(t, ".png"), r.Mask());
          WriteExrDepth(out / "depth" / FrameFileName(t, ".exr"), r.depth);
        } else {
          std::vector<cv::Mat> ch;
          cv::split(shaded, ch);
          ch.push_back(r.Mask());
          cv::Mat rgba;
          cv::merge(ch, rgba);
          WritePng(out / "render" / FrameFileName(t, ".png"), rgba);
        }
      }
    }
    WriteCameras(g / "cameras.json", cams);
    return dir;
  }();
  return root;
}

void BM_Sequence60AllMetrics(benchmark::State& state) {
  EvalOptions o;
  o.pred_dir = SequenceDir() / "pred";
  o.gt_dir = SequenceDir() / "gt";
  o.threads = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(Evaluate(o));
}
BENCHMARK(BM_Sequence60AllMetrics)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

// Just decoding the files the evaluation reads (GT rgb, mask, mesh; predicted mesh, render),
// frames in parallel on the same number of TBB threads as the scoring run (state.range(0)).
void BM_Sequence60DecodeOnly(benchmark::State& state) {
  const fs::path g = SequenceDir() / "gt" / "benchA_walk_orbit", p = SequenceDir() / "pred" / "benchA_walk_orbit";
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    arena.execute([&] {
      tbb::parallel_for(0, 60, [&](int t) {
        benchmark::DoNotOptimize(ReadImage(g / "rgb" / FrameFileName(t, ".png")));
        benchmark::DoNotOptimize(ReadMask(g / "mask" / FrameFileName(t, ".png")));
        benchmark::DoNotOptimize(ReadImage(p / "render" / FrameFileName(t, ".png")));
        benchmark::DoNotOptimize(ReadMesh(g / "mesh" / FrameFileName(t, ".ply")));
        benchmark::DoNotOptimize(ReadMesh(p / "mesh" / FrameFileName(t, ".ply")));
      });
    });
  }
}
BENCHMARK(BM_Sequence60DecodeOnly)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

void Export(const fs::path& dir) {
  WriteNpy(dir / "pred_samples.npy", NpyArray::FromMatrix(PredSamples()));
  WriteNpy(dir / "gt_samples.npy", NpyArray::FromMatrix(GtSamples()));
  for (const auto& [name, m] : {std::pair{"pred", &Pred()}, std::pair{"gt", &Gt()}}) {
    WriteNpy(dir / (std::string(name) + "_vertices.npy"), NpyArray::FromMatrix(m->v));
    WriteNpy(dir / (std::string(name) + "_faces.npy"), NpyArray::FromMatrix(m->f));
  }
  // Voxel centres of the union bounding box on the same lattice as VoxelIoU3d.
  const double h = DefaultVoxel();
  MatX3d all(Pred().v.rows() + Gt().v.rows(), 3);
  all << Pred().v, Gt().v;
  const Vec3d lo = all.colwise().minCoeff().transpose(), hi = all.colwise().maxCoeff().transpose();
  WriteNpy(dir / "grid.npy", NpyArray::FromDoubles({lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z(), h}, {7}));
  const IoU3dResult r = VoxelIoU3d(Pred().v, Pred().f, Gt().v, Gt().f, h);
  WriteNpy(dir / "iou3d.npy", NpyArray::FromDoubles({r.iou}, {1}));
  const cv::Mat a = Frame(1, 1), b = Frame(2, 40);
  auto image = [](const cv::Mat& m) {
    std::vector<double> v(m.total() * 3);
    for (size_t i = 0; i < v.size(); ++i) v[i] = m.data[i];
    return NpyArray::FromDoubles(v, {m.rows, m.cols, 3}, DType::kUInt8);
  };
  WriteNpy(dir / "img_a.npy", image(a));
  WriteNpy(dir / "img_b.npy", image(b));
  WriteFileAtomic(dir / "sequence_dir.txt", SequenceDir().string());
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--export") == 0 && i + 1 < argc) {
      Export(argv[++i]);
      continue;
    }
    args.push_back(argv[i]);
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
