#pragma once
// The pure scoring functions of the protocol (docs/metrics.md, 1.1.0) over in-memory data, in
// the spirit of evo's ape(traj_ref, traj_est, ...): no file is read here. Evaluate()
// (eval/evaluate.h) loads a prediction directory and a dataset into these structs
// (eval/loading.h); code and the Python package can fill them directly.
//
//   FrameInputs in = ...;                 // one frame: GT and prediction, resolved frames
//   FrameScore s = ScoreFrame(in, {});    // 2-D, 3-D geometry and pose metrics
//   std::vector<MotionFrame> motion = ...;  // per frame, root point and joints
//   MotionScore m = ScoreMotion(motion, world, fps, {});  // trajectory and world metrics
#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/mesh.h"
#include "eval/alignment.h"
#include "eval/evaluate.h"
#include "eval/mesh_diagnostics.h"
#include "eval/world_alignment.h"

namespace paw4d::eval {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One metric of results.json ("metrics" list), in column order.
struct MetricDef {
  const char* name;
  const char* direction;  // "higher" | "lower"
  const char* unit;       // "" | "dB" | "m" | "m^2" | "mm" | "m/s^3" | "%" | "m/s^2" | "m/s"
  const char* group;
  const char* column;     // paper column or nullptr
  bool frame_level;       // computed per frame (else once per sequence)
};
const std::vector<MetricDef>& Metrics();
int MetricIndex(const std::string& name);  // InternalError for an unknown name
int NumMetrics();

// The colour that fills the GT animal's pixels the prediction leaves uncovered in the headline
// composite (BGR): a prediction that covers nothing is compared as a grey silhouette.
inline const cv::Vec3b kUncoveredFill{128, 128, 128};

// One frame, everything resolved by the caller. Frames: "GT world" = the dataset's world.
struct FrameInputs {
  int frame = 0;
  // Ground truth.
  Mesh gt_mesh;        // GT world
  cv::Mat gt_rgb;      // CV_8UC3 BGR, the dataset frame
  cv::Mat gt_mask;     // CV_8UC1 0/255
  // Prediction.
  Mesh pred_mesh;            // vertices as stored; rendered with eval_camera (faces, colours)
  Camera eval_camera;        // renders pred_mesh.vertices for the 2-D metrics
  MatX3d pred_in_gt_world;   // pred_mesh vertices in the GT world (mesh frame + world alignment)
  cv::Mat render;            // appearance "renders": 8-bit BGR or BGRA (alpha) at the GT size; else empty
  MatXd colors_bgr;          // otherwise: per-vertex BGR 0..255 (#V×3) rendered with eval_camera
  bool vertex_correspondence = false;  // pred vertex i ↔ GT vertex i (PA-MPVPE, --align se3/sim3)
  MatX3d pred_joints, gt_joints;       // corresponding joints (rows pair up; < 3 rows: no PA-MPJPE)
  bool pred_watertight = false, gt_watertight = false;  // topology (diagnostics only)
  uint64_t pred_seed = 0, gt_seed = 1;  // surface sampling seeds (DeriveSeed per frame and side)
  std::vector<std::string> notes;       // the loader's remarks, copied into FrameScore::notes
};

struct FrameScoring {
  FrameAlign align = FrameAlign::kNone;  // resolved (never kAuto)
  int samples = 10000;
  double voxel_rel = 1.0 / 128.0;
  double voxel_size = 0;  // > 0 overrides voxel_rel
};

struct FrameScore {
  int frame = 0;
  std::vector<double> values;  // NumMetrics(), NaN = not applicable
  double voxel_size = kNaN, icp_residual = kNaN;
  geometry::Similarity frame_alignment;  // applied to pred_in_gt_world before IoU3D / Chamfer (identity for none)
  PredictionMeshCheck pred_mesh_check;  // CGAL checks of the prediction as scored (diagnostics only)
  int pred_watertight = 0, gt_watertight = 0;
  int64_t winding_evaluated = 0, winding_ambiguous = 0;
  int pred_ray_crossing = 0, gt_ray_crossing = 0;  // IoU3D inside test: exact ray path (closed mesh)
  std::vector<std::string> notes;
};

// 2-D appearance, 3-D geometry and 3-D pose metrics of one frame. Throws FormatError when the
// inputs contradict the options (e.g. --align se3 without vertex correspondence).
FrameScore ScoreFrame(const FrameInputs& in, const FrameScoring& options);

// Per frame, the points the trajectory and world metrics use; prediction in its own world.
struct MotionFrame {
  int frame = 0;
  bool has_point = false;
  Vec3d pred_point = Vec3d::Zero(), gt_point = Vec3d::Zero();  // root joint / centroid / trajectory.npy
  MatX3d pred_joints, gt_joints;  // corresponding joints (rows pair up), may be empty
  MatX3d pred_paws, gt_paws;      // the four paws (SMAL feet), may be empty
};

struct MotionScoring {
  AlignMode traj_align = AlignMode::kSim3;  // evo alignment of traj_*
  int segment_length = 100;                  // W-/WA-MPJPE segments (frames)
  int first_align_frames = 2;                // W-MPJPE: Sim(3) on the first 2 frames of a segment
  double planted_height_m = 0.02, planted_speed_mps = 0.30;  // PawSliding thresholds
};

struct MotionScore {
  std::vector<std::pair<int, double>> values;  // (MetricIndex, value) of the sequence-level metrics
  std::vector<std::pair<int, int>> counts;     // (MetricIndex, frames that entered it)
  MatX3d trajectory_gt, trajectory_pred_aligned;  // for plots; 0 rows when no trajectory
  std::vector<std::string> notes;
};

// Trajectory (evo APE statistics, jitter) and world-grounded motion metrics (W-MPJPE,
// WA-MPJPE, RTE, acceleration error, paw sliding) of one sequence. The prediction is mapped into
// the GT world by `world` first (one Sim(3) per sequence).
MotionScore ScoreMotion(const std::vector<MotionFrame>& motion, const WorldAlignment& world, double fps,
                        const MotionScoring& options);

}  // namespace paw4d::eval
