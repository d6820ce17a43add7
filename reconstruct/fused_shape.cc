#include "reconstruct/fused_shape.h"

#include <algorithm>
#include <chrono>

#include "core/errors.h"
#include "core/log.h"
#include "core/option_checks.h"
#include "geometry/kdtree.h"
#include "reconstruct/sequence_inputs.h"

namespace paw4d::recon {
namespace {

// Up to `count` frames with depth, evenly spread, the reference frame first.
std::vector<int> FusionFrames(const SequenceFitInput& fit, int reference_frame, int count) {
  const int t_count = static_cast<int>(fit.frames.size());
  std::vector<int> frames = {reference_frame};
  for (int k = 0; k < count && static_cast<int>(frames.size()) < count; ++k) {
    const int t = static_cast<int>(std::lround((k + 0.5) * t_count / count - 0.5));
    if (t >= 0 && t < t_count && std::find(frames.begin(), frames.end(), t) == frames.end() && !fit.frames[t].depth.empty())
      frames.push_back(t);
  }
  return frames;
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

MatX3d CarryPointsToPose(const model::ArticulatedModel& model, const model::ModelOutput& from,
                         const model::ModelOutput& to, const MatX3d& points, double max_distance, int* rejected) {
  PAW4D_CHECK(from.vertices.rows() == to.vertices.rows(), "the two poses have {} and {} vertices", from.vertices.rows(),
              to.vertices.rows());
  const geometry::KdTree3 tree(from.vertices);
  MatX3d out(points.rows(), 3);
  int kept = 0, dropped = 0;
  for (int p = 0; p < points.rows(); ++p) {
    const Vec3d x = points.row(p).transpose();
    double d2 = 0;
    const int i = tree.Nearest(x.data(), &d2);
    if (d2 > max_distance * max_distance) {
      ++dropped;
      continue;
    }
    const Vec3d rest_offset = VertexLinearPart(model, from, i).fullPivLu().solve(x - from.vertices.row(i).transpose());
    out.row(kept++) = (to.vertices.row(i).transpose() + VertexLinearPart(model, to, i) * rest_offset).transpose();
  }
  if (rejected) *rejected = dropped;
  return out.topRows(kept);
}

FusedShape FuseReferenceShape(const SequenceFitInput& fit, const std::vector<FrameParams>& params, int reference_frame,
                              const ShapeFusionOptions& o, const ShapeStageOptions& so) {
  o.Check();
  so.Check();
  PAW4D_CHECK(fit.model != nullptr && params.size() == fit.frames.size(), "{} parameters for {} frames", params.size(),
              fit.frames.size());
  const model::ArticulatedModel& model = *fit.model;
  const auto t0 = std::chrono::steady_clock::now();
  FusedShape res;
  res.frames = FusionFrames(fit, reference_frame, std::max(1, o.frames));
  // Points are carried on the surface the motion fit used, old instance offsets included, so the
  // nearest-vertex association sees the current shape. The model fit below starts without them
  // (chamfer_fit_start_m) and its new offsets replace the old ones.
  const model::ModelOutput reference_body = PoseModel(model, fit.betas, fit.scale, params[reference_frame], fit.offsets);
  std::vector<MatX3d> carried;
  Json per_frame = Json::array();
  for (int t : res.frames) {
    const FrameObservation& obs = fit.frames[t];
    const MatX3d world = BackProjectDepth(ObservedDepth(obs), ObservedMask(obs), obs.camera, o.stride);
    const model::ModelOutput body = PoseModel(model, fit.betas, fit.scale, params[t], fit.offsets);
    int rejected = 0;
    carried.push_back(CarryPointsToPose(model, body, reference_body, world, o.max_distance, &rejected));
    res.rejected += rejected;
    per_frame.push_back({{"frame", t}, {"points", world.rows()}, {"kept", carried.back().rows()}});
  }
  int total = 0;
  for (const auto& c : carried) total += static_cast<int>(c.rows());
  MatX3d fused(total, 3);
  int row = 0;
  for (const auto& c : carried) fused.middleRows(row, c.rows()) = c, row += static_cast<int>(c.rows());
  res.points = total;
  CheckReferenceGeometry(fused, "fused reference depth");
  const MatX3d target = SubsamplePoints(fused, o.max_points);

  // Model fit and ARAP on points that cover several sides: all vertices in both directions.
  ShapeFitOptions fo = so.fit;
  fo.use_view = false;
  if (model.units == "metres") fo.fit_scale = false;
  model::ModelParams init = model::ModelParams::Zero(model);
  init.betas = fit.betas;
  init.pose = params[reference_frame].pose;
  init.translation = params[reference_frame].translation;
  init.scale = fit.scale;
  const ShapeFitResult fitted = FitModelToPoints(model, init, target, fo);
  const model::ModelOutput f = model::Forward(model, fitted.params);
  ArapOptions ao = so.arap;
  ao.use_view = false;
  res.shape.params = fitted.params;
  res.shape.betas = fitted.params.betas;
  res.shape.refined_vertices = so.refine ? ArapRefine(f.vertices, model.faces, target, ao) : f.vertices;
  res.shape.offsets = RestOffsetsFromPosed(model, f, res.shape.refined_vertices);
  const double keep = fo.keep;
  res.report = {{"frames", per_frame},
                {"points", total},
                {"used_points", target.rows()},
                {"rejected_points", res.rejected},
                {"max_distance_m", o.max_distance},
                {"chamfer_initial_m", TrimmedChamfer(PosedWithOffsets(model, init, fit.offsets), target, keep)},
                {"chamfer_fit_start_m", fitted.chamfer_before},  // the fit starts without the old offsets
                {"chamfer_fit_m", fitted.chamfer_after},
                {"chamfer_arap_m", TrimmedChamfer(res.shape.refined_vertices, target, keep)},
                {"seconds", SecondsSince(t0)}};
  res.shape.report = res.report;
  LogInfo("fused reference shape: {} frames, {} points ({} outliers), chamfer {:.4f} (fit start without the offsets {:.4f}) → fit {:.4f} → ARAP {:.4f} m",
          res.frames.size(), total, res.rejected, res.report["chamfer_initial_m"].get<double>(), fitted.chamfer_before,
          fitted.chamfer_after, res.report["chamfer_arap_m"].get<double>());
  return res;
}

void ShapeFusionOptions::Check() const {
  // frames <= 1 switches the fusion off (--shape-frames 1); any count is valid.
  RequireAtLeast("ShapeFusionOptions.stride (pixels)", stride, 1);
  RequirePositive("ShapeFusionOptions.max_distance (metres)", max_distance);
  RequireAtLeast("ShapeFusionOptions.max_points", max_points, 3);
}

}  // namespace paw4d::recon
