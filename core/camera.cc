#include "core/camera.h"

#include <cmath>

#include <fmt/format.h>

#include "core/errors.h"
#include "core/limits.h"
#include "core/version.h"

namespace paw4d {

Mat3d Intrinsics::K() const {
  Mat3d K;
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return K;
}

Intrinsics Intrinsics::FromK(const Mat3d& K, int width, int height) {
  Intrinsics in{K(0, 0), K(1, 1), K(0, 2), K(1, 2), width, height};
  return in;
}

Intrinsics Intrinsics::FromFocal(double focal_px, int width, int height) {
  return Intrinsics{focal_px, focal_px, (width - 1) / 2.0, (height - 1) / 2.0, width, height};
}

Intrinsics Intrinsics::FromHorizontalFov(double fov_x_rad, int width, int height) {
  return FromFocal(0.5 * width / std::tan(0.5 * fov_x_rad), width, height);
}

Intrinsics Intrinsics::Resized(int new_width, int new_height) const {
  double sx = static_cast<double>(new_width) / width, sy = static_cast<double>(new_height) / height;
  return Intrinsics{fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5, new_width, new_height};
}

void Intrinsics::Check(const std::string& context) const {
  auto ok = [](double v) { return std::isfinite(v); };
  if (!(ok(fx) && ok(fy) && fx > 0 && fy > 0))
    throw ValueError(context, fmt::format("focal lengths must be positive and finite, got fx={} fy={}", fx, fy));
  if (!(ok(cx) && ok(cy))) throw ValueError(context, "principal point is not finite");
  if (width <= 0 || height <= 0)
    throw ValueError(context, fmt::format("image size must be positive, got {}x{}", width, height));
}

Vec3d Camera::CameraFromWorld(const Vec3d& x_in_world) const { return camera_from_world() * x_in_world; }

Vec2d Camera::ProjectFromCamera(const Vec3d& x) const {
  const Intrinsics& k = intrinsics;
  return {k.fx * x.x() / x.z() + k.cx, k.fy * x.y() / x.z() + k.cy};
}

Vec2d Camera::Project(const Vec3d& x_in_world) const { return ProjectFromCamera(CameraFromWorld(x_in_world)); }

Vec3d Camera::Unproject(const Vec2d& uv, double z) const {
  const Intrinsics& k = intrinsics;
  Vec3d x_in_camera((uv.x() - k.cx) / k.fx * z, (uv.y() - k.cy) / k.fy * z, z);
  return world_from_camera * x_in_camera;
}

Camera LookAt(const Vec3d& eye, const Vec3d& target, const Intrinsics& intrinsics, const Vec3d& up_in_world) {
  Vec3d forward = target - eye;  // camera +z
  if (!(forward.norm() > 1e-12)) throw ValueError("", "look-at: eye and target coincide");
  forward.normalize();
  Vec3d right = forward.cross(up_in_world);  // camera +x (image right)
  if (!(right.norm() > 1e-9)) throw ValueError("", "look-at: viewing direction is parallel to the up vector");
  right.normalize();
  Vec3d down = forward.cross(right);  // camera +y (image down)
  Camera camera;
  camera.intrinsics = intrinsics;
  Mat3d R;
  R.col(0) = right;
  R.col(1) = down;
  R.col(2) = forward;
  camera.world_from_camera.linear() = R;
  camera.world_from_camera.translation() = eye;
  return camera;
}

Mat3d OpenCvFromOpenGlCamera() { return Eigen::Vector3d(1, -1, -1).asDiagonal(); }

Isometry3d WorldFromOpenCvCameraFromOpenGl(const Mat4d& world_from_gl) {
  Isometry3d world_from_gl_iso;
  world_from_gl_iso.matrix() = world_from_gl;
  Isometry3d gl_from_cv = Isometry3d::Identity();
  gl_from_cv.linear() = OpenCvFromOpenGlCamera();  // its own inverse
  Isometry3d result = world_from_gl_iso * gl_from_cv;
  // Re-orthonormalise: Blender stores float32 matrices, possibly with scale 1 ± 1e-7.
  Eigen::JacobiSVD<Mat3d> svd(result.linear(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  result.linear() = svd.matrixU() * svd.matrixV().transpose();
  return result;
}

Mat4d WorldFromOpenGlCameraFromOpenCv(const Isometry3d& world_from_camera) {
  Isometry3d cv_from_gl = Isometry3d::Identity();
  cv_from_gl.linear() = OpenCvFromOpenGlCamera();
  return (world_from_camera * cv_from_gl).matrix();
}

// Blender's camera axes are OpenGL's (look down -Z, +Y up).
Isometry3d WorldFromOpenCvCameraFromBlender(const Mat4d& m) { return WorldFromOpenCvCameraFromOpenGl(m); }
Mat4d BlenderMatrixWorldFromOpenCv(const Isometry3d& c2w) { return WorldFromOpenGlCameraFromOpenCv(c2w); }

BlenderLens BlenderLensFromIntrinsics(const Intrinsics& k, double sensor_width_mm) {
  k.Check("blender camera");
  if (std::abs(k.fx - k.fy) > 1e-9 * k.fx)
    throw ValueError("", fmt::format("Blender cameras need square pixels, got fx={} fy={}", k.fx, k.fy));
  if (std::abs(k.cx - (k.width - 1) / 2.0) > 1e-9 || std::abs(k.cy - (k.height - 1) / 2.0) > 1e-9)
    throw ValueError("", "Blender cameras are rendered without lens shift: principal point must be centred");
  if (k.width < k.height)
    throw ValueError("", "portrait images need sensor_fit VERTICAL, which this converter does not model");
  return BlenderLens{k.fx / k.width * sensor_width_mm, sensor_width_mm};
}

Json CameraToJson(const Camera& camera) {
  const Intrinsics& k = camera.intrinsics;
  Json j;
  j["width"] = k.width;
  j["height"] = k.height;
  j["fx"] = k.fx;
  j["fy"] = k.fy;
  j["cx"] = k.cx;
  j["cy"] = k.cy;
  Json rows = Json::array();
  const Mat4d m = camera.world_from_camera.matrix();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  j["world_from_camera"] = rows;
  return j;
}

Camera CameraFromJson(const Json& j, const std::string& file) {
  Camera camera;
  Intrinsics& k = camera.intrinsics;
  k.width = JsonGet<int>(j, "width", file);
  k.height = JsonGet<int>(j, "height", file);
  k.fx = JsonGet<double>(j, "fx", file);
  k.fy = JsonGet<double>(j, "fy", file);
  k.cx = JsonGet<double>(j, "cx", file);
  k.cy = JsonGet<double>(j, "cy", file);
  k.Check(file);
  CheckCeiling(Ceiling::kImagePixels, static_cast<uint64_t>(k.width) * static_cast<uint64_t>(k.height), file,
               fmt::format("image size {}x{}", k.width, k.height), "pixels");
  auto rows = JsonGet<std::vector<std::vector<double>>>(j, "world_from_camera", file);
  if (rows.size() != 4) throw FormatError(file, "world_from_camera must be a 4x4 matrix");
  Mat4d m;
  for (int r = 0; r < 4; ++r) {
    if (rows[r].size() != 4) throw FormatError(file, "world_from_camera must be a 4x4 matrix");
    for (int c = 0; c < 4; ++c) {
      if (!std::isfinite(rows[r][c])) throw ValueError(file, "world_from_camera has a non-finite entry");
      m(r, c) = rows[r][c];
    }
  }
  Mat3d R = m.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Mat3d::Identity()).norm() > 1e-4 || R.determinant() < 0 ||
      (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw ValueError(file, "world_from_camera is not a rigid transform (rotation + translation)",
                     "store camera-to-world without scale; see docs/formats/cameras.md");
  Eigen::JacobiSVD<Mat3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  camera.world_from_camera.linear() = svd.matrixU() * svd.matrixV().transpose();
  camera.world_from_camera.translation() = m.topRightCorner<3, 1>();
  return camera;
}

Json CamerasToJson(const CameraSequence& cameras) {
  Json j;
  j["format"] = kCamerasFormat;
  j["format_version"] = kCamerasFormatVersion;
  j["convention"] = "opencv: x right, y down, z forward; world Z up";
  j["pixel_centers"] = "integer: pixel (0,0) is centred at (0,0); centred principal point = ((W-1)/2, (H-1)/2)";
  j["transform"] = "world_from_camera (camera-to-world), 4x4 row-major";
  j["units"] = "metres, pixels";
  Json frames = Json::array();
  for (const Camera& c : cameras.frames) frames.push_back(CameraToJson(c));
  j["frames"] = frames;
  return j;
}

CameraSequence CamerasFromJson(const Json& j, const std::string& file) {
  CheckManifest(j, kCamerasFormat, kCamerasFormatVersion, file);
  const Json& frames = j.contains("frames") ? j["frames"] : Json();
  if (!frames.is_array() || frames.empty()) throw FormatError(file, "'frames' must be a non-empty array");
  CheckCeiling(Ceiling::kFrames, frames.size(), file, "camera count", "frames");
  CameraSequence cameras;
  for (size_t i = 0; i < frames.size(); ++i)
    cameras.frames.push_back(CameraFromJson(frames[i], fmt::format("{} (frame {})", file, i)));
  return cameras;
}

void WriteCameras(const fs::path& path, const CameraSequence& cameras) { WriteJson(path, CamerasToJson(cameras)); }
CameraSequence ReadCameras(const fs::path& path) { return CamerasFromJson(ReadJson(path), path.string()); }

}  // namespace paw4d
