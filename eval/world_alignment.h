#pragma once
// One Sim(3) per sequence from the prediction's world to the GT world (docs/metrics.md, "World
// alignment", protocol 1.1.0). A method that estimates its own cameras (MegaSaM, SLAM) lives in
// its own world: arbitrary origin, rotation and scale. Its 3-D and world metrics are computed
// after mapping it into the GT world with one similarity per sequence, never per frame, so that
// per-frame errors of its placement stay visible.
//
// Modes (`--world-align`):
//   none         identity (the prediction is in the GT world: it used the GT cameras);
//   cameras      Umeyama Sim(3) of the predicted camera centres onto the GT camera centres, all
//                scored frames (needs the prediction's cameras.json);
//   trajectory   Umeyama Sim(3) of the predicted root/centroid track onto the GT track;
//   first_frames Umeyama Sim(3) of the corresponding joints (else the root track) of the first
//                k scored frames only: the strict variant (later drift is never corrected);
//   auto         none for a prediction in the GT world, else cameras when the camera centres are
//                well conditioned, else trajectory when the track is, else the fallback.
// Conditioning of a point set (centred, N×3, RMS singular values σ1 ≥ σ2 ≥ σ3): usable when
// N ≥ 3, the GT set spreads (σ1 ≥ kMinSpreadM) and neither set is collinear (σ2 ≥ kMinPlanarity·σ1).
// Fallback (one frame, static camera and animal, collinear tracks — Umeyama is undetermined):
//   camera_pose  from every scored frame's camera pose: rotation = chordal L2 mean over frames
//                of R_gt,t · R_pred,tᵀ (projected onto SO(3) by SVD, det +1), scale = median over
//                frames of ‖gt root − gt camera centre‖ / ‖pred root − pred camera centre‖,
//                translation = least squares over all camera centres given rotation and scale;
//                needs the prediction's cameras; else the identity ("none") with a note.
// The chosen mode, the reason, the transform, its scale, the residual (RMS distance in metres of
// the aligned fitting points to theirs in the GT world) and the conditioning go into results.json.
#include <string>
#include <vector>

#include "core/types.h"
#include "geometry/similarity.h"

namespace paw4d::eval {

using geometry::Similarity;

enum class WorldAlign { kAuto, kNone, kCameras, kTrajectory, kFirstFrames };
WorldAlign ParseWorldAlign(const std::string& text);  // UsageError on an unknown name
const char* WorldAlignName(WorldAlign mode);          // "auto" | "none" | "cameras" | "trajectory" | "first_frames"

inline constexpr double kMinSpreadM = 0.05;     // GT RMS spread (m) for a well-conditioned fit
inline constexpr double kMinPlanarity = 0.05;   // σ2 / σ1 below this = collinear
inline constexpr int kDefaultAlignFrames = 10;  // k of first_frames

// What the alignment may use, per scored frame (rows correspond; prediction in its own world,
// GT in the GT world). Empty vectors = not available.
struct WorldAlignInputs {
  std::vector<Isometry3d> pred_world_from_camera, gt_world_from_camera;  // own cameras (or empty)
  MatX3d pred_track, gt_track;                   // root/centroid point per frame (or 0 rows)
  std::vector<MatX3d> pred_joints, gt_joints;    // corresponding joints per frame (or empty)
};

struct WorldAlignment {
  std::string requested;   // WorldAlignName of the option
  std::string used;        // "none" | "cameras" | "trajectory" | "first_frames" | "camera_pose"
  std::string reason;      // why this mode (auto's choice or a fallback), one sentence
  Similarity transform;    // gt_world_from_pred_world
  double residual_m = 0;   // RMS over the fitting points after the transform (NaN for none)
  double conditioning = 0; // min(σ2/σ1) over the two fitted sets (NaN when not fitted)
  int points = 0;          // fitting points
};

// σ2/σ1 of the centred point set, and σ1 (RMS, metres) in *spread; 0 when N < 2.
double Planarity(const MatX3d& points, double* spread = nullptr);

// Chooses and fits the sequence's world alignment. `in_gt_world`: the prediction says it is in
// the GT world (mesh_frame world with uses_gt_cameras), so auto gives none. Never throws on
// degenerate input: it falls back as documented above and says so in `reason`.
WorldAlignment AlignWorld(const WorldAlignInputs& in, WorldAlign mode, bool in_gt_world,
                          int align_frames = kDefaultAlignFrames);

}  // namespace paw4d::eval
