#pragma once
// Multi-frame reference shape (docs/reconstruction.md, "Multi-frame reference shape"): the depth
// of several frames, back-projected with each frame's camera, carried into the reference frame's
// pose through the fitted motion (inverse LBS at each point's nearest posed model vertex, then
// forward LBS of the reference pose), so that the instance shape is fitted to points seen from
// several sides instead of one partial view.
#include <string>
#include <vector>

#include "core/json_io.h"
#include "core/types.h"
#include "model/model.h"
#include "reconstruct/fitter.h"
#include "reconstruct/shape_stage.h"

namespace paw4d::recon {

struct ShapeFusionOptions {
  int frames = 6;              // frames fused (evenly spread over the sequence, the reference frame included); <= 1: off
  int stride = 2;              // back-projection stride (pixels, fitting resolution)
  double max_distance = 0.05;  // a point farther than this from the posed model is an outlier (metres)
  int max_points = 6000;       // fused points kept (evenly strided)
  void Check() const;          // ValueError naming the field
};

// Points of frame `from` (world, metres) carried into the pose of frame `to`: each point p takes
// its nearest posed vertex i of `from` (kd-tree), its rest-frame offset δ = A_i⁻¹ (p − x_i) with
// A_i = s·Σ_k w_ik·Rg_k (the vertex's LBS linear part), and lands at x'_i + A'_i δ of `to`.
// Points farther than `max_distance` from every vertex are dropped (counted in `rejected`).
MatX3d CarryPointsToPose(const model::ArticulatedModel& model, const model::ModelOutput& from,
                         const model::ModelOutput& to, const MatX3d& points, double max_distance, int* rejected);

struct FusedShape {
  ShapeResult shape;          // betas, offsets, params of the reference frame, refined vertices
  std::vector<int> frames;    // the frames whose depth was fused
  int points = 0, rejected = 0;
  Json report = Json::object();
};

// Fuses the depth of options.frames frames of `fit` (its observations, shape and the motion
// `params`, one per frame) into the pose of `reference_frame` and runs the shape stage's model
// fit (all vertices in both Chamfer directions: the points cover several sides) and ARAP on them,
// starting from the current betas at the reference frame's pose, offsets cleared. Frames without
// depth are skipped; throws ValueError (as CheckReferenceGeometry) when too few points remain.
FusedShape FuseReferenceShape(const SequenceFitInput& fit, const std::vector<FrameParams>& params, int reference_frame,
                              const ShapeFusionOptions& options, const ShapeStageOptions& shape_options = {});

}  // namespace paw4d::recon
