// Per-iteration cost of the ORMA fitting engine per frame at 256×256 for the built-in model,
// split into LBS forward, rendering forward, losses, rendering backward and LBS backward; and the
// whole objective over several frames with 1 or 2 TBB threads (frames evaluated in parallel).
// docs/performance.md "## Reconstruction" lists the figures.
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include "core/camera.h"
#include "core/raster.h"
#include "model/model.h"
#include "reconstruct/depth_points.h"
#include "reconstruct/fitter.h"
#include "reconstruct/rsc.h"
#include "reconstruct/shape_stage.h"
#include "tests/reconstruct/test_model.h"

namespace {

using namespace paw4d;
using namespace paw4d::recon;

const model::ArticulatedModel& Model() {
  static const model::ArticulatedModel m = model::BuildQuadrupedModel();
  return m;
}

// L_RSC inputs for the frame: the descriptor of a shaded, vertex-coloured render of the truth
// (colour varies along the body so that matches exist) and 400 baked vertices.
std::shared_ptr<RscInput> MakeRsc(const FrameObservation& o, const MatX3d& truth_vertices) {
  const auto& m = Model();
  MatXd colours(m.num_vertices(), 3);
  for (int i = 0; i < m.num_vertices(); ++i)
    colours.row(i) << 0.5 + 0.4 * std::sin(8 * m.v_template(i, 0)), 0.5 + 0.4 * std::cos(6 * m.v_template(i, 2)), 0.4;
  const cv::Mat rgb = ShadeMesh(o.camera, truth_vertices, m.faces, colours);
  auto rsc = std::make_shared<RscInput>();
  rsc->frames = {ComputeDenseDescriptor(rgb)};
  const Intrinsics& k = o.camera.intrinsics;
  cv::Mat mask(k.height, k.width, CV_8U);
  for (int q = 0; q < k.width * k.height; ++q) mask.data[q] = o.mask_binary[q] ? 255 : 0;
  rsc->masks = {mask};
  FeatureBaker baker(m.num_vertices(), rsc->frames[0].channels);
  baker.AddRenderedView(rsc->frames[0], o.camera, truth_vertices, m.faces);
  FeatureBaker::Result baked = baker.Finish(400);
  rsc->vertices = baked.vertices;
  rsc->features = baked.features;
  return rsc;
}

// One frame: the model posed, seen by a camera 2.2 m away, observed as a slightly different pose.
struct Frame {
  SequenceFitInput input;
  std::vector<FrameParams> params;
};

// `index` > 0 turns the animal and moves the camera (frames of a sequence); index 0 is the frame
// of BM_FrameIteration.
Frame MakeFrame(int size, int index = 0) {
  Frame f;
  const auto& m = Model();
  FrameParams truth;
  truth.pose = MatX3d::Zero(m.num_joints(), 3);
  truth.pose(0, 2) = 0.4 + 0.15 * index;
  truth.translation = Vec3d::Zero();
  const Vec3d eye = index == 0 ? Vec3d(0.8, -2.0, 0.9) : Vec3d(0.8 + 0.05 * index, -2.0, 0.9 - 0.02 * index);
  const Camera cam = LookAt(eye, Vec3d(0, 0, 0.35), Intrinsics::FromFocal(1.2 * size, size, size));
  const model::ModelOutput body = PoseModel(m, Eigen::VectorXd(), 1.0, truth);
  const FrameObservation o = recon::testing::RasterObservation(cam, body.vertices, m.faces, size);
  f.input.model = &m;
  f.input.frames = {o};
  FrameParams init = truth;
  init.translation += Vec3d(0.03, -0.02, 0.01);
  init.pose(0, 2) += 0.05;
  f.input.init = {init};
  f.params = {init};
  f.input.rsc = MakeRsc(o, body.vertices);
  return f;
}

// L_RSC's weight when the second argument switches it on: the weight `--weight rsc=0.5` gives
// (its default was 0.5 until the issue-17 dev sweep switched it off).
constexpr double kRscWeight = 0.5;

// One frame-iteration with `config`, L_RSC on (range(1) = 1, at kRscWeight) or off (0).
void RunFrameIteration(benchmark::State& state, FitConfig config) {
  const int size = static_cast<int>(state.range(0));
  Frame f = MakeFrame(size);
  config.weights["rsc"] = state.range(1) ? kRscWeight : 0.0;
  SequenceObjective obj(f.input, config);
  obj.set_sigma_px2(config.sigma_end_px2);
  StageTimes t;
  int64_t n = 0;
  for (auto _ : state) {
    Evaluation e = obj.Evaluate(f.params, Eigen::VectorXd::Zero(Model().num_betas()), true, &t);
    benchmark::DoNotOptimize(e.total);
    ++n;
  }
  state.counters["lbs_fwd_ms"] = 1e3 * t.lbs_forward / n;
  state.counters["render_fwd_ms"] = 1e3 * t.render_forward / n;
  state.counters["losses_ms"] = 1e3 * t.losses / n;
  state.counters["render_bwd_ms"] = 1e3 * t.render_backward / n;
  state.counters["lbs_bwd_ms"] = 1e3 * t.lbs_backward / n;
  state.counters["band_px"] = static_cast<double>(obj.last_render(0).num_band_pixels);
  state.counters["pairs"] = static_cast<double>(obj.last_render(0).num_pairs);
  state.counters["vertices"] = Model().num_vertices();
  state.counters["faces"] = Model().num_faces();
  state.counters["rsc_vertices"] = state.range(1) ? static_cast<double>(f.input.rsc->vertices.size()) : 0.0;
}

// The built-in defaults (FitConfig::Default()), L_RSC set by the second argument.
void BM_FrameIteration(benchmark::State& state) { RunFrameIteration(state, FitConfig::Default()); }

// L_pts (`depth_points`, the 3-D depth term) at its default weight, 120, set explicitly: since the
// issue-17 dev set made it a default this is the configuration of BM_FrameIteration too; the name
// is kept for the figures in docs/performance.md (measured at weight 60 before 2026-12-18 08:00,
// the same cost).
void BM_PointsFrameIteration(benchmark::State& state) {
  FitConfig config = FitConfig::Default();
  config.weights["depth_points"] = 120;
  RunFrameIteration(state, config);
}
BENCHMARK(BM_PointsFrameIteration)->Args({256, 0})->Args({256, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
// The defaults (BM_PointsFrameIteration/256/0) with a fixed count of 8 evaluations, whatever the
// load: for instruction counts with `valgrind --tool=callgrind --dump-before=...Evaluate...`
// (docs/performance.md), where a timed run may stop after one slow evaluation.
BENCHMARK(BM_PointsFrameIteration)->Name("BM_CallgrindFrameIteration")->Args({256, 0})->Iterations(8)->Unit(benchmark::kMillisecond);

// The whole objective with gradients over FRAMES frames (256², L_RSC on, temporal terms on) with
// THREADS TBB threads: wall time per frame-iteration, and the process CPU time (all threads).
void BM_SequenceEvaluate(benchmark::State& state) {
  const int t_count = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  SequenceFitInput input;
  auto rsc = std::make_shared<RscInput>();
  std::vector<FrameParams> params;
  for (int t = 0; t < t_count; ++t) {
    Frame f = MakeFrame(256, t + 1);
    input.frames.push_back(f.input.frames[0]);
    input.init.push_back(f.input.init[0]);
    params.push_back(f.params[0]);
    rsc->frames.push_back(f.input.rsc->frames[0]);
    rsc->masks.push_back(f.input.rsc->masks[0]);
    if (t == 0) rsc->vertices = f.input.rsc->vertices, rsc->features = f.input.rsc->features;
  }
  input.model = &Model();
  input.rsc = rsc;
  const FitConfig config = FitConfig::Default();
  SequenceObjective obj(input, config);
  obj.set_sigma_px2(config.sigma_end_px2);
  const Eigen::VectorXd betas = Eigen::VectorXd::Zero(Model().num_betas());
  for (auto _ : state) {
    Evaluation e = obj.Evaluate(params, betas, true);
    benchmark::DoNotOptimize(e.total);
  }
  state.counters["frames"] = t_count;  // time / frames = per frame-iteration
}
BENCHMARK(BM_SequenceEvaluate)
    ->Args({8, 1})
    ->Args({8, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// The built-in dense descriptor of one frame (once per frame and sequence, before the fit).
void BM_DenseDescriptor(benchmark::State& state) {
  const int size = static_cast<int>(state.range(0));
  cv::Mat rgb(size, size, CV_8UC3);
  cv::randu(rgb, 0, 255);
  for (auto _ : state) benchmark::DoNotOptimize(ComputeDenseDescriptor(rgb).data.data());
}
BENCHMARK(BM_DenseDescriptor)->Arg(256)->Unit(benchmark::kMillisecond)->UseRealTime();

// The shape stage on one 256² depth frame (back-projection, 24-start ICP, model fit, ARAP);
// per-step seconds as counters.
void BM_ShapeStage(benchmark::State& state) {
  Frame f = MakeFrame(256);
  const FrameObservation& o = f.input.frames[0];
  cv::Mat depth(256, 256, CV_32F), mask(256, 256, CV_8U);
  for (int q = 0; q < 256 * 256; ++q) {
    depth.ptr<float>()[q] = static_cast<float>(o.depth[q]);
    mask.data[q] = o.mask_binary[q] ? 255 : 0;
  }
  double align = 0, fit = 0, arap = 0;
  int64_t n = 0, points = 0;
  for (auto _ : state) {
    const ShapeResult r = RunShapeStageOnDepth(Model(), Eigen::VectorXd(), depth, mask, o.camera, 1, ShapeStageOptions(), "bench");
    align += r.report["alignment"]["seconds"].get<double>();
    fit += r.report["model_fit"]["seconds"].get<double>();
    arap += r.report["arap"]["seconds"].get<double>();
    points = r.report["used_points"].get<int64_t>();
    ++n;
  }
  state.counters["align_ms"] = 1e3 * align / n;
  state.counters["model_fit_ms"] = 1e3 * fit / n;
  state.counters["arap_ms"] = 1e3 * arap / n;
  state.counters["points"] = static_cast<double>(points);
}
BENCHMARK(BM_ShapeStage)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_FrameIteration)->Args({256, 0})->Args({256, 1})->Args({128, 0})->Args({128, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SoftRender(benchmark::State& state) {
  Frame f = MakeFrame(256);
  const auto& m = Model();
  const FrameObservation& o = f.input.frames[0];
  const model::ModelOutput body = PoseModel(m, Eigen::VectorXd(), 1.0, f.params[0]);
  const Isometry3d cw = o.camera.camera_from_world();
  const MatX3d vc = (body.vertices * cw.linear().transpose()).rowwise() + cw.translation().transpose();
  SoftRasterOptions ro;
  ro.sigma_px2 = static_cast<double>(state.range(0)) / 10.0;
  ro.contour_edges = state.range(1) != 0;
  SoftRenderer r(o.camera.intrinsics, m.faces, ro);
  RenderBuffers b;
  for (auto _ : state) {
    r.Render(vc, &b);
    benchmark::DoNotOptimize(b.silhouette.data());
  }
  state.counters["pairs"] = static_cast<double>(b.num_pairs);
}
// σ (tenths of px²) × {classic SoftRas edges, contour edges}.
BENCHMARK(BM_SoftRender)->Args({4, 1})->Args({30, 1})->Args({4, 0})->Args({30, 0})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

// L_pts alone on the 256² frame of BM_FrameIteration: back-projection of the masked depth (at most
// kDepthPointsPerFrame points), the kd-tree over the posed vertices, the closest points on the
// faces and the vertex gradient: what `depth_points` adds to a frame-iteration.
void BM_DepthPointsTerm(benchmark::State& state) {
  Frame f = MakeFrame(256);
  const FrameObservation& o = f.input.frames[0];
  const MatX3d vertices = PoseModel(Model(), Eigen::VectorXd(), 1.0, f.params[0]).vertices;
  MatX3d grad = MatX3d::Zero(vertices.rows(), 3);
  int64_t points = 0;
  for (auto _ : state) {
    const ObservedDepthPoints obs = BackProjectObservedDepth(o.camera, o.depth, o.mask_binary);
    benchmark::DoNotOptimize(DepthPointsLoss(obs.points, obs.mean_depth, vertices, Model().faces, 0.02, 1.0, &grad));
    points = obs.points.rows();
  }
  state.counters["points"] = static_cast<double>(points);
  state.counters["vertices"] = Model().num_vertices();
}
BENCHMARK(BM_DepthPointsTerm)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
