#pragma once
// The loading half of the evaluator: a prediction directory and a dataset become the in-memory
// inputs of the pure scoring functions (eval/scoring.h). Every file check of the protocol lives
// here (coverage, shapes, sizes, the cameras rule of docs/formats/prediction.md); scoring never
// reads a file.
#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "eval/evaluate.h"
#include "formats/prediction.h"
#include "eval/scoring.h"
#include "eval/world_alignment.h"

namespace paw4d::eval {

using formats::DatasetManifest;
using formats::DatasetSequence;
using formats::PredictionManifest;

// The dataset a run scores and how it was found (docs/evaluation.md, "Which dataset").
struct DatasetChoice {
  fs::path path;
  std::string source;      // "--gt" | "prediction manifest" | "PAW4D_DATASET"
  bool hash_checked = false;  // the prediction records a manifest SHA-256 and it matched
  std::string note;           // set when --gt names a dataset other than the recorded one
};
// --gt when given; else the prediction manifest's "dataset.path" when that directory exists;
// else $PAW4D_DATASET. Without --gt the dataset manifest's SHA-256 must equal the recorded
// "dataset.manifest_sha256" (when recorded). Throws UsageError when no dataset is known and
// ValueError on a hash mismatch, each naming both paths and what to do.
DatasetChoice ResolveDataset(const fs::path& gt_dir, const PredictionManifest& prediction);

// Watertightness (MeshReport::watertight) is topological: it depends on the faces and the vertex
// count only. Frames whose mesh has the faces of the first validated frame of the sequence
// (the dataset's GT meshes share one topology; so do most predictions) reuse its answer instead
// of re-validating the mesh each frame; others are validated. Same values, any thread order.
class TopologyCache {
 public:
  bool Watertight(const Mesh& mesh);

 private:
  bool Same(const Mesh& mesh) const;
  std::mutex mutex_;
  std::atomic<bool> ready_{false};
  MatX3i faces_;  // written once, before ready_
  Eigen::Index num_vertices_ = -1;
  bool watertight_ = false;
};

// Everything of one sequence that is read once (cameras, joints, file lists) and the decisions
// of the protocol for it (evaluation camera, world placement, world alignment).
struct SequenceContext {
  const EvalOptions* options = nullptr;
  const PredictionManifest* pred = nullptr;
  DatasetSequence seq;
  fs::path gt_dir;            // DATASET/<seq>
  CameraSequence gt_cameras;
  std::optional<CameraSequence> pred_cameras;
  std::optional<NpyArray> gt_joints, pred_joints, pred_trajectory;
  // Their values as float64, converted once per sequence (not once per frame).
  std::vector<double> gt_joints_values, pred_joints_values, pred_trajectory_values;
  std::vector<fs::path> pred_mesh_paths;         // per frame; empty where missing (resolved once)
  std::unique_ptr<TopologyCache> gt_topology = std::make_unique<TopologyCache>();
  std::unique_ptr<TopologyCache> pred_topology = std::make_unique<TopologyCache>();
  std::vector<std::pair<int, int>> joint_pairs;  // (pred, gt)
  int pred_root = -1;                            // pred joint index matched to GT joint 0
  FrameAlign align = FrameAlign::kNone;          // resolved per-frame alignment
  bool world_placement = false;                  // trajectory and world metrics are defined
  bool in_gt_world = false;                      // the prediction's world is the GT world
  std::string trajectory_source;                 // root_joint | centroid | trajectory_npy | ""
  std::vector<int> frames;                       // frames to score (present)
  std::vector<int> missing;
  WorldAlignment world;                          // prediction world → GT world (LoadMotion)
  std::vector<MotionFrame> motion;               // per scored frame, prediction in its own world
  // Baked appearance (appearance == none): BGR 0..255 per vertex of the baking frame.
  MatXd baked_colors;
  Vec3d baked_mean = Vec3d::Constant(128);
  std::set<std::string> notes;

  // The camera that renders the prediction's stored vertices in frame t, and the map of those
  // vertices into the prediction's own world.
  Camera EvalCamera(int t) const;
  Isometry3d PredWorldFromMesh(int t) const;
};

// File checks, coverage, cameras, joints; the protocol's per-sequence decisions.
SequenceContext PrepareSequence(const EvalOptions& o, const PredictionManifest& pm, const DatasetManifest& dm,
                                const DatasetSequence& seq, FrameAlign align);

// Per scored frame, the motion points (reads meshes only for centroid trajectories), then the
// sequence's world alignment (ctx->motion, ctx->world).
void LoadMotionAndAlignWorld(SequenceContext* ctx);

// Colours for appearance = none (docs/metrics.md, "The composite").
void BakeColors(SequenceContext* ctx);

// Frame t in memory, ready for ScoreFrame. `motion` is ctx.motion's entry of frame t (or null).
FrameInputs LoadFrame(const SequenceContext& ctx, int t, const MotionFrame* motion);

}  // namespace paw4d::eval
