#pragma once
// Point-set distances of surface samples (docs/metrics.md, "Chamfer" and "F-score").
//
// Protocol 1.0.0: `samples` points per mesh (default 10,000), drawn area-weighted and uniformly
// inside each triangle by geometry::SampleSurface with the seed DeriveSeed gives the frame;
// distances are Euclidean, metres.
//   accuracy     = mean over prediction samples of the distance to the nearest GT sample
//   completeness = mean over GT samples of the distance to the nearest prediction sample
//   chamfer      = ½ (accuracy + completeness)                      [m]
//   chamfer_sq   = mean d²(pred→gt) + mean d²(gt→pred)  (pytorch3d) [m²]
//   F-score@τ    = 2PR/(P+R), P = share of pred samples within τ of GT, R = the converse
#include <cstdint>
#include <string_view>
#include <vector>

#include "core/types.h"

namespace paw4d::eval {

// Seed for one (sequence, frame, side) so that every frame gets independent samples that do not
// depend on the evaluation order: SplitMix64 of the inputs.
uint64_t DeriveSeed(uint64_t seed, const std::string_view& sequence, int frame, int side);

struct ChamferResult {
  double accuracy = 0, completeness = 0, chamfer = 0, chamfer_sq = 0;
  std::vector<double> thresholds;  // metres
  std::vector<double> fscore;      // one per threshold
};

// `pred` and `gt` sample sets #N×3 in one frame (metres). Exact nearest neighbours (PointGrid3).
ChamferResult ChamferFromSamples(const MatX3d& pred, const MatX3d& gt, const std::vector<double>& thresholds);
// Same from given nearest squared distances (pred→gt and gt→pred).
ChamferResult ChamferFromDistances(const std::vector<double>& pred_to_gt_d2, const std::vector<double>& gt_to_pred_d2,
                                   const std::vector<double>& thresholds);

}  // namespace paw4d::eval
