#pragma once
// Generalised winding number (Jacobson et al. 2013; fast hierarchical evaluation after Barill
// et al. 2018, "Fast Winding Numbers for Soups and Clouds"). w(q) = Σ Ω_f(q) / 4π over the
// triangles, Ω_f the signed solid angle (Van Oosterom–Strackee). w ≈ 1 inside and 0 outside
// a closed, outward-oriented (counter-clockwise seen from outside) mesh, and degrades
// gracefully for open, non-manifold or self-intersecting meshes, where ray parity fails.
//
// Fast evaluation: a BVH over the triangles; a node whose distance from q exceeds
// beta × its radius contributes its second-order far-field expansion (area-weighted normal
// dipole N and its first moment D about the area centroid); leaves and near nodes use exact
// solid angles. Two accuracies: `Coarse` (beta = 2, |error| up to ~0.07 on a unit sphere of
// 1280 faces) and `Precise` (beta = 10, |error| < 2e-3 there). `Classify` decides |w| ≥ ½ with
// the coarse value and recomputes precisely whenever ||w_coarse| − ½| < 0.15, so the decision
// equals the precise one wherever the coarse error is below 0.15. (|w|: an inward-oriented
// closed mesh has w = −1 inside and counts as solid, as in the exact ray path of iou3d.cc.)
#include <cmath>
#include <vector>

#include "core/types.h"

namespace paw4d::geometry {

// Exact signed solid angle of triangle (a, b, c) seen from q, in steradians (−2π, 2π).
double TriangleSolidAngle(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& q);

// Brute force: Σ over all triangles. For tests.
double WindingNumberBrute(const MatX3d& vertices, const MatX3i& faces, const Vec3d& q);

class FastWindingNumber {
 public:
  FastWindingNumber(const MatX3d& vertices, const MatX3i& faces, double beta_coarse = 2.0, double beta_precise = 10.0);
  double Coarse(const Vec3d& q) const { return nodes_.empty() ? 0.0 : Eval(0, q, beta_coarse_ * beta_coarse_); }
  double Precise(const Vec3d& q) const { return nodes_.empty() ? 0.0 : Eval(0, q, beta_precise_ * beta_precise_); }
  // |w| ≥ ½ (inside, for outward- and inward-oriented meshes alike); `w` receives the signed
  // value used for the decision.
  bool Classify(const Vec3d& q, double* w) const {
    *w = Coarse(q);
    if (std::abs(std::abs(*w) - 0.5) < 0.15) *w = Precise(q);
    return std::abs(*w) >= 0.5;
  }

  // True when some triangle's bounding box overlaps the axis-aligned box [lo, hi].
  bool AnyTriangleBoxOverlaps(const Vec3d& lo, const Vec3d& hi) const;
  Vec3d bbox_min() const { return bbox_lo_; }
  Vec3d bbox_max() const { return bbox_hi_; }

 private:
  struct Node {
    Vec3d lo = Vec3d::Zero(), hi = Vec3d::Zero();  // bounding box
    Vec3d center = Vec3d::Zero();                  // area-weighted centroid
    Vec3d normal_sum = Vec3d::Zero();              // Σ a_f n_f (area vector)
    Mat3d moment = Mat3d::Zero();                  // Σ (p_f − center)(a_f n_f)ᵀ, p_f the triangle centroid
    double radius = 0;    // max distance from center to a vertex of its triangles
    int begin = 0, end = 0, left = -1, right = -1;
  };
  int Build(int begin, int end, std::vector<Vec3d>& centroids);
  double Eval(int node, const Vec3d& q, double beta2) const;
  bool Overlaps(int node, const Vec3d& lo, const Vec3d& hi) const;

  std::vector<Vec3d> a_, b_, c_;  // triangle corners, reordered
  std::vector<int> order_;
  std::vector<Node> nodes_;
  double beta_coarse_, beta_precise_;
  Vec3d bbox_lo_, bbox_hi_;
};

}  // namespace paw4d::geometry
