#pragma once
// Rigid and similarity alignment (docs/metrics.md, "Alignment", "PA-MPJPE", "Trajectory").
#include <string>
#include <vector>

#include "core/types.h"

namespace paw4d::eval {

// dst ≈ scale · rotation · src + translation.
struct Similarity {
  double scale = 1;
  Mat3d rotation = Mat3d::Identity();
  Vec3d translation = Vec3d::Zero();
  Vec3d Apply(const Vec3d& x) const { return scale * (rotation * x) + translation; }
  MatX3d Apply(const MatX3d& x) const;
};

enum class AlignMode { kNone, kSe3, kSim3 };
AlignMode ParseAlignMode(const std::string& text);  // "none" | "se3" | "sim3"; UsageError otherwise
const char* AlignModeName(AlignMode mode);

// Umeyama (1991) least-squares fit of `src` onto `dst` (#N×3 rows correspond), exactly as evo
// (evo.core.geometry.umeyama_alignment): σ²x = mean ‖x−μx‖², Σxy = mean (y−μy)(x−μx)ᵀ,
// SVD Σxy = U D Vᵀ, S = diag(1,1,−1) if det(U)det(V) < 0, R = U S Vᵀ,
// c = tr(D S)/σ²x (1 for se3), t = μy − c R μx. kNone gives the identity.
// Throws ValueError for fewer than 3 points (se3/sim3) or a degenerate source (σ²x = 0, sim3).
Similarity Umeyama(const MatX3d& src, const MatX3d& dst, AlignMode mode);

// Per-point Euclidean distances ‖T(src_i) − dst_i‖.
std::vector<double> PointErrors(const MatX3d& src, const MatX3d& dst, const Similarity& transform);

// PA-MPJPE / PA-MPVPE of one frame in millimetres: scaled Procrustes (Umeyama sim3) of the
// prediction onto the ground truth, then mean ‖s R x + t − y‖ × 1000.
double ProcrustesAlignedError(const MatX3d& pred, const MatX3d& gt);

// evo's APE statistics of translation errors (metres).
struct ErrorStats {
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0, sse = 0;
};
ErrorStats ComputeStats(const std::vector<double>& errors);  // std is the population std (numpy)

struct TrajectoryResult {
  Similarity alignment;  // applied to the prediction
  ErrorStats stats;
  std::vector<double> errors;
};
// Aligns the predicted positions (#T×3) onto the GT positions with `mode` (fitted on all
// frames), then evo-style statistics of ‖aligned_pred_t − gt_t‖.
TrajectoryResult TrajectoryError(const MatX3d& pred, const MatX3d& gt, AlignMode mode);

// Mean over t of ‖x_{t+3} − 3x_{t+2} + 3x_{t+1} − x_t‖ · fps³ (m/s³); needs ≥ 4 positions
// (returns NaN otherwise).
double Jitter(const MatX3d& positions, double fps);

}  // namespace paw4d::eval
