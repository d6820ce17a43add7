#pragma once
// Alignment-based metrics (docs/metrics.md, "PA-MPJPE", "Trajectory") over the similarity
// transforms and Umeyama fit of geometry/similarity.h.
#include <vector>

#include "core/types.h"
#include "geometry/similarity.h"

namespace paw4d::eval {

// PA-MPJPE / PA-MPVPE of one frame in millimetres: scaled Procrustes (Umeyama sim3) of the
// prediction onto the ground truth, then mean ‖s R x + t − y‖ × 1000.
double ProcrustesAlignedError(const MatX3d& pred, const MatX3d& gt);

// evo's APE statistics of translation errors (metres).
struct ErrorStats {
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0, sse = 0;
};
ErrorStats ComputeStats(const std::vector<double>& errors);  // std is the population std (numpy)

struct TrajectoryResult {
  geometry::Similarity alignment;  // applied to the prediction
  ErrorStats stats;
  std::vector<double> errors;
};
// Aligns the predicted positions (#T×3) onto the GT positions with `mode` (fitted on all
// frames), then evo-style statistics of ‖aligned_pred_t − gt_t‖.
TrajectoryResult TrajectoryError(const MatX3d& pred, const MatX3d& gt, geometry::AlignMode mode);

// Mean over t of ‖x_{t+3} − 3x_{t+2} + 3x_{t+1} − x_t‖ · fps³ (m/s³); needs ≥ 4 positions
// (returns NaN otherwise).
double Jitter(const MatX3d& positions, double fps);

}  // namespace paw4d::eval
