#pragma once
// World-grounded motion metrics (docs/metrics.md, "World-grounded motion", protocol 1.1.0), as
// the human-motion field defines them in the evaluation code of WHAM (lib/eval/eval_utils.py:
// first_align_joints, global_align_joints, compute_jpe, compute_rte, compute_error_accel,
// compute_foot_sliding) and GVHMR (W2-MPJPE, WA-MPJPE on EMDB / RICH, 100-frame segments).
//
// Inputs are point tracks in the GT world frame (metres, Z up): `frames[i]` is the dataset frame
// index of row i (strictly increasing; frames may be missing with --allow-missing), and
// `pred[i]` / `gt[i]` are N×3 corresponding points of that frame (the same N every frame).
// Prediction first, ground truth second, everywhere. Every function is deterministic and pure.
#include <vector>

#include "core/types.h"

namespace paw4d::eval {

struct PointTrack {
  std::vector<int> frames;   // dataset frame indices, strictly increasing
  std::vector<MatX3d> pred;  // per frame N×3, prediction (any world for W/WA-MPJPE)
  std::vector<MatX3d> gt;    // per frame N×3, ground truth
  size_t size() const { return frames.size(); }
};

// Throws InternalError unless the track is consistent (sizes, equal N, increasing frames).
void CheckTrack(const PointTrack& track);

// Per-frame world joint errors (mm) over segments: the frames are cut into segments of
// `segment_length` dataset frames ([0, L), [L, 2L), ...; a shorter remainder is its own segment,
// as GVHMR's compute_global_metrics does); in each segment one Sim(3) (Umeyama, scale included,
// as WHAM's align_pcl) is fitted on the points of the segment's first `align_frames` rows
// (W-MPJPE: 2) or of all its rows (`align_frames` <= 0: WA-MPJPE), applied to the whole segment,
// and frame i's error is mean_j ‖aligned pred_ij − gt_ij‖ × 1000. Rows of a segment whose
// alignment set has fewer than 3 points or no spread get NaN (reported with a note).
std::vector<double> SegmentAlignedJointErrors(const PointTrack& track, int segment_length, int align_frames);

// Mean of the finite values; NaN when there is none.
double FiniteMean(const std::vector<double>& values);

// RTE (%), WHAM compute_rte: rigid SE(3) Umeyama (no scale) of the predicted root track onto the
// GT root track (N = 1 point per frame), then mean_t ‖aligned pred_t − gt_t‖ / D × 100 where D is
// the GT path length Σ ‖gt_{t+1} − gt_t‖ over consecutive rows. NaN for fewer than 3 frames or a
// GT path shorter than 1 mm (a static animal has no displacement to normalise by).
double RootTranslationError(const PointTrack& root);

// Acceleration error (m/s²), WHAM compute_error_accel with fps: for every three consecutive
// dataset frames (t−1, t, t+1 all present), mean over points of
// ‖(p_{t+1} − 2p_t + p_{t−1}) − (g_{t+1} − 2g_t + g_{t−1})‖ · fps², then mean over such t.
// NaN when no triple exists.
double AccelerationError(const PointTrack& track, double fps);

// Paw sliding (m/s). A GT paw is planted between consecutive frames t, t+1 when its GT height
// above its own lowest height in the sequence is ≤ `max_height_m` at t and its GT speed
// ‖g_{t+1} − g_t‖ · fps ≤ `max_speed_mps`; the metric is the mean, over planted (paw, t), of the
// predicted horizontal (x, y) speed ‖(p_{t+1} − p_t)_xy‖ · fps. A perfect prediction scores the GT's
// own residual sliding (≤ max_speed_mps). NaN when no paw is ever planted.
struct PlantedPaw {
  double max_height_m = 0.02;    // above the paw's lowest GT height in the sequence
  double max_speed_mps = 0.30;   // WHAM's 1 cm/frame at 30 fps
};
double PawSliding(const PointTrack& paws, double fps, const PlantedPaw& planted = {});

}  // namespace paw4d::eval
