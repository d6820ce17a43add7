// Metric kernels on numpy arrays: the same functions paw4d-eval calls per frame. Inputs are
// converted (and checked) with the GIL held, the computation runs with the GIL released.
#include <memory>

#include <pybind11/stl.h>
#include <tbb/global_control.h>

#include "core/errors.h"
#include "eval/alignment.h"
#include "eval/chamfer.h"
#include "eval/evaluate.h"
#include "eval/image_metrics.h"
#include "eval/iou3d.h"
#include "geometry/sampling.h"
#include "geometry/similarity.h"
#include "python/src/bindings.h"
#include "python/src/convert.h"

namespace paw4d::python {

namespace {

using py::arg;
using Release = py::gil_scoped_release;

std::unique_ptr<tbb::global_control>& ThreadLimit() {
  static std::unique_ptr<tbb::global_control> limit;
  return limit;
}

void SetNumThreads(int threads) {
  if (threads < 0) throw ValueError("", fmt::format("threads = {} must be >= 0", threads), "0 uses every core");
  ThreadLimit().reset();
  if (threads > 0)
    ThreadLimit() = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
}

int GetNumThreads() {
  return static_cast<int>(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

void RequireNonEmpty(const MatX3d& points, const std::string& name) {
  if (points.rows() == 0) throw ValueError("", fmt::format("{}: no points", name), "pass at least one point");
}

std::vector<double> CheckThresholds(const std::vector<double>& thresholds) {
  for (double t : thresholds)
    if (!(t > 0) || !std::isfinite(t))
      throw ValueError("", fmt::format("F-score threshold {} must be a positive number of metres", t), "");
  return thresholds;
}

py::dict ChamferDict(const eval::ChamferResult& r) {
  py::dict d;
  d["accuracy"] = r.accuracy;
  d["completeness"] = r.completeness;
  d["chamfer"] = r.chamfer;
  d["chamfer_sq"] = r.chamfer_sq;
  d["thresholds"] = r.thresholds;
  d["fscore"] = r.fscore;
  return d;
}

py::dict Chamfer(const py::handle& pred, const py::handle& gt, const std::vector<double>& thresholds) {
  const MatX3d p = ToPoints(pred, "pred"), g = ToPoints(gt, "gt");
  RequireNonEmpty(p, "pred");
  RequireNonEmpty(g, "gt");
  const auto t = CheckThresholds(thresholds);
  eval::ChamferResult r;
  {
    Release release;
    r = eval::ChamferFromSamples(p, g, t);
  }
  return ChamferDict(r);
}

double Fscore(const py::handle& pred, const py::handle& gt, double threshold) {
  const MatX3d p = ToPoints(pred, "pred"), g = ToPoints(gt, "gt");
  RequireNonEmpty(p, "pred");
  RequireNonEmpty(g, "gt");
  const auto t = CheckThresholds({threshold});
  Release release;
  return eval::ChamferFromSamples(p, g, t).fscore.at(0);
}

py::array SampleSurface(const py::handle& vertices, const py::handle& faces, int count, uint64_t seed) {
  const MatX3d v = ToPoints(vertices, "vertices");
  const MatX3i f = ToFaces(faces, "faces", v.rows());
  if (count < 1) throw ValueError("", fmt::format("count = {} must be >= 1", count), "");
  MatX3d samples;
  {
    Release release;
    samples = geometry::SampleSurface(v, f, count, seed);
  }
  return FromPoints(samples);
}

py::dict Iou3d(const py::handle& pred_vertices, const py::handle& pred_faces, const py::handle& gt_vertices,
               const py::handle& gt_faces, double voxel_size, double voxel_rel) {
  const MatX3d pv = ToPoints(pred_vertices, "pred_vertices"), gv = ToPoints(gt_vertices, "gt_vertices");
  const MatX3i pf = ToFaces(pred_faces, "pred_faces", pv.rows()), gf = ToFaces(gt_faces, "gt_faces", gv.rows());
  if (voxel_size < 0 || !std::isfinite(voxel_size))
    throw ValueError("", fmt::format("voxel_size = {} must be > 0 metres (or 0: relative)", voxel_size), "");
  if (voxel_size == 0) {
    if (!(voxel_rel > 0 && voxel_rel <= 0.5))
      throw ValueError("", fmt::format("voxel_rel = {} is outside (0, 0.5]", voxel_rel), "the protocol uses 1/128");
    voxel_size = voxel_rel * eval::BoundingBoxDiagonal(gv);
    if (!(voxel_size > 0))
      throw ValueError("", "gt_vertices: the bounding box is a point, the relative voxel size is 0",
                       "pass voxel_size in metres");
  }
  eval::IoU3dResult r;
  {
    Release release;
    r = eval::VoxelIoU3d(pv, pf, gv, gf, voxel_size);
  }
  py::dict d;
  d["iou3d"] = r.iou;
  d["intersection"] = r.intersection;
  d["union"] = r.union_count;
  d["voxel_size"] = r.voxel_size;
  d["pred_method"] = std::string(eval::VoxelMethodName(r.pred.method));
  d["gt_method"] = std::string(eval::VoxelMethodName(r.gt.method));
  return d;
}

void RequireSameSize(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type())
    throw ValueError("", fmt::format("pred and gt differ: {}x{}x{} vs {}x{}x{} (W x H x channels)", a.cols, a.rows,
                                     a.channels(), b.cols, b.rows, b.channels()), "pass images of one size and type");
}

double MaskIou(const py::handle& pred, const py::handle& gt) {
  const cv::Mat p = ToMask(pred, "pred"), g = ToMask(gt, "gt");
  RequireSameSize(p, g);
  Release release;
  return eval::MaskIoU(p, g);
}

double Psnr(const py::handle& pred, const py::handle& gt, const py::handle& mask) {
  const cv::Mat p = ToImage8(pred, "pred"), g = ToImage8(gt, "gt");
  RequireSameSize(p, g);
  cv::Mat region;
  if (!mask.is_none()) {
    region = ToMask(mask, "mask");
    if (region.size() != p.size()) throw ValueError("", "mask: size differs from the images", "");
  }
  Release release;
  return eval::Psnr(p, g, region);
}

template <double (*Metric)(const cv::Mat&, const cv::Mat&)>
double ImageMetric(const py::handle& pred, const py::handle& gt) {
  const cv::Mat p = ToImage8(pred, "pred"), g = ToImage8(gt, "gt");
  RequireSameSize(p, g);
  Release release;
  return Metric(p, g);
}

double Gmsd(const py::handle& pred, const py::handle& gt) {
  const cv::Mat p = ToImage8(pred, "pred"), g = ToImage8(gt, "gt");
  RequireSameSize(p, g);
  if (p.channels() != 3) throw ValueError("", "gmsd: needs (H, W, 3) RGB images", "");
  Release release;
  return eval::Gmsd(p, g);
}

geometry::AlignMode ModeFromText(const std::string& mode) { return geometry::ParseAlignMode(mode); }

void RequireSameRows(const MatX3d& a, const MatX3d& b) {
  if (a.rows() != b.rows())
    throw ValueError("", fmt::format("src/pred has {} points, dst/gt has {}: rows must correspond", a.rows(), b.rows()),
                     "");
}

py::tuple Umeyama(const py::handle& src, const py::handle& dst, const std::string& mode) {
  const MatX3d s = ToPoints(src, "src"), d = ToPoints(dst, "dst");
  RequireSameRows(s, d);
  const geometry::AlignMode m = ModeFromText(mode);
  geometry::Similarity t;
  {
    Release release;
    t = geometry::Umeyama(s, d, m);
  }
  return py::make_tuple(t.scale, FromMatrix(t.rotation), py::array_t<double>(3, t.translation.data()));
}

py::object PaMpjpe(const py::handle& pred, const py::handle& gt) {
  const py::array p = py::array::ensure(pred), g = py::array::ensure(gt);
  if (!p || !g) throw ValueError("", "pa_mpjpe: pred and gt must be numpy arrays", "");
  if (p.ndim() == 3) {  // (T, J, 3): one value per frame
    if (g.ndim() != 3 || g.shape(0) != p.shape(0))
      throw ValueError("", "pa_mpjpe: pred is (T, J, 3), gt must be (T, J, 3) with the same T", "");
    py::array_t<double> out(p.shape(0));
    for (py::ssize_t t = 0; t < p.shape(0); ++t) out.mutable_at(t) = PaMpjpe(p[py::int_(t)], g[py::int_(t)]).cast<double>();
    return out;
  }
  const MatX3d a = ToPoints(pred, "pred"), b = ToPoints(gt, "gt");
  RequireSameRows(a, b);
  double error_mm = 0;
  {
    Release release;
    error_mm = eval::ProcrustesAlignedError(a, b);
  }
  return py::float_(error_mm);
}

py::dict TrajectoryErrors(const py::handle& pred, const py::handle& gt, const std::string& align, double fps) {
  const MatX3d p = ToPoints(pred, "pred"), g = ToPoints(gt, "gt");
  RequireSameRows(p, g);
  const geometry::AlignMode m = ModeFromText(align);
  eval::TrajectoryResult r;
  double jitter = 0;
  {
    Release release;
    r = eval::TrajectoryError(p, g, m);
    jitter = fps > 0 ? eval::Jitter(p, fps) : std::numeric_limits<double>::quiet_NaN();
  }
  py::dict d;
  d["rmse"] = r.stats.rmse;
  d["mean"] = r.stats.mean;
  d["median"] = r.stats.median;
  d["std"] = r.stats.std;
  d["min"] = r.stats.min;
  d["max"] = r.stats.max;
  d["sse"] = r.stats.sse;
  d["errors"] = py::array_t<double>(static_cast<py::ssize_t>(r.errors.size()), r.errors.data());
  d["scale"] = r.alignment.scale;
  d["rotation"] = FromMatrix(r.alignment.rotation);
  d["translation"] = py::array_t<double>(3, r.alignment.translation.data());
  d["jitter"] = jitter;
  return d;
}

}  // namespace

void RegisterKernels(py::module_& m) {
  m.def("set_num_threads", &SetNumThreads, arg("threads"),
        "Limits the worker threads of every paw4d kernel (TBB) to `threads`; 0 restores the default (all cores).\n"
        "Results do not depend on the thread count.");
  m.def("get_num_threads", &GetNumThreads, "Current maximum number of worker threads of the paw4d kernels.");
  m.def("fscore_thresholds", &eval::FscoreThresholds, "The protocol's F-score thresholds in metres: [0.01, 0.02, 0.05].");

  m.def("chamfer", &Chamfer, arg("pred"), arg("gt"), arg("thresholds") = eval::FscoreThresholds(),
        R"(Chamfer distance and F-scores between two point sets (exact nearest neighbours).

pred, gt: (N, 3) and (M, 3) points in metres (any real dtype; computed in float64), e.g. from
    sample_surface(). pred is the prediction, gt the ground truth.
thresholds: F-score thresholds in metres (default: the protocol's 0.01, 0.02, 0.05).

Returns a dict: accuracy = mean pred->gt distance [m], completeness = mean gt->pred distance [m],
chamfer = (accuracy + completeness) / 2 [m], chamfer_sq = mean d^2(pred->gt) + mean d^2(gt->pred)
(pytorch3d's convention) [m^2], thresholds [m], fscore (one per threshold, in [0, 1]).
The GIL is released while computing.)");
  m.def("fscore", &Fscore, arg("pred"), arg("gt"), arg("threshold") = 0.01,
        "F-score in [0, 1] at `threshold` metres between (N, 3) pred and (M, 3) gt points in metres:\n"
        "2PR/(P+R), P = share of pred points within threshold of gt (strictly closer), R = the converse.");
  m.def("sample_surface", &SampleSurface, arg("vertices"), arg("faces"), arg("count") = 10000, arg("seed") = 0,
        "Area-weighted uniform surface samples of a triangle mesh, as the protocol draws them (seeded\n"
        "std::mt19937_64). vertices (V, 3) metres, faces (F, 3) 0-based int indices. Returns (count, 3) float64 m.");
  m.def("iou3d", &Iou3d, arg("pred_vertices"), arg("pred_faces"), arg("gt_vertices"), arg("gt_faces"),
        arg("voxel_size") = 0.0, arg("voxel_rel") = 1.0 / 128.0,
        R"(Volumetric IoU of two triangle meshes in one frame on a shared voxel lattice (exact).

Vertices (V, 3) in metres, faces (F, 3) 0-based int indices. voxel_size in metres; 0 (default)
uses voxel_rel x the diagonal of the GT bounding box (protocol: 1/128). A voxel is occupied when
the winding number at its centre has |w| >= 1/2 (ray crossings for closed oriented meshes, the
generalised winding number otherwise).
Returns a dict: iou3d in [0, 1] (1 when both are empty), intersection and union (voxel counts),
voxel_size [m], pred_method / gt_method ("ray_crossing" | "winding_number" | "empty").)");
  m.def("iou", &MaskIou, arg("pred"), arg("gt"),
        "2-D silhouette IoU in [0, 1] of two (H, W) masks (bool or uint8, non-zero = foreground); 1 when both are "
        "empty.");
  m.def("psnr", &Psnr, arg("pred"), arg("gt"), arg("mask") = py::none(),
        "PSNR in dB = 10 log10(255^2 / MSE) of two uint8 images (H, W, 3) RGB or (H, W); MSE over all channels of\n"
        "the pixels where `mask` (H, W) is non-zero (every pixel when None). Capped at 100 dB (identical images);\n"
        "NaN when the mask is empty.");
  m.def("ssim", &ImageMetric<&eval::Ssim>, arg("pred"), arg("gt"),
        "SSIM (unitless, <= 1) of two uint8 images (H, W, 3) RGB or (H, W), identical to skimage\n"
        "structural_similarity(gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=255,\n"
        "channel_axis=-1) and piq.ssim: 11-tap Gaussian window, valid region, mean over channels. NaN when a side\n"
        "is shorter than 11 pixels.");
  m.def("ms_ssim", &ImageMetric<&eval::MsSsim>, arg("pred"), arg("gt"),
        "MS-SSIM (unitless) of two uint8 images as piq.multi_scale_ssim (5 scales, default weights). NaN when a\n"
        "side is <= 160 pixels.");
  m.def("gmsd", &Gmsd, arg("pred"), arg("gt"),
        "GMSD (unitless, lower is better) of two uint8 RGB images (H, W, 3) as piq.gmsd: std of the gradient\n"
        "magnitude similarity of the luminance Y = 0.299 R + 0.587 G + 0.114 B.");
  m.def("umeyama", &Umeyama, arg("src"), arg("dst"), arg("mode") = "sim3",
        R"(Least-squares alignment of src onto dst (Umeyama 1991), exactly as evo's umeyama_alignment.

src, dst: (N, 3) corresponding points (metres). mode: "sim3" (with scale), "se3" (rigid) or
"none" (identity). Returns (scale, rotation (3, 3), translation (3,) [m]) with
dst ~ scale * rotation @ src + translation.)");
  m.def("pa_mpjpe", &PaMpjpe, arg("pred"), arg("gt"),
        "PA-MPJPE in millimetres: scaled Procrustes (Umeyama sim3) of pred onto gt, then the mean joint distance\n"
        "x 1000. pred, gt: (J, 3) joints in metres -> float, or (T, J, 3) -> (T,) float64 array (one per frame).\n"
        "Also PA-MPVPE when given corresponding vertices.");
  m.def("trajectory_errors", &TrajectoryErrors, arg("pred"), arg("gt"), arg("align") = "sim3", arg("fps") = 0.0,
        R"(evo-style APE of a predicted trajectory (T, 3) against the GT (T, 3), metres.

align: "sim3" (default), "se3" or "none": Umeyama fitted on all frames, applied to pred.
Returns a dict: rmse, mean, median, std (population), min, max [m], sse [m^2], errors (T,) [m],
scale, rotation (3, 3), translation (3,) [m] of the alignment, and jitter [m/s^3] of pred
(mean third difference x fps^3; NaN unless fps > 0 and T >= 4).)");
}

}  // namespace paw4d::python
