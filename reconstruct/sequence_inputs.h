#pragma once
// The observations of one sequence for `paw4d-recon run` (docs/reconstruction.md, "Inputs and
// initialisation"): for every input the priors' one when the priors directory has it for the
// sequence, else the dataset's ground truth; frames at the fitting resolution.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "model/model.h"
#include "reconstruct/fitter.h"

namespace paw4d::recon {

// The world the fit runs in ("fit world") and the world of the inputs ("input world": the
// dataset's, or the prior cameras' own world): x_input = scale · rotation · x_fit. `scale` is the
// estimated world scale (input units per metre of the model at scale 1) and `rotation` brings the
// estimated ground normal to +Z and the reference camera's heading to +y (prior_world.h); with
// --metric-fit-world, metric Z-up inputs keep scale 1 and only turn about +Z.
struct InputWorld {
  double scale = 1.0;
  Mat3d rotation = Mat3d::Identity();
  bool IsIdentity() const { return scale == 1.0 && rotation == Mat3d::Identity(); }
  Vec3d ToInput(const Vec3d& x_fit) const { return scale * (rotation * x_fit); }
  Json ToJson() const;
};

// A pose prior in each frame's own OpenCV camera frame (AniMer+ style, docs/formats/priors.md).
struct CameraFramePose {
  MatX3d pose;         // J×3 axis-angle, row 0 = global orientation in the camera frame
  Vec3d translation;   // vertices_in_camera = Forward(betas, pose) + translation
  Intrinsics intrinsics;  // the camera the source assumed (the prior's K at its image size); width 0: unknown
};

// The camera-frame position of a point (the model's root) that the prior's source placed at
// `in_prior_camera` under its own intrinsics `prior` (e.g. AniMer's focal 1000/256 · max(W, H)),
// moved so that under `fit` (the fit's camera at the fit size) it projects to the same pixel at
// the same apparent size: depth × f_fit / f_prior (f = √(fx·fy)), then unprojected through `fit`.
// Both intrinsics are brought to the same image size first (Intrinsics::Resized). An unknown `prior`
// (width 0) or a point not in front of the camera (z ≤ 0 or NaN: no pixel, e.g. a frame the source
// did not detect, whose translation is zero) returns the point unchanged.
Vec3d SameImagePlacement(const Vec3d& in_prior_camera, const Intrinsics& prior, const Intrinsics& fit);

struct SequenceInputs {
  std::string name, species;
  int width = 0, height = 0;           // full image size
  std::vector<Camera> cameras;         // full-size cameras in the INPUT world (the prediction's cameras.json)
  std::vector<FrameObservation> frames;  // at fit resolution, cameras and depth in the FIT world
  std::vector<fs::path> rgb_files;
  bool has_pose_init = false;
  std::vector<FrameParams> pose_init;  // fit world, when has_pose_init (PlacePoseInit)
  std::vector<CameraFramePose> pose_init_camera;  // the prior as read, camera frames
  Eigen::VectorXd pose_init_betas;
  Json sources = Json::object();       // input -> where it came from
  bool uses_gt_cameras = true, uses_gt_masks = true, uses_gt_depth = false;
  bool cameras_metric = true;          // false: prior cameras of arbitrary scale
  bool cameras_z_up = true;            // false: prior cameras in their source's own world (not Z-up)
  bool depth_consistent = true;        // depth shares the cameras' scale (else it must be calibrated)
  InputWorld world;                    // fit world ↔ input world (prior_world.h PrepareFitWorld)
  fs::path prior_dir;                  // PRIORS/<seq> when the priors have this sequence
  Json priors = Json::object();        // its manifest entry ("features", "reference_mesh", ...)

  bool has_depth() const { return !frames.empty() && !frames[0].depth.empty(); }
};

struct SequenceInputOptions {
  fs::path priors;        // PRIORS dir, optional
  int fit_size = 256;     // longest image side used for fitting (pixels)
  double edge_eps = 0.01; // FitConfig::edge_eps (Sobel edges of the masks)
  void Check() const;     // ValueError naming the option (--fit-size, edge_eps)
};

// Reads meta.json, cameras, masks, depth and the pose prior of DATASET/SEQ (with the priors'
// inputs where present); the fit world is the input world (PrepareFitWorld may change it).
SequenceInputs LoadSequenceInputs(const fs::path& seq_dir, const SequenceInputOptions& options,
                                  const model::ArticulatedModel& model);

// Converts the camera-frame pose prior into the fit world with each frame's camera (Forward
// rotates about the rest root J0: world pose row 0 = log(R_wc R0), translation
// = R_wc p + t_wc − J0 with p = SameImagePlacement(J0 + transl, the prior's K, the fit camera's)).
void PlacePoseInit(SequenceInputs* in, const model::ArticulatedModel& model);

// The observation's mask as CV_8U 0/255 and its depth as CV_32F (0 = unknown), fit resolution.
cv::Mat ObservedMask(const FrameObservation& obs);
cv::Mat ObservedDepth(const FrameObservation& obs);

}  // namespace paw4d::recon
