// The reference stage of `paw4d-recon run` (see reference_stage.h).
#include "reconstruct/reference_stage.h"

#include <chrono>
#include <numbers>

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "core/option_checks.h"
#include "core/raster.h"
#include "reconstruct/imported_features.h"
#include "geometry/kdtree.h"
#include "core/image.h"
#include "core/log.h"

namespace paw4d::recon {
namespace {

double BoundingBoxDiagonalOf(const MatX3d& v) { return (v.colwise().maxCoeff() - v.colwise().minCoeff()).norm(); }

using Clock = std::chrono::steady_clock;
double SecondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Unlit render of the mesh's vertex colours (linear RGB → sRGB 8-bit BGR) over grey; `mask`
// receives its coverage.
cv::Mat RenderVertexColours(const Camera& camera, const Mesh& mesh, cv::Mat* mask) {
  const RasterResult r = Rasterize(camera, mesh.vertices, mesh.faces);
  MatXd srgb(mesh.colors.rows(), 3);
  for (int i = 0; i < mesh.colors.rows(); ++i)
    for (int c = 0; c < 3; ++c) {  // BGR order for OpenCV
      const double l = std::clamp(mesh.colors(i, 2 - c), 0.0, 1.0);
      srgb(i, c) = l <= 0.0031308 ? 12.92 * l : 1.055 * std::pow(l, 1 / 2.4) - 0.055;
    }
  const cv::Mat colour = InterpolateVertexAttribute(r, mesh.faces, srgb);
  *mask = r.Mask();
  cv::Mat img(r.depth.size(), CV_8UC3, cv::Scalar(128, 128, 128));
  for (int v = 0; v < img.rows; ++v)
    for (int u = 0; u < img.cols; ++u)
      if (r.face_id.at<int32_t>(v, u) >= 0) {
        const cv::Vec3f c = colour.at<cv::Vec3f>(v, u);
        img.at<cv::Vec3b>(v, u) = cv::Vec3b(cv::saturate_cast<uint8_t>(255 * c[0]), cv::saturate_cast<uint8_t>(255 * c[1]),
                                            cv::saturate_cast<uint8_t>(255 * c[2]));
      }
  return img;
}

}  // namespace

FeatureBaker::Result BakeFromReferenceMesh(const Mesh& mesh, const MatX3d& model_vertices, const Intrinsics& intrinsics,
                                           int views, double max_distance, int max_vertices) {
  if (mesh.colors.rows() != mesh.vertices.rows() || mesh.vertices.rows() == 0)
    throw ValueError("reference mesh", "RSC baking needs per-vertex colours", "import it with `paw4d-import prior hunyuan3d`");
  const Vec3d lo = mesh.vertices.colwise().minCoeff().transpose(), hi = mesh.vertices.colwise().maxCoeff().transpose();
  const Vec3d centre = 0.5 * (lo + hi);
  const double radius = 0.5 * (hi - lo).norm();
  const double focal = std::min(intrinsics.fx, intrinsics.fy);
  const double half_size = 0.5 * std::min(intrinsics.width, intrinsics.height);
  const double distance = radius * (focal / (0.9 * half_size)) + radius;  // the bounding sphere fills 90 %
  const double elevation = 20.0 * std::numbers::pi / 180.0;
  std::vector<DescriptorImage> descs(views);
  std::vector<Camera> cams(views);
  for (int k = 0; k < views; ++k) {
    const double az = 2 * std::numbers::pi * k / views;
    const Vec3d eye = centre + distance * Vec3d(std::cos(elevation) * std::cos(az), std::cos(elevation) * std::sin(az),
                                                std::sin(elevation));
    cams[k] = LookAt(eye, centre, intrinsics);  // the toolkit's canonical axes: z up
  }
  tbb::parallel_for(0, views, [&](int k) {
    cv::Mat mask;
    const cv::Mat render = RenderVertexColours(cams[k], mesh, &mask);
    descs[k] = ComputeDenseDescriptor(render, mask);
  });
  FeatureBaker baker(static_cast<int>(mesh.vertices.rows()), descs.empty() ? 0 : descs[0].channels);
  for (int k = 0; k < views; ++k) baker.AddRenderedView(descs[k], cams[k], mesh.vertices, mesh.faces);
  const FeatureBaker::Result on_mesh = baker.Finish(0);
  FeatureBaker::Result out;
  if (on_mesh.vertices.empty()) return out;
  MatX3d seen(on_mesh.vertices.size(), 3);
  for (size_t i = 0; i < on_mesh.vertices.size(); ++i) seen.row(i) = mesh.vertices.row(on_mesh.vertices[i]);
  const geometry::KdTree3 tree(seen);
  std::vector<int> ids, nearest;
  for (int i = 0; i < model_vertices.rows(); ++i) {
    const Vec3d q = model_vertices.row(i).transpose();
    double d2 = 0;
    const int j = tree.Nearest(q.data(), &d2);
    if (d2 <= max_distance * max_distance) ids.push_back(i), nearest.push_back(j);
  }
  const size_t n = max_vertices > 0 ? std::min<size_t>(ids.size(), static_cast<size_t>(max_vertices)) : ids.size();
  out.features.resize(static_cast<Eigen::Index>(n), on_mesh.features.cols());
  for (size_t k = 0; k < n; ++k) {
    const size_t pick = k * ids.size() / n;  // evenly strided, ascending
    out.vertices.push_back(ids[pick]);
    out.features.row(k) = on_mesh.features.row(nearest[pick]);
  }
  return out;
}

std::vector<DescriptorImage> ComputeFrameDescriptors(const SequenceInputs& in) {
  const int t_count = static_cast<int>(in.frames.size());
  if (static_cast<int>(in.rgb_files.size()) != t_count)
    throw ValueError(in.name, fmt::format("{} RGB frames for {} observations", in.rgb_files.size(), t_count),
                     "the RSC descriptors need the sequence's rgb/ frames");
  std::vector<DescriptorImage> out(t_count);
  tbb::parallel_for(0, t_count, [&](int t) {
    const Intrinsics& k = in.frames[t].camera.intrinsics;
    cv::Mat rgb = ReadImage(in.rgb_files[t]);
    if (rgb.channels() == 4) cv::cvtColor(rgb, rgb, cv::COLOR_BGRA2BGR);
    if (rgb.depth() != CV_8U)
      throw FormatError(in.rgb_files[t].string(), "expected an 8-bit RGB frame", "export 8-bit PNG frames");
    if (rgb.cols != k.width || rgb.rows != k.height) cv::resize(rgb, rgb, cv::Size(k.width, k.height), 0, 0, cv::INTER_AREA);
    out[t] = ComputeDenseDescriptor(rgb, ObservedMask(in.frames[t]));
  });
  return out;
}

namespace {

// The imported feature maps (priors `features`, e.g. DINO) when there are any, else the built-in
// descriptor; `report` gets which, and `options->tau` the temperature for that kind.
std::vector<DescriptorImage> FrameDescriptors(const SequenceInputs& in, int reference_frame, const ReferenceStageOptions& o,
                                              RscOptions* options, Json* report) {
  if (in.priors.is_object() && in.priors.contains("features")) {
    Json feat_report;
    auto frames = LoadImportedDescriptors(in, reference_frame, ImportedFeatureOptions{}, &feat_report);
    (*report)["features"] = feat_report;
    options->tau = o.imported_tau;
    return frames;
  }
  (*report)["features"] = {{"source", "built-in descriptor"}};
  return ComputeFrameDescriptors(in);
}

// The reference-mesh branch of RunReferenceStage (priors' reference_mesh, e.g. Hunyuan3D).
ReferenceStageResult RunWithReferenceMesh(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                          const SequenceInputs& in, const ReferenceStageOptions& o, int frame,
                                          const std::vector<cv::Mat>& masks, ReferenceStageResult res) {
  Json& rep = res.report;
  const fs::path file = in.prior_dir / in.priors["reference_mesh"].value("file", std::string("reference_mesh.ply"));
  const Mesh mesh = ReadMesh(file);
  CheckReferenceGeometry(mesh.vertices, file.string());
  auto t0 = Clock::now();
  ShapeStageOptions so = o.shape;
  so.align_scale = true;  // reference meshes are scale-free
  so.fit.use_view = so.arap.use_view = false;
  model::ModelParams init = model::ModelParams::Zero(model);
  init.betas = betas;
  const MatX3d v0 = model::Forward(model, init).vertices;
  init.translation = (mesh.vertices.colwise().mean() - v0.colwise().mean()).transpose();
  const ShapeResult shape = RunShapeStage(model, init, mesh.vertices, so);
  rep["shape"] = shape.report;
  rep["shape"]["reference"] = {{"kind", "reference_mesh"}, {"file", file.string()}};
  // Metric scale: the fitted shape (its reference pose, scale 1) aligned with sim3 onto the
  // reference frame's depth; without depth the model's own units stay.
  double metric_scale = 1.0;
  const FrameObservation& ref = in.frames[frame];
  if (!ref.depth.empty()) {
    const MatX3d points = BackProjectDepth(ObservedDepth(ref), masks[frame], ref.camera, o.stride);
    CheckReferenceGeometry(points, fmt::format("{} reference frame {} depth", in.name, frame));
    model::ModelParams unit = shape.params;
    unit.scale = 1.0;
    unit.translation.setZero();
    const RigidAlignment a = AlignMultiStart(PosedWithOffsets(model, unit, shape.offsets), points, true, so.icp_points, so.fit.keep);
    metric_scale = a.scale;
    rep["metric_scale"] = {{"source", "sim3 alignment onto the reference frame's depth"}, {"scale", a.scale},
                           {"trimmed_chamfer_m", a.trimmed_chamfer}};
  } else {
    rep["metric_scale"] = {{"source", "none (no depth): the model's own units"}, {"scale", 1.0}};
  }
  rep["shape_seconds"] = SecondsSince(t0);
  if (o.use_shape) {
    res.has_shape = true;
    res.betas = shape.betas;
    res.offsets = shape.offsets;
    res.scale = metric_scale;
  }
  if (!o.use_rsc) return res;
  if (mesh.colors.rows() != mesh.vertices.rows()) {
    LogWarning("{}: the reference mesh {} has no vertex colours: RSC is off", in.name, file.string());
    rep["rsc"] = {{"skipped", "reference mesh without colours"}};
    return res;
  }
  t0 = Clock::now();
  auto rsc = std::make_shared<RscInput>();
  rsc->options = o.rsc;
  // Renders of the mesh can only be described by the built-in descriptor (the network that made
  // imported feature maps is not here), so the frames must use it too.
  if (in.priors.contains("features"))
    LogWarning("{}: RSC features are baked from reference-mesh renders, which the imported feature maps cannot "
               "describe: the built-in descriptor is used for the frames",
               in.name);
  Json features_report{{"features", {{"source", "built-in descriptor"}}}};
  rsc->frames = ComputeFrameDescriptors(in);
  rsc->masks = masks;
  const double max_distance = 0.05 * BoundingBoxDiagonalOf(mesh.vertices);
  FeatureBaker::Result baked = BakeFromReferenceMesh(mesh, shape.refined_vertices, ref.camera.intrinsics, o.bake_views,
                                                     max_distance, o.rsc_vertices);
  rsc->vertices = std::move(baked.vertices);
  rsc->features = std::move(baked.features);
  rep["rsc"] = {{"bake_views", o.bake_views}, {"bake_source", "reference mesh renders"}, {"vertices", rsc->vertices.size()},
                {"channels", rsc->features.cols()}, {"radius_px", rsc->options.radius}, {"eta", rsc->options.eta},
                {"tau", rsc->options.tau}, {"features", features_report["features"]},
                {"seconds", SecondsSince(t0)}};
  if (rsc->vertices.empty()) {
    LogWarning("{}: no model vertex received a reference-mesh feature: RSC is off", in.name);
    return res;
  }
  res.rsc = std::move(rsc);
  return res;
}

}  // namespace

ReferenceStageResult RunReferenceStage(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                       const SequenceInputs& in, const ReferenceStageOptions& o) {
  o.Check();
  ReferenceStageResult res;
  res.betas = betas;
  Json& rep = res.report;
  rep["use_shape"] = o.use_shape;
  rep["use_rsc"] = o.use_rsc;
  if (!o.use_shape && !o.use_rsc) return res;
  const int t_count = static_cast<int>(in.frames.size());
  std::vector<cv::Mat> masks(t_count);
  for (int t = 0; t < t_count; ++t) masks[t] = ObservedMask(in.frames[t]);
  int frame = o.frame;
  if (frame >= t_count)
    throw UsageError("--reference-frame", fmt::format("frame {} is outside [0, {})", frame, t_count), "pick an existing frame");
  if (frame < 0) frame = ChooseReferenceFrame(masks);
  const FrameObservation& ref = in.frames[frame];
  res.frame = frame;
  rep["frame"] = frame;
  const bool has_mesh = o.use_reference_mesh && in.priors.contains("reference_mesh");
  if (has_mesh) return RunWithReferenceMesh(model, betas, in, o, frame, masks, std::move(res));
  if (ref.depth.empty()) {
    LogWarning("{}: the reference frame {} has no depth (no dataset depth and no depth prior) and there is no "
               "reference mesh: no reference shape and no RSC; the motion stage uses the preset shape",
               in.name, frame);
    rep["skipped"] = "no depth in the reference frame and no reference mesh";
    res.frame = -1;
    return res;
  }

  // Shape stage on the reference frame's depth (metric, world frame).
  auto t0 = Clock::now();
  const ShapeResult shape = RunShapeStageOnDepth(model, betas, ObservedDepth(ref), masks[frame], ref.camera, o.stride, o.shape,
                                                 fmt::format("{} reference frame {} depth", in.name, frame));
  rep["shape"] = shape.report;
  rep["shape"]["reference"] = {{"kind", "depth"}, {"frame", frame}};
  rep["shape_seconds"] = SecondsSince(t0);
  if (o.use_shape) {
    res.has_shape = true;
    res.betas = shape.betas;
    res.offsets = shape.offsets;
    res.scale = shape.params.scale;
  }
  if (!o.use_rsc) return res;

  // L_RSC inputs: per-frame descriptors; features baked from the reference frame with the model
  // as the shape stage placed it (its refined vertices: the best alignment with that image).
  t0 = Clock::now();
  auto rsc = std::make_shared<RscInput>();
  rsc->options = o.rsc;
  Json features_report;
  rsc->frames = FrameDescriptors(in, frame, o, &rsc->options, &features_report);
  rsc->masks = masks;
  FeatureBaker baker(model.num_vertices(), rsc->frames[frame].channels);
  baker.AddRenderedView(rsc->frames[frame], ref.camera, shape.refined_vertices, model.faces);
  FeatureBaker::Result baked = baker.Finish(o.rsc_vertices);
  rsc->vertices = std::move(baked.vertices);
  rsc->features = std::move(baked.features);
  rep["rsc"] = {{"bake_views", 1},
                {"bake_source", "reference frame"},
                {"vertices", rsc->vertices.size()},
                {"channels", rsc->features.cols()},
                {"radius_px", rsc->options.radius},
                {"eta", rsc->options.eta},
                {"tau", rsc->options.tau},
                {"features", features_report["features"]},
                {"seconds", SecondsSince(t0)}};
  if (rsc->vertices.empty()) {
    LogWarning("{}: no model vertex is visible in reference frame {}: RSC is off", in.name, frame);
    return res;
  }
  res.rsc = std::move(rsc);
  res.rsc_baked_on_frame = true;
  return res;
}

std::shared_ptr<const RscInput> RebakeRscOnFrame(const RscInput& rsc, const SequenceFitInput& fit, int frame,
                                                 const FrameParams& params, int max_vertices) {
  PAW4D_CHECK(frame >= 0 && frame < static_cast<int>(rsc.frames.size()), "frame {} outside the RSC input", frame);
  const model::ModelOutput body = PoseModel(*fit.model, fit.betas, fit.scale, params, fit.offsets);
  FeatureBaker baker(fit.model->num_vertices(), rsc.frames[frame].channels);
  baker.AddRenderedView(rsc.frames[frame], fit.frames[frame].camera, body.vertices, fit.model->faces);
  FeatureBaker::Result baked = baker.Finish(max_vertices);
  auto out = std::make_shared<RscInput>(rsc);
  out->vertices = std::move(baked.vertices);
  out->features = std::move(baked.features);
  return out;
}

void ReferenceStageOptions::Check() const {
  RequireAtLeast("--reference-frame", frame, -1, "-1 = automatic");
  RequireAtLeast("ReferenceStageOptions.stride (pixels)", stride, 1);
  RequireAtLeast("ReferenceStageOptions.rsc_vertices", rsc_vertices, 1);
  RequireAtLeast("ReferenceStageOptions.bake_views", bake_views, 1);
  RequirePositive("ReferenceStageOptions.imported_tau", imported_tau);
  rsc.Check();
  shape.Check();
}

}  // namespace paw4d::recon
