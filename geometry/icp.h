#pragma once
// Multi-start similarity ICP (docs/metrics.md, "Alignment for 3D metrics"): for camera-frame or
// scale-free predictions, each frame's prediction samples are aligned onto the GT samples by
// a similarity transform before IoU3D / Chamfer.
//
// 1. Starts: the prediction centred on the GT centroid, scaled by the ratio of RMS radii,
//    rotated by each of the 24 rotations of the cube (identity first).
// 2. Each start runs symmetric ICP on the first `coarse_points` samples (samples are i.i.d., so
//    that is a random subset): nearest neighbours pred→GT and GT→pred, one Umeyama sim3 fit on
//    both sets of pairs per iteration, at most `coarse_iterations` iterations.
// 3. The start with the lowest symmetric mean distance (ties: lower start index) is refined on
//    all samples for `fine_iterations` iterations.
#include "core/types.h"
#include "geometry/similarity.h"

namespace paw4d::geometry {

struct IcpOptions {
  int coarse_points = 1000;
  int coarse_iterations = 25;
  int fine_iterations = 20;
  bool with_scale = true;  // sim3; false = se3
  void Check() const;      // ValueError naming the field
};

struct IcpResult {
  Similarity transform;  // gt_frame_from_pred_frame
  double residual = 0;   // symmetric mean nearest distance after alignment (m)
  int best_start = 0;
};

// `pred` and `gt` samples (#N×3, metres). Deterministic (single-threaded per call).
IcpResult AlignSimilarityIcp(const MatX3d& pred, const MatX3d& gt, const IcpOptions& options = {});

// The 24 proper rotations mapping coordinate axes onto coordinate axes (identity first).
std::vector<Mat3d> CubeRotations();

}  // namespace paw4d::geometry
