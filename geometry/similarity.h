#pragma once
// Similarity transforms and their least-squares fit to corresponding points (Umeyama 1991).
// Used by the evaluator's alignment protocol (docs/metrics.md, "Alignment", "PA-MPJPE",
// "Trajectory"), by ICP and by the reconstruction's shape stage.
#include <string>
#include <vector>

#include "core/types.h"

namespace paw4d::geometry {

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

}  // namespace paw4d::geometry
