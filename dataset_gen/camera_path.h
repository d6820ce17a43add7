#pragma once
// Camera paths of the three PAW4D camera modes, computed from the animal's world-space motion
// (metres, Z up). All cameras are OpenCV pinholes (core/camera.h) with square pixels and a
// centred principal point ((W-1)/2, (H-1)/2); one focal length for the whole sequence.
//
//   follow: looks at the Gaussian-smoothed centre of the animal's per-frame bounding box (plus a
//           sampled look-at offset) from a fixed direction (azimuth, elevation) and distance:
//           smoothed tracking. Plus Gaussian rotation/translation jitter per frame.
//   fixed:  one pose for the whole sequence, looking at the centre of the whole trajectory's
//           bounding box, plus the per-frame Gaussian jitter only.
//   orbit:  like follow, but the azimuth turns linearly by `orbit_angle_rad` from the first to
//           the last frame; no jitter.
//
// The distance starts at extent / (fill · 2 tan(fov_x / 2)) (extent: diagonal of the frame-0
// bounding box, or of the whole trajectory for fixed) and is enlarged by 5 % steps until the
// eight corners of every frame's bounding box project inside the image with a margin and lie in
// front of the camera: then, by convexity, every vertex of every frame is in view.
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/types.h"
#include "dataset_gen/plan.h"

namespace paw4d::gen {

struct CameraPathParams {
  CameraMode mode = CameraMode::kFollow;
  int width = 512, height = 512;  // pixels
  double fov_x_rad = 0.8;
  double azimuth_rad = 0;    // direction from the target to the camera, from world +x towards +y
  double elevation_rad = 0.3;
  double fill = 0.5;         // fraction of the image width the extent would cover at the start distance
  Vec2d target_offset = Vec2d::Zero();  // look-at offset in world xy, fraction of the extent
  double jitter_rotation_sigma_rad = 0;  // per axis
  double jitter_translation_sigma = 0;   // per axis, fraction of the distance
  double orbit_angle_rad = 0;
  double smoothing_s = 0.5;  // Gaussian sigma of the tracked position (seconds)
  double fps = 30;
  double margin = 0.04;      // fraction of min(W, H) kept free at the image border
  double near = 0.05;        // metres: every bounding-box corner is at least this far in front
  std::string jitter_key;    // jitter noise = HashNormal(jitter_key + frame + component)
};

struct CameraPath {
  CameraSequence cameras;
  std::vector<Vec3d> targets;  // look-at point per frame (before jitter), world
  std::vector<Isometry3d> base_poses;  // world_from_camera per frame before jitter
  double start_distance = 0, distance = 0;  // metres
  int enlargements = 0;
};

// Per-frame axis-aligned bounding boxes of the vertices (world).
struct FrameBox {
  Vec3d lo, hi;
  Vec3d center() const { return 0.5 * (lo + hi); }
};
std::vector<FrameBox> FrameBoxes(const std::vector<MatX3d>& frames_in_world);

// Throws ValueError when no distance up to 50× the start distance keeps the animal in view.
CameraPath ComputeCameraPath(const std::vector<FrameBox>& boxes, const CameraPathParams& params);

// Smallest distance (pixels) from a projected box corner to the image border over all frames
// (negative: outside), and whether every corner is in front of the camera by `near`.
struct ViewCheck {
  double min_border_px = 0;
  bool all_in_front = true;
  int worst_frame = -1;
};
ViewCheck CheckInView(const CameraSequence& cameras, const std::vector<FrameBox>& boxes, double near = 0.05);

// Gaussian smoothing of a per-frame trajectory (sigma in frames), odd reflection at the ends so
// that straight-line motion is unchanged.
std::vector<Vec3d> SmoothTrajectory(const std::vector<Vec3d>& points, double sigma_frames);

}  // namespace paw4d::gen
