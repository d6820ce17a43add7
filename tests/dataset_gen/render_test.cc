// Blender integration (label "blender"; skipped when Blender cannot be run): a 2-frame 64×64
// sequence rendered end to end through blender_scripts/render_job.py passes validate (Blender's
// object-index mask and Z pass agree with the core rasteriser under the stored cameras), and an
// interrupted run resumed gives the same bytes as a clean one, also with 1 and 2 Cycles threads
// (RGB included; the shading normals render_job.py computes are reproducible); external appearance (a GLB from
// Blender's glTF exporter, vertex colours), a user HDRI and a user terrain file reach the pixels.
#include "dataset_gen/render.h"

#include <gtest/gtest.h>

#include <array>
#include <map>

#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "dataset_gen/validate.h"
#include "tests/dataset_gen/depth_readers.h"
#include "tests/dataset_gen/gen_test_util.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

using paw4d::testing::TempDir;

std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).generic_string()] = Sha256File(e.path());
  files.erase(kProvenanceFile);  // the dataset's own absolute path: not part of its identity
  return files;
}

class BlenderRender : public ::testing::Test {
 protected:
  void SetUp() override {
    blender_ = ResolveBlender("");
    if (!BlenderAvailable(blender_)) GTEST_SKIP() << "Blender not found (" << blender_ << "); set PAW4D_BLENDER";
    testing::WriteSource(dir_ / "src", "doggieB1_walk", testing::BoxAnimal(2, 2, 0.3));
    PlanOptions po;
    po.source_dir = dir_ / "src";
    po.fps = 2;  // 2 frames = 1 s
    po.width = po.height = 64;
    po.samples = 4;
    po.camera_modes = {CameraMode::kFollow, CameraMode::kFixed};
    po.num_ablation = 0;
    WritePlan(dir_ / "plan.json", MakePlan(po));
    options_.plan = dir_ / "plan.json";
    options_.blender = blender_;
    options_.scripts_dir = paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", PAW4D_TEST_SOURCE_DIR) + "/blender_scripts";
  }
  std::string blender_;
  TempDir dir_;
  RenderOptions options_;
};

// --device is parsed once (the command line) and written with Blender's names (job JSON,
// meta.json): each name parses back to its value, a bad word is one UsageError naming --device.
TEST(RenderDevice, NamesRoundTripAndABadDeviceIsAUsageError) {
  for (RenderDevice d : {RenderDevice::kCpu, RenderDevice::kCuda, RenderDevice::kOptix, RenderDevice::kHip})
    EXPECT_EQ(ParseRenderDevice(RenderDeviceName(d)), d);
  EXPECT_STREQ(RenderDeviceName(RenderDevice::kCpu), "CPU");
  EXPECT_STREQ(RenderDeviceName(RenderOptions().device), "CPU");
  paw4d::testing::ExpectError<UsageError>([] { ParseRenderDevice("cpu"); }, "--device");
}

TEST_F(BlenderRender, EndToEndPassesValidate) {
  options_.out = dir_ / "ds";
  options_.max_jobs = 1;
  RenderSummary s = RenderDataset(options_);
  ASSERT_EQ(s.rendered, 1);
  const JobTiming& t = s.timings[0];
  EXPECT_GT(t.blender_render_s, 0.0);
  EXPECT_EQ(t.frame_render_s.size(), 2u);
  ASSERT_EQ(t.frame_render_cpu_s.size(), 2u);
  EXPECT_GT(t.blender_render_cpu_s, 0.0);
  EXPECT_NEAR(t.blender_render_cpu_s, t.frame_render_cpu_s[0] + t.frame_render_cpu_s[1], 1e-9);
  EXPECT_GT(t.blender_startup_cpu_s, 0.0);
  EXPECT_TRUE(t.persistent_data);  // Cycles keeps the scene across the job's frames
  EXPECT_LE(t.blender_startup_s + t.scene_build_s + t.blender_render_s, t.blender_s + 1e-6);
  options_.max_jobs = 0;
  RenderSummary rest = RenderDataset(options_);  // resume: the other job
  EXPECT_EQ(rest.skipped, 1);
  ASSERT_TRUE(rest.manifest_written);
  ValidateOptions vo;
  vo.dataset = dir_ / "ds";
  ValidateReport r = ValidateDataset(vo);
  EXPECT_TRUE(r.ok()) << r.Text();
  EXPECT_EQ(r.frames_checked, 4);
  EXPECT_GE(r.min_iou, 0.99);
  EXPECT_LE(r.max_depth_median_rel, 1e-3);
  fs::path seq = dir_ / "ds" / "doggieB1_walk_follow";
  cv::Mat rgb = ReadImage(seq / "rgb/000001.png");
  EXPECT_EQ(rgb.cols, 64);
  EXPECT_EQ(rgb.channels(), 3);
  Json meta = ReadJson(seq / "meta.json");
  EXPECT_EQ(meta["blender_version"].get<std::string>().substr(0, 1).find_first_of("0123456789"), 0u);
  EXPECT_EQ(meta["render"]["denoising"], false);
  // Same plan rendered again from scratch: byte-identical dataset (seeded Cycles, File Output
  // nodes, deterministic C++ writers).
  options_.out = dir_ / "again";
  RenderDataset(options_);
  EXPECT_EQ(Snapshot(dir_ / "again"), Snapshot(dir_ / "ds"));
  // A real rendered depth file: OpenCV's cv2.imread(path, IMREAD_UNCHANGED) and imageio (run by
  // the system's /usr/bin/python3) return the same depths as ReadExr, which validate checked
  // against the rasterised ground truth above.
  const std::string readers = testing::CompareDepthWithPythonReaders(seq / "depth/000001.exr", dir_.path());
  if (readers == "skip") GTEST_SKIP() << "/usr/bin/python3 lacks cv2 or imageio (scripts/install-deps.sh)";
  EXPECT_EQ(readers, "");
}

// RGB pixels do not depend on how many threads Cycles uses: one job rendered with --threads 1
// and with --threads 2 gives byte-identical files, RGB PNGs included. Blender 3.4's own vertex
// normals are summed by several threads with atomic float adds, so their last bits change from
// run to run and a pixel now and then by one level; render_job.py gives Cycles normals it
// computes itself (docs/formats/dataset.md "Determinism").
TEST_F(BlenderRender, RgbIsByteIdenticalForOneAndTwoCyclesThreads) {
  options_.max_jobs = 1;
  options_.threads = 1;
  options_.out = dir_ / "one_thread";
  ASSERT_EQ(RenderDataset(options_).rendered, 1);
  options_.threads = 2;
  options_.out = dir_ / "two_threads";
  ASSERT_EQ(RenderDataset(options_).rendered, 1);
  const auto one = Snapshot(dir_ / "one_thread");
  EXPECT_EQ(one.count("doggieB1_walk_follow/rgb/000001.png"), 1u);
  EXPECT_EQ(Snapshot(dir_ / "two_threads"), one);
}

// The vertex normals render_job.py gives Cycles (tests/dataset_gen/check_vertex_normals.py, in
// Blender): a 40 000-triangle sphere and a 25 600-quad paraboloid grid (the procedural
// terrain's size), their normals recomputed 12 times: the loop normals Cycles shades with have
// the same bits every time, and agree with the analytic normals and with Blender's own.
TEST(BlenderNormals, RenderJobNormalsAreReproducibleAndCorrect) {
  const std::string blender = ResolveBlender("");
  if (!BlenderAvailable(blender)) GTEST_SKIP() << "Blender not found (" << blender << "); set PAW4D_BLENDER";
  TempDir dir;
  const std::string script =
      paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", PAW4D_TEST_SOURCE_DIR) + "/tests/dataset_gen/check_vertex_normals.py";
  const int rc = RunProcess({blender, "-b", "--factory-startup", "-noaudio", "--python-exit-code", "2", "-P", script, "--",
                             (dir / "normals.json").string()},
                            dir / "normals.log");
  ASSERT_EQ(rc, 0) << ReadFileBytes(dir / "normals.log");
  const Json result = ReadJson(dir / "normals.json");
  for (const char* mesh : {"sphere", "grid"}) {
    const Json& r = result.at(mesh);
    EXPECT_EQ(r.at("distinct_custom").get<int>(), 1) << mesh << ": the normals Cycles reads changed between recomputations";
    // Discretisation error of the meshes (0.02 deg on the sphere, 0.18 deg at the grid's border).
    EXPECT_LT(r.at("max_deg_analytic").get<double>(), 0.5) << mesh;
    // Blender's own normals: the same angle weighting, in float32 (measured 0.023 deg).
    EXPECT_LT(r.at("max_deg_blender").get<double>(), 0.1) << mesh;
    // For the record: how often Blender's own normals changed (12 of 12 and 9 of 12 measured).
    ::testing::Test::RecordProperty(std::string(mesh) + "_distinct_blender_normals", r.at("distinct_blender").get<int>());
  }
}

// Writes `mesh` (Blender's Z-up world; its uvs per vertex, origin bottom-left) with `texture`
// as a GLB through Blender's own glTF exporter, default settings (+Y up, texture embedded):
// tests/dataset_gen/make_textured_glb.py. Returns "" or what failed.
std::string ExportGlbWithBlender(const std::string& blender, const Mesh& mesh, const fs::path& texture_png,
                                 const fs::path& glb, const fs::path& scratch) {
  fs::create_directories(scratch);
  const MatX3f v = mesh.vertices.cast<float>();
  const Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor> uv = mesh.uvs.cast<float>();
  const Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor> f = mesh.faces;
  const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> vr = v;
  WriteFileAtomic(scratch / "v.f32", std::string_view(reinterpret_cast<const char*>(vr.data()), vr.size() * 4));
  WriteFileAtomic(scratch / "f.i32", std::string_view(reinterpret_cast<const char*>(f.data()), f.size() * 4));
  WriteFileAtomic(scratch / "uv.f32", std::string_view(reinterpret_cast<const char*>(uv.data()), uv.size() * 4));
  const std::string script =
      paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", PAW4D_TEST_SOURCE_DIR) + "/tests/dataset_gen/make_textured_glb.py";
  const int rc = RunProcess({blender, "-b", "--factory-startup", "-noaudio", "--python-exit-code", "2", "-P", script, "--",
                             (scratch / "v.f32").string(), (scratch / "f.i32").string(), (scratch / "uv.f32").string(),
                             texture_png.string(), glb.string()},
                            scratch / "export.log");
  return rc == 0 ? "" : "Blender's glTF export failed: " + ReadFileBytes(scratch / "export.log");
}

// A tiny plan of the sources in dir/src: one fixed camera, 2 frames at 2 fps, 4 spp, no ablation.
PlanOptions TinyFixedPlan(const fs::path& dir, int width, int height) {
  PlanOptions po;
  po.source_dir = dir / "src";
  po.fps = 2;
  po.width = width;
  po.height = height;
  po.samples = 4;
  po.camera_modes = {CameraMode::kFixed};
  po.num_ablation = 0;
  return po;
}

// Plans `po` into dir/plan.json and renders it into dir/ds; true when the dataset is complete.
bool RenderTinyPlan(const fs::path& dir, const PlanOptions& po, const std::string& blender) {
  WritePlan(dir / "plan.json", MakePlan(po));
  RenderOptions ro;
  ro.plan = dir / "plan.json";
  ro.out = dir / "ds";
  ro.blender = blender;
  ro.scripts_dir = paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", PAW4D_TEST_SOURCE_DIR) + "/blender_scripts";
  return RenderDataset(ro).manifest_written;
}

// OpenCV camera point of pixel (u, v) at planar depth z, in the world.
Vec3d Unproject(const Camera& cam, int u, int v, double z) {
  const Vec3d x_cam((u - cam.intrinsics.cx) / cam.intrinsics.fx * z, (v - cam.intrinsics.cy) / cam.intrinsics.fy * z, z);
  return cam.world_from_camera * x_cam;
}

// External appearance through Blender. Identity doggieB1: a textured rest-pose GLB written by
// Blender's own glTF exporter (default +Y up, texture embedded in the GLB), for Y-up sources
// (DeformingThings4D style, --source-up y). Its texture has four quadrants, u from the body's x
// (back -> front) and v from its height (v = 0 at the body's underside, 1 on its back): red
// (back, low), blue (front, low), green (back, high), yellow (front, high), so a flipped u or v,
// or a Y-up/Z-up mix-up, puts the wrong colour on that part of the body. Identity foxC2:
// per-vertex colours (all green). Pixels are classified by the world position of their surface
// point (unprojected from the rendered depth with the stored camera).
TEST(BlenderAppearance, TexturedGlbAndVertexColoursReachThePixels) {
  const std::string blender = ResolveBlender("");
  if (!BlenderAvailable(blender)) GTEST_SKIP() << "Blender not found (" << blender << "); set PAW4D_BLENDER";
  TempDir dir;
  const Anime z_up = testing::BoxAnimal(2, 2, 0.3);
  Anime y_up = z_up;  // the same animal stored Y up: source (x, y, z) = world (x, z, -y)
  for (auto& frame : y_up.frames) {
    const MatX3d w = frame;
    frame.col(1) = w.col(2);
    frame.col(2) = -w.col(1);
  }
  testing::WriteSource(dir / "src", "doggieB1_walk", y_up);
  testing::WriteSource(dir / "src", "foxC2_walk", y_up);
  const MatX3d& rest = z_up.frames[0];
  const double x_lo = rest.col(0).minCoeff(), x_hi = rest.col(0).maxCoeff();
  constexpr double kBodyLow = 0.3, kBodyHigh = 0.6;  // the box body's z range (gen_test_util.h)
  Mesh textured;  // in Blender's world (Z up), as a user would model it
  textured.vertices = rest;
  textured.faces = z_up.faces;
  textured.uvs.resize(rest.rows(), 2);
  for (int i = 0; i < rest.rows(); ++i)
    textured.uvs.row(i) << (rest(i, 0) - x_lo) / (x_hi - x_lo), std::clamp((rest(i, 2) - kBodyLow) / (kBodyHigh - kBodyLow), 0.0, 1.0);
  // Image rows run top (v = 1) to bottom (v = 0). BGR.
  const std::array<cv::Scalar, 4> quadrant_bgr = {cv::Scalar(20, 20, 230), cv::Scalar(230, 20, 20), cv::Scalar(20, 230, 20),
                                                  cv::Scalar(20, 230, 230)};  // red, blue, green, yellow
  cv::Mat texture(16, 16, CV_8UC3);
  texture(cv::Rect(0, 8, 8, 8)).setTo(quadrant_bgr[0]);   // u < 0.5, v < 0.5
  texture(cv::Rect(8, 8, 8, 8)).setTo(quadrant_bgr[1]);   // u >= 0.5, v < 0.5
  texture(cv::Rect(0, 0, 8, 8)).setTo(quadrant_bgr[2]);   // u < 0.5, v >= 0.5
  texture(cv::Rect(8, 0, 8, 8)).setTo(quadrant_bgr[3]);   // u >= 0.5, v >= 0.5
  WritePng(dir / "quadrants.png", texture);
  const fs::path variant = dir / "app" / "doggieB1" / "quadrants";
  fs::create_directories(variant);
  const std::string exported = ExportGlbWithBlender(blender, textured, dir / "quadrants.png", variant / "mesh.glb", dir / "glb");
  ASSERT_EQ(exported, "");
  ASSERT_FALSE(fs::exists(variant / "texture.png"));  // the texture comes from the GLB
  fs::create_directories(dir / "app" / "foxC2" / "green");
  std::vector<double> green;
  for (int i = 0; i < rest.rows(); ++i) green.insert(green.end(), {0.02, 0.5, 0.02});
  WriteNpy(dir / "app" / "foxC2" / "green" / "colors.npy", NpyArray::FromDoubles(green, {rest.rows(), 3}, DType::kFloat32));
  PlanOptions po = TinyFixedPlan(dir.path(), 80, 60);
  po.source_up = SourceUp::kY;
  po.appearance_dir = dir / "app";
  ASSERT_TRUE(RenderTinyPlan(dir.path(), po, blender));
  // Mean rendered colour (8-bit BGR) of the animal's pixels per texture quadrant
  // (0 back-low, 1 front-low, 2 back-high, 3 front-high), by their surface point's rest position.
  auto quadrants = [&](const std::string& seq) {
    const fs::path s = dir / "ds" / seq;
    const Camera cam = ReadCameras(s / "cameras.json").frames[0];
    const cv::Mat rgb = ReadImage(s / "rgb/000000.png"), mask = ReadMask(s / "mask/000000.png");
    const cv::Mat depth = ReadExr(s / "depth/000000.exr");
    const Json meta = ReadJson(s / "meta.json");
    const Json& t = meta["source"]["placement"]["translation"];
    const Vec3d translation(t[0].get<double>(), t[1].get<double>(), t[2].get<double>());
    std::array<cv::Vec3d, 4> sum{};
    std::array<int, 4> n{};
    for (int v = 0; v < rgb.rows; ++v)
      for (int u = 0; u < rgb.cols; ++u) {
        if (!mask.at<uint8_t>(v, u)) continue;
        const Vec3d x = Unproject(cam, u, v, depth.at<float>(v, u)) - translation;  // frame 0 = rest
        const double dx = x.x() - 0.5 * (x_lo + x_hi), dz = x.z() - 0.5 * (kBodyLow + kBodyHigh);
        if (std::abs(dx) < 0.08 || std::abs(dz) < 0.04) continue;  // near a quadrant edge
        const int q = (dx > 0 ? 1 : 0) + (dz > 0 ? 2 : 0);
        const cv::Vec3b p = rgb.at<cv::Vec3b>(v, u);
        sum[q] += cv::Vec3d(p[0], p[1], p[2]);
        ++n[q];
      }
    for (int q = 0; q < 4; ++q) sum[q] /= std::max(n[q], 1);
    return std::make_pair(sum, n);
  };
  const auto [dog, dog_n] = quadrants("doggieB1_walk_fixed");
  for (int q = 0; q < 4; ++q) ASSERT_GT(dog_n[q], 5) << "quadrant " << q << " hardly visible";
  // The rendered colour's dominant channels are the texture's (lighting scales the channels; the
  // bluish sky light desaturates the top. Measured at 80×60, 4 spp: BGR red (22, 32, 137),
  // blue (121, 29, 41), green (55, 154, 83), yellow (67, 147, 159)).
  EXPECT_GT(dog[0][2], 1.5 * std::max(dog[0][0], dog[0][1])) << "back-low should be red (BGR " << dog[0] << ")";
  EXPECT_GT(dog[1][0], 1.5 * std::max(dog[1][1], dog[1][2])) << "front-low should be blue (BGR " << dog[1] << ")";
  EXPECT_GT(dog[2][1], 1.5 * std::max(dog[2][0], dog[2][2])) << "back-high should be green (BGR " << dog[2] << ")";
  EXPECT_GT(std::min(dog[3][1], dog[3][2]), 1.5 * dog[3][0]) << "front-high should be yellow (BGR " << dog[3] << ")";
  const auto [fox, fox_n] = quadrants("foxC2_walk_fixed");
  for (int q = 0; q < 4; ++q)
    if (fox_n[q] > 5) {
      EXPECT_GT(fox[q][1], 1.5 * std::max(fox[q][0], fox[q][2])) << "green expected, BGR " << fox[q];
    }
  const Json meta = ReadJson(dir / "ds" / "doggieB1_walk_fixed" / "meta.json");
  EXPECT_EQ(meta["texture"]["source"], "appearance");
  EXPECT_EQ(meta["texture"]["name"], "quadrants");
  ValidateOptions vo;
  vo.dataset = dir / "ds";
  EXPECT_TRUE(ValidateDataset(vo).ok());
}

// A user HDRI (--hdri-dir: a uniform magenta panorama) and a user terrain FILE (--terrain: a
// 3 m × 3 m square at z = 0 written as GLB by Blender's glTF exporter, i.e. +Y up) through
// Blender: every non-animal pixel either hits the square (its unprojected point lies on z = 0
// inside the square: the terrain is the user's, in Z up) or shows the magenta sky, also below the
// horizon (the procedural terrain, which covers the lower hemisphere, is gone).
TEST(BlenderUserWorld, UserTerrainFileAndUserHdriAreRendered) {
  const std::string blender = ResolveBlender("");
  if (!BlenderAvailable(blender)) GTEST_SKIP() << "Blender not found (" << blender << "); set PAW4D_BLENDER";
  TempDir dir;
  testing::WriteSource(dir / "src", "doggieB1_walk", testing::BoxAnimal(2, 2, 0.3));
  fs::create_directories(dir / "hdri");
  const cv::Mat one(32, 64, CV_32FC1, cv::Scalar(1.0f)), low(32, 64, CV_32FC1, cv::Scalar(0.03f));
  WriteExr(dir / "hdri" / "magenta.exr", {{"R", one}, {"G", low}, {"B", one}});
  constexpr double kHalf = 1.5;  // the square's half size (metres)
  Mesh square;
  square.vertices.resize(4, 3);
  square.vertices << -kHalf, -kHalf, 0, kHalf, -kHalf, 0, kHalf, kHalf, 0, -kHalf, kHalf, 0;
  square.faces.resize(2, 3);
  square.faces << 0, 1, 2, 0, 2, 3;
  square.uvs = MatX2d::Zero(4, 2);
  WritePng(dir / "grey.png", cv::Mat(4, 4, CV_8UC3, cv::Scalar(128, 128, 128)));
  ASSERT_EQ(ExportGlbWithBlender(blender, square, dir / "grey.png", dir / "ground.glb", dir / "glb"), "");
  PlanOptions po = TinyFixedPlan(dir.path(), 64, 48);
  po.hdri_dir = dir / "hdri";
  po.terrain = dir / "ground.glb";
  ASSERT_TRUE(RenderTinyPlan(dir.path(), po, blender));
  const fs::path s = dir / "ds" / "doggieB1_walk_fixed";
  const Json meta = ReadJson(s / "meta.json");
  EXPECT_EQ(meta["scene"]["hdri"], "magenta.exr");
  EXPECT_EQ(meta["scene"]["terrain_file"], "ground.glb");
  const Camera cam = ReadCameras(s / "cameras.json").frames[0];
  const cv::Mat rgb = ReadImage(s / "rgb/000000.png"), mask = ReadMask(s / "mask/000000.png");
  const cv::Mat depth = ReadExr(s / "depth/000000.exr");
  int ground = 0, sky = 0, sky_below_horizon = 0, magenta_sky = 0;
  double worst_ground_z = 0, worst_ground_xy = 0;
  for (int v = 0; v < rgb.rows; ++v)
    for (int u = 0; u < rgb.cols; ++u) {
      if (mask.at<uint8_t>(v, u)) continue;
      const double z = depth.at<float>(v, u);
      if (z > 0) {
        const Vec3d x = Unproject(cam, u, v, z);
        worst_ground_z = std::max(worst_ground_z, std::abs(x.z()));
        worst_ground_xy = std::max(worst_ground_xy, x.head<2>().cwiseAbs().maxCoeff());
        ++ground;
        continue;
      }
      ++sky;
      const Vec3d ray = Unproject(cam, u, v, 1.0) - cam.center_in_world();
      sky_below_horizon += ray.z() < -0.05 * ray.norm();
      const cv::Vec3b p = rgb.at<cv::Vec3b>(v, u);
      magenta_sky += p[2] > 2 * p[1] && p[0] > 2 * p[1];
    }
  EXPECT_GT(ground, 50);
  EXPECT_LT(worst_ground_z, 0.01) << "terrain pixels must lie on the square's plane z = 0";
  EXPECT_LE(worst_ground_xy, kHalf + 0.01) << "terrain pixels must lie on the 3 m square";
  EXPECT_GT(sky_below_horizon, 20) << "the procedural terrain would cover every ray below the horizon";
  // Anti-aliased pixels at the edge of the square or the animal may mix in their colour.
  EXPECT_GE(magenta_sky, 0.9 * sky) << "sky pixels show the user HDRI (" << magenta_sky << " of " << sky << " magenta)";
  ValidateOptions vo;
  vo.dataset = dir / "ds";
  EXPECT_TRUE(ValidateDataset(vo).ok());
}

}  // namespace
}  // namespace paw4d::gen
