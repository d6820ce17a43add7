#pragma once
// Pinhole cameras in the OpenCV convention (x right, y down, z forward), see docs/conventions.md.
//
// - K in pixels. Integer pixel coordinates (u, v) are pixel centres: pixel (0, 0) covers
//   [-0.5, 0.5]², and a centred principal point is ((W-1)/2, (H-1)/2).
// - Transforms are named target_from_source: world_from_camera maps camera coordinates to world
//   coordinates (camera-to-world, "c2w"); camera_from_world is its inverse ("w2c", extrinsics).
// - World: right-handed, Z up, metres.
// Converters to and from Blender and OpenGL camera axes live here and nowhere else.
#include <vector>

#include "core/json_io.h"
#include "core/types.h"

namespace paw4d {

struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels
  int width = 0, height = 0;              // pixels

  Mat3d K() const;
  static Intrinsics FromK(const Mat3d& K, int width, int height);
  // Square pixels, principal point at the image centre ((W-1)/2, (H-1)/2).
  static Intrinsics FromFocal(double focal_px, int width, int height);
  // Focal length from a horizontal field of view (radians).
  static Intrinsics FromHorizontalFov(double fov_x_rad, int width, int height);
  // Same intrinsics for an image resized to (new_width, new_height): pixel centres map onto
  // pixel centres, i.e. u' + 0.5 = (u + 0.5) * new_width / width.
  Intrinsics Resized(int new_width, int new_height) const;
  // Throws ValueError unless focal lengths are positive and finite and the size is positive.
  void Check(const std::string& context = {}) const;
};

struct Camera {
  Intrinsics intrinsics;
  Isometry3d world_from_camera = Isometry3d::Identity();

  Isometry3d camera_from_world() const { return world_from_camera.inverse(); }
  Vec3d center_in_world() const { return world_from_camera.translation(); }

  // Point in world coordinates -> camera coordinates (OpenCV axes).
  Vec3d CameraFromWorld(const Vec3d& x_in_world) const;
  // Pixel (u, v) of a point given in world coordinates. Points behind the camera give
  // non-finite or meaningless results: check CameraFromWorld(x).z() > 0 first.
  Vec2d Project(const Vec3d& x_in_world) const;
  // Pixel of a point given in camera coordinates.
  Vec2d ProjectFromCamera(const Vec3d& x_in_camera) const;
  // World point at pixel (u, v) with planar depth z (metres along the optical axis).
  Vec3d Unproject(const Vec2d& uv, double depth_z) const;
};

// A camera at `eye` looking at `target`; the image's "up" direction is as close as possible to
// `up_in_world` (default +Z). Throws ValueError when eye == target or the view is parallel to up.
Camera LookAt(const Vec3d& eye, const Vec3d& target, const Intrinsics& intrinsics,
              const Vec3d& up_in_world = Vec3d::UnitZ());

// Camera-axes converters. Blender and OpenGL cameras look down -Z with +Y up; OpenCV cameras
// look down +Z with +Y down. Both differ from OpenCV by a rotation of 180° about the camera x
// axis: x_in_opencv = diag(1, -1, -1) · x_in_opengl.
Mat3d OpenCvFromOpenGlCamera();  // == OpenGlFromOpenCvCamera(), its own inverse
// Blender's camera object matrix_world (4×4, camera-to-world in Blender's camera axes) to
// world_from_camera in OpenCV axes, and back.
Isometry3d WorldFromOpenCvCameraFromBlender(const Mat4d& blender_matrix_world);
Mat4d BlenderMatrixWorldFromOpenCv(const Isometry3d& world_from_camera);
// Same for an OpenGL-convention camera-to-world matrix (nerfstudio, pytorch3d-style GL).
Isometry3d WorldFromOpenCvCameraFromOpenGl(const Mat4d& world_from_opengl_camera);
Mat4d WorldFromOpenGlCameraFromOpenCv(const Isometry3d& world_from_camera);

// Blender camera data for given intrinsics with sensor_fit HORIZONTAL: lens (mm) for a given
// sensor width (mm) so that fx = lens / sensor_width * W. Blender needs fx == fy and a centred
// principal point (no lens shift); Check throws ValueError otherwise.
struct BlenderLens {
  double lens_mm = 50, sensor_width_mm = 36;
};
BlenderLens BlenderLensFromIntrinsics(const Intrinsics& intrinsics, double sensor_width_mm = 36.0);

// cameras.json: per-frame cameras of one sequence (docs/formats/cameras.md). The file states its
// conventions ("convention": "opencv", "pixel_centers": "integer", "transform":
// "world_from_camera", "units": "metres").
struct CameraSequence {
  std::vector<Camera> frames;
};
Json CameraToJson(const Camera& camera);
Camera CameraFromJson(const Json& json, const std::string& file);
Json CamerasToJson(const CameraSequence& cameras);
CameraSequence CamerasFromJson(const Json& json, const std::string& file);
void WriteCameras(const fs::path& path, const CameraSequence& cameras);
CameraSequence ReadCameras(const fs::path& path);

}  // namespace paw4d
