// Camera conventions: OpenCV pinhole, integer pixel centres, target_from_source transforms,
// Blender/OpenGL converters, cameras.json.
#include "core/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "core/errors.h"
#include "core/version.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::TempDir;

Mat3d RotationXYZ(double rx, double ry, double rz) {  // Blender's rotation_euler 'XYZ': Rz Ry Rx
  return (Eigen::AngleAxisd(rz, Vec3d::UnitZ()) * Eigen::AngleAxisd(ry, Vec3d::UnitY()) *
          Eigen::AngleAxisd(rx, Vec3d::UnitX()))
      .toRotationMatrix();
}

TEST(Camera, ProjectUnprojectRoundTrip) {
  const Intrinsics k{500, 480, 320.5, 239.25, 640, 480};
  const Camera camera = LookAt(Vec3d(2, -3, 1.5), Vec3d(0.1, 0.2, 0.3), k);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> pix(0, 640), depth(0.5, 20);
  for (int i = 0; i < 100; ++i) {
    const Vec2d uv(pix(rng), pix(rng) * 0.75);
    const double z = depth(rng);
    const Vec3d x = camera.Unproject(uv, z);
    EXPECT_LT((camera.Project(x) - uv).norm(), 1e-9);
    EXPECT_NEAR(camera.CameraFromWorld(x).z(), z, 1e-9);  // planar depth, not distance
  }
  // The principal point is where the optical axis lands.
  const Vec3d on_axis = camera.world_from_camera * Vec3d(0, 0, 7);
  EXPECT_LT((camera.Project(on_axis) - Vec2d(k.cx, k.cy)).norm(), 1e-9);
  EXPECT_LT((camera.ProjectFromCamera(Vec3d(1, 2, 4)) - Vec2d(500 * 0.25 + k.cx, 480 * 0.5 + k.cy)).norm(), 1e-12);
}

TEST(Camera, LookAtAxes) {
  const Intrinsics k = Intrinsics::FromFocal(100, 64, 48);
  const Vec3d eye(3, 4, 2), target(0, 0, 1);
  const Camera camera = LookAt(eye, target, k);
  const Mat3d R = camera.world_from_camera.linear();
  EXPECT_LT((R.transpose() * R - Mat3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_LT((R.col(2) - (target - eye).normalized()).norm(), 1e-12);  // z forward
  EXPECT_NEAR(R.col(0).z(), 0.0, 1e-12);                              // x right is horizontal
  EXPECT_LT(R.col(1).z(), 0.0);                                       // y down points down
  EXPECT_LT((camera.center_in_world() - eye).norm(), 1e-12);
  EXPECT_LT((camera.Project(target) - Vec2d(31.5, 23.5)).norm(), 1e-9);
  // A point above the target appears higher in the image (smaller v); one to the camera's
  // right appears to the right (larger u).
  EXPECT_LT(camera.Project(target + Vec3d(0, 0, 0.1)).y(), 23.5);
  EXPECT_GT(camera.Project(target + 0.1 * R.col(0)).x(), 31.5);
  EXPECT_THROW(LookAt(eye, eye, k), ValueError);
  EXPECT_THROW(LookAt(Vec3d(0, 0, 5), Vec3d(0, 0, 0), k), ValueError);  // looking along up
}

// A point in Blender's camera frame (looks down -Z, +Y up) projected the way Blender does it:
// sensor fit horizontal, fx = fy = lens / sensor_width * W, centred principal point.
Vec2d BlenderProject(const Mat4d& matrix_world, const Vec3d& x_in_world, double lens_mm, double sensor_mm, int W,
                     int H) {
  const Vec3d p = (matrix_world.inverse() * x_in_world.homogeneous()).head<3>();
  const double f = lens_mm / sensor_mm * W;
  const double depth = -p.z();                       // in front of a Blender camera: z < 0
  const double u = (W - 1) / 2.0 + f * p.x() / depth;  // +X is right
  const double v = (H - 1) / 2.0 - f * p.y() / depth;  // +Y is up, image rows go down
  return {u, v};
}

TEST(Camera, OpenCvProjectionAgreesWithTheBlenderAxisConverter) {
  const int W = 320, H = 240;
  const double lens = 35, sensor = 36;
  const Intrinsics k = Intrinsics::FromFocal(lens / sensor * W, W, H);
  const BlenderLens bl = BlenderLensFromIntrinsics(k, sensor);
  EXPECT_NEAR(bl.lens_mm, lens, 1e-12);

  // By hand: a Blender camera at (0, -5, 1) looking along world +Y, its up along world +Z.
  // Columns are the camera's local X, Y, Z in world coordinates; local -Z is the view.
  Mat4d m = Mat4d::Identity();
  m.block<3, 1>(0, 0) = Vec3d(1, 0, 0);
  m.block<3, 1>(0, 1) = Vec3d(0, 0, 1);
  m.block<3, 1>(0, 2) = Vec3d(0, -1, 0);
  m.block<3, 1>(0, 3) = Vec3d(0, -5, 1);
  Camera camera;
  camera.intrinsics = k;
  camera.world_from_camera = WorldFromOpenCvCameraFromBlender(m);
  // OpenCV axes of that camera: x right = +X, y down = -Z, z forward = +Y.
  const Mat3d R = camera.world_from_camera.linear();
  EXPECT_LT((R.col(0) - Vec3d(1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((R.col(1) - Vec3d(0, 0, -1)).norm(), 1e-12);
  EXPECT_LT((R.col(2) - Vec3d(0, 1, 0)).norm(), 1e-12);
  // A point up and to the right of the view centre lands up (smaller v) and right (larger u).
  const Vec2d uv = camera.Project(Vec3d(0.5, 0, 1.5));
  EXPECT_GT(uv.x(), (W - 1) / 2.0);
  EXPECT_LT(uv.y(), (H - 1) / 2.0);

  // General poses: OpenCV projection == Blender's projection of the same world point.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), pos(-3, 3);
  for (int trial = 0; trial < 20; ++trial) {
    Mat4d mw = Mat4d::Identity();
    mw.topLeftCorner<3, 3>() = RotationXYZ(angle(rng), angle(rng), angle(rng));
    mw.block<3, 1>(0, 3) = Vec3d(pos(rng), pos(rng), pos(rng));
    Camera c;
    c.intrinsics = k;
    c.world_from_camera = WorldFromOpenCvCameraFromBlender(mw);
    for (int i = 0; i < 10; ++i) {
      // A point in front of the Blender camera.
      const Vec3d p_b(pos(rng) * 0.3, pos(rng) * 0.3, -2 - std::abs(pos(rng)));
      const Vec3d x = (mw * p_b.homogeneous()).head<3>();
      EXPECT_GT(c.CameraFromWorld(x).z(), 0);
      EXPECT_NEAR(c.CameraFromWorld(x).z(), -p_b.z(), 1e-9);  // planar depth = Blender's Z pass
      EXPECT_LT((c.Project(x) - BlenderProject(mw, x, lens, sensor, W, H)).norm(), 1e-8);
    }
    // And back to the very matrix_world.
    EXPECT_LT((BlenderMatrixWorldFromOpenCv(c.world_from_camera) - mw).norm(), 1e-12);
  }
  // Blender's default camera (no rotation) looks down world -Z with image up = world +Y.
  Camera def;
  def.world_from_camera = WorldFromOpenCvCameraFromBlender(Mat4d::Identity());
  EXPECT_LT((def.world_from_camera.linear().col(2) - Vec3d(0, 0, -1)).norm(), 1e-12);
  EXPECT_LT((def.world_from_camera.linear().col(1) - Vec3d(0, -1, 0)).norm(), 1e-12);
}

TEST(Camera, OpenGlConverter) {
  const Mat3d flip = OpenCvFromOpenGlCamera();
  EXPECT_EQ(flip, Vec3d(1, -1, -1).asDiagonal().toDenseMatrix());
  EXPECT_EQ(flip * flip, Mat3d::Identity());
  const Camera camera = LookAt(Vec3d(1, 2, 3), Vec3d(0, 0, 0), Intrinsics::FromFocal(50, 64, 64));
  const Mat4d gl = WorldFromOpenGlCameraFromOpenCv(camera.world_from_camera);
  // The GL camera looks down its -Z: that is the OpenCV +z direction.
  EXPECT_LT((-gl.block<3, 1>(0, 2) - camera.world_from_camera.linear().col(2)).norm(), 1e-12);
  EXPECT_LT((WorldFromOpenCvCameraFromOpenGl(gl).matrix() - camera.world_from_camera.matrix()).norm(), 1e-12);
  // Slightly non-orthonormal float32 input (Blender) is re-orthonormalised.
  Mat4d noisy = gl;
  noisy.topLeftCorner<3, 3>() *= 1 + 1e-7;
  const Mat3d R = WorldFromOpenCvCameraFromOpenGl(noisy).linear();
  EXPECT_LT((R.transpose() * R - Mat3d::Identity()).norm(), 1e-12);
}

TEST(Camera, IntrinsicsResizedMapsPixelCentresOntoPixelCentres) {
  const Intrinsics k = Intrinsics::FromFocal(300, 640, 480);
  const Intrinsics half = k.Resized(320, 240);
  EXPECT_DOUBLE_EQ(half.cx, (320 - 1) / 2.0);  // centred stays centred
  EXPECT_DOUBLE_EQ(half.cy, (240 - 1) / 2.0);
  EXPECT_DOUBLE_EQ(half.fx, 150);
  // The same ray: u' + 0.5 = (u + 0.5) / 2. Pixel 0's left border (-0.5) stays the border.
  Camera a, b;
  a.intrinsics = k;
  b.intrinsics = half;
  const Vec3d x(0.3, -0.2, 2);
  const Vec2d ua = a.Project(x), ub = b.Project(x);
  EXPECT_NEAR(ub.x() + 0.5, (ua.x() + 0.5) * 0.5, 1e-12);
  EXPECT_NEAR(ub.y() + 0.5, (ua.y() + 0.5) * 0.5, 1e-12);
  const Intrinsics back = half.Resized(640, 480);
  EXPECT_NEAR(back.cx, k.cx, 1e-12);
  EXPECT_NEAR(back.fx, k.fx, 1e-12);
  const Intrinsics odd{400, 410, 100.25, 50.75, 256, 128};
  const Intrinsics r = odd.Resized(512, 64);
  EXPECT_DOUBLE_EQ(r.cx, (100.25 + 0.5) * 2 - 0.5);
  EXPECT_DOUBLE_EQ(r.cy, (50.75 + 0.5) * 0.5 - 0.5);
  // Field of view: the image's outer border (u = -0.5) sits at half the angle.
  const Intrinsics fov = Intrinsics::FromHorizontalFov(M_PI / 2, 200, 100);
  EXPECT_NEAR(fov.fx, 100, 1e-9);
  EXPECT_THROW(Intrinsics{}.Check("x"), ValueError);
  EXPECT_THROW((Intrinsics{100, -1, 0, 0, 10, 10}.Check("x")), ValueError);
  EXPECT_THROW((Intrinsics{100, 100, NAN, 0, 10, 10}.Check("x")), ValueError);
}

TEST(Camera, BlenderLensNeedsSquarePixelsAndCentredPrincipalPoint) {
  EXPECT_THROW(BlenderLensFromIntrinsics(Intrinsics{100, 101, 31.5, 23.5, 64, 48}), ValueError);
  EXPECT_THROW(BlenderLensFromIntrinsics(Intrinsics{100, 100, 32, 23.5, 64, 48}), ValueError);
  EXPECT_THROW(BlenderLensFromIntrinsics(Intrinsics::FromFocal(100, 48, 64)), ValueError);  // portrait
  const BlenderLens lens = BlenderLensFromIntrinsics(Intrinsics::FromFocal(100, 64, 48), 36);
  EXPECT_NEAR(lens.lens_mm / lens.sensor_width_mm * 64, 100, 1e-12);
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

TEST(Camera, CamerasJsonRoundTripAndErrors) {
  TempDir dir;
  CameraSequence seq;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> x(-5, 5);
  for (int i = 0; i < 3; ++i) {
    Intrinsics k{300 + x(rng), 300 + x(rng), 160 + x(rng), 120 + x(rng), 320, 240};
    seq.frames.push_back(LookAt(Vec3d(x(rng), x(rng), 3), Vec3d(x(rng) / 10, x(rng) / 10, 0), k));
  }
  WriteCameras(dir / "cameras.json", seq);
  const CameraSequence back = ReadCameras(dir / "cameras.json");
  ASSERT_EQ(back.frames.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const Intrinsics &a = seq.frames[i].intrinsics, &b = back.frames[i].intrinsics;
    EXPECT_EQ(a.fx, b.fx);
    EXPECT_EQ(a.cy, b.cy);
    EXPECT_EQ(a.width, b.width);
    EXPECT_LT((seq.frames[i].world_from_camera.matrix() - back.frames[i].world_from_camera.matrix()).norm(), 1e-14);
  }
  const Json j = ReadJson(dir / "cameras.json");
  EXPECT_EQ(j["format"], "paw4d.cameras");
  EXPECT_TRUE(j.contains("convention") && j.contains("pixel_centers") && j.contains("transform"));

  auto expect_error_naming = [&](const std::string& name, const std::string& text, auto type_tag) {
    using E = decltype(type_tag);
    WriteText(dir / name, text);
    try {
      ReadCameras(dir / name);
      ADD_FAILURE() << name << ": no exception";
    } catch (const E& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << name << ": wrong exception " << e.what();
    }
  };
  const std::string good = ReadFileBytes(dir / "cameras.json");
  expect_error_naming("truncated.json", good.substr(0, good.size() / 2), FormatError("", ""));
  std::string major = good;
  major.replace(major.find("\"1.0.0\""), 7, "\"2.0.0\"");
  expect_error_naming("major.json", major, FormatError("", ""));
  // Scale 2 in the rotation part: not rigid.
  Json scaled = j;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) scaled["frames"][1]["world_from_camera"][r][c] = 2.0 * double(j["frames"][1]["world_from_camera"][r][c]);
  expect_error_naming("scaled.json", scaled.dump(), ValueError("", ""));
  Json mirrored = j;  // a reflection is not a rotation either
  for (int r = 0; r < 3; ++r) mirrored["frames"][0]["world_from_camera"][r][0] = -double(j["frames"][0]["world_from_camera"][r][0]);
  expect_error_naming("mirrored.json", mirrored.dump(), ValueError("", ""));
  Json missing = j;
  missing["frames"][0].erase("fx");
  expect_error_naming("missing.json", missing.dump(), FormatError("", ""));
  Json negative = j;
  negative["frames"][2]["fy"] = -3.0;
  expect_error_naming("negative.json", negative.dump(), ValueError("", ""));
  Json empty = j;
  empty["frames"] = Json::array();
  expect_error_naming("empty.json", empty.dump(), FormatError("", ""));
  Json other = j;
  other["format"] = "paw4d.dataset";
  expect_error_naming("other.json", other.dump(), FormatError("", ""));
  EXPECT_THROW(ReadCameras(dir / "does_not_exist.json"), IoError);
}

}  // namespace
}  // namespace paw4d
