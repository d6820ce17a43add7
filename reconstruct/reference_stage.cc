// The reference stage of `paw4d-recon run` (see reference_stage.h).
#include "reconstruct/reference_stage.h"

#include <chrono>

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "core/image.h"
#include "core/log.h"

namespace paw4d::recon {
namespace {

using Clock = std::chrono::steady_clock;
double SecondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

cv::Mat MaskMat(const FrameObservation& obs) {  // CV_8U 0/255
  const Intrinsics& k = obs.camera.intrinsics;
  cv::Mat m(k.height, k.width, CV_8U);
  for (int q = 0; q < k.width * k.height; ++q) m.data[q] = obs.mask_binary[q] ? 255 : 0;
  return m;
}

cv::Mat DepthMat(const FrameObservation& obs) {  // CV_32F metres, 0 = unknown
  const Intrinsics& k = obs.camera.intrinsics;
  cv::Mat d(k.height, k.width, CV_32F);
  for (int q = 0; q < k.width * k.height; ++q) d.ptr<float>()[q] = static_cast<float>(obs.depth[q]);
  return d;
}

}  // namespace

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
    out[t] = ComputeDenseDescriptor(rgb);
  });
  return out;
}

ReferenceStageResult RunReferenceStage(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                       const SequenceInputs& in, const ReferenceStageOptions& o) {
  ReferenceStageResult res;
  res.betas = betas;
  Json& rep = res.report;
  rep["use_shape"] = o.use_shape;
  rep["use_rsc"] = o.use_rsc;
  if (!o.use_shape && !o.use_rsc) return res;
  const int t_count = static_cast<int>(in.frames.size());
  std::vector<cv::Mat> masks(t_count);
  for (int t = 0; t < t_count; ++t) masks[t] = MaskMat(in.frames[t]);
  int frame = o.frame;
  if (frame >= t_count)
    throw UsageError("--reference-frame", fmt::format("frame {} is outside [0, {})", frame, t_count), "pick an existing frame");
  if (frame < 0) frame = ChooseReferenceFrame(masks);
  const FrameObservation& ref = in.frames[frame];
  if (ref.depth.empty()) {
    LogWarning("{}: the reference frame {} has no depth (no dataset depth and no depth prior): no reference shape and no "
               "RSC; the motion stage uses the preset shape",
               in.name, frame);
    rep["skipped"] = "no depth in the reference frame";
    return res;
  }
  res.frame = frame;
  rep["frame"] = frame;

  // Shape stage on the reference frame's depth (metric, world frame).
  auto t0 = Clock::now();
  const ShapeResult shape = RunShapeStageOnDepth(model, betas, DepthMat(ref), masks[frame], ref.camera, o.stride, o.shape,
                                                 fmt::format("{} reference frame {} depth", in.name, frame));
  rep["shape"] = shape.report;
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
  rsc->frames = ComputeFrameDescriptors(in);
  rsc->masks = masks;
  rsc->options = o.rsc;
  FeatureBaker baker(model.num_vertices(), rsc->frames[frame].channels);
  baker.AddRenderedView(rsc->frames[frame], ref.camera, shape.refined_vertices, model.faces);
  FeatureBaker::Result baked = baker.Finish(o.rsc_vertices);
  rsc->vertices = std::move(baked.vertices);
  rsc->features = std::move(baked.features);
  rep["rsc"] = {{"bake_views", 1},
                {"bake_source", "reference frame"},
                {"vertices", rsc->vertices.size()},
                {"channels", rsc->features.cols()},
                {"radius_px", o.rsc.radius},
                {"eta", o.rsc.eta},
                {"tau", o.rsc.tau},
                {"seconds", SecondsSince(t0)}};
  if (rsc->vertices.empty()) {
    LogWarning("{}: no model vertex is visible in reference frame {}: RSC is off", in.name, frame);
    return res;
  }
  res.rsc = std::move(rsc);
  return res;
}

}  // namespace paw4d::recon
