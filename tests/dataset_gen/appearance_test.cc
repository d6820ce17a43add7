// External appearance: closest-point barycentrics against brute force, UV transfer against an
// analytic texture map, the appearance folder scan and the plan's per-source variant choice,
// user HDRI checks, and the render-side checks (colours file shape, a textured mesh that does
// not lie on the animal).
#include "dataset_gen/appearance.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

#include "core/errors.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "dataset_gen/plan.h"
#include "dataset_gen/render.h"
#include "tests/dataset_gen/gen_test_util.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

using paw4d::testing::ExpectError;
using paw4d::testing::TempDir;

// Analytic texture map of the test meshes: u from x, v from z (both affine, so barycentric
// interpolation on any triangle reproduces it exactly).
Vec2d AnalyticUv(const Vec3d& p) { return {0.5 + 0.4 * p.x(), 0.2 + 0.9 * p.z()}; }

Mesh TexturedFromAnime(const Anime& anime) {
  Mesh m;
  m.vertices = anime.frames[0];
  m.faces = anime.faces;
  m.uvs.resize(m.num_vertices(), 2);
  for (int i = 0; i < m.num_vertices(); ++i) m.uvs.row(i) = AnalyticUv(m.vertices.row(i).transpose()).transpose();
  return m;
}

TEST(ClosestPointBarycentric, MatchesDenseSampling) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec3d a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng)), p(2 * u(rng), 2 * u(rng), 2 * u(rng));
    const Vec3d w = ClosestPointBarycentric(p, a, b, c);
    EXPECT_NEAR(w.sum(), 1.0, 1e-12);
    EXPECT_GE(w.minCoeff(), -1e-12);
    const double d = (w[0] * a + w[1] * b + w[2] * c - p).norm();
    double best = 1e9;
    const int n = 200;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const double wb = double(i) / n, wc = double(j) / n;
        best = std::min(best, ((1 - wb - wc) * a + wb * b + wc * c - p).norm());
      }
    EXPECT_LE(d, best + 1e-12) << trial;        // never worse than any sample
    EXPECT_GE(d, best - 0.02) << trial;         // and the samples come close to it
  }
}

TEST(TransferUvs, ReproducesAnAffineTextureMapOnAndNearTheSurface) {
  const Anime anime = testing::BoxAnimal(1, 10);
  const Mesh textured = TexturedFromAnime(anime);
  // Targets: the mesh's own vertices, face centroids, and points pushed 1 mm off the surface.
  MatX3d targets(textured.num_vertices() + textured.num_faces(), 3);
  targets.topRows(textured.num_vertices()) = textured.vertices;
  const MatX3d normals = ComputeVertexNormals(textured.vertices, textured.faces);
  for (int f = 0; f < textured.num_faces(); ++f) {
    Vec3d c = Vec3d::Zero();
    for (int k = 0; k < 3; ++k) c += textured.vertices.row(textured.faces(f, k)).transpose() / 3.0;
    targets.row(textured.num_vertices() + f) = c.transpose();
  }
  const UvTransfer t = TransferUvs(textured, targets);
  for (int i = 0; i < targets.rows(); ++i) {
    EXPECT_LT(t.distance[i], 1e-9) << i;
    EXPECT_LT((t.uv.row(i).transpose() - AnalyticUv(targets.row(i).transpose())).norm(), 1e-9) << i;
  }
  MatX3d off = textured.vertices + 1e-3 * normals;
  const UvTransfer o = TransferUvs(textured, off);
  EXPECT_NEAR(o.distance.maxCoeff(), 1e-3, 1e-3);  // corners: nearest point within ~1 mm
  for (int i = 0; i < off.rows(); ++i) EXPECT_LT((o.uv.row(i) - t.uv.row(i)).norm(), 2e-3) << i;
  Mesh no_uv = textured;
  no_uv.uvs.resize(0, 2);
  EXPECT_THROW(TransferUvs(no_uv, targets), ValueError);
}

class AppearanceFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    anime_ = testing::BoxAnimal(30, 30);
    for (const char* name : {"doggieA1_walk", "doggieA1_run", "doggieA1_trot", "doggieA1_jump", "foxB2_walk"})
      testing::WriteSource(dir_ / "src", name, anime_);
    // doggieA1: two textured variants and one colour variant; foxB2: none (procedural coat).
    for (const char* v : {"sandy", "dark"}) {
      fs::create_directories(app() / "doggieA1" / v);
      WriteObj(app() / "doggieA1" / v / "mesh.obj", TexturedFromAnime(anime_));
      WritePng(app() / "doggieA1" / v / "texture.png", cv::Mat(8, 16, CV_8UC3, cv::Scalar(20, 60, 200)));
    }
    fs::create_directories(app() / "doggieA1" / "spots");
    std::vector<double> rgb(anime_.frames[0].rows() * 3, 0.5);
    WriteNpy(app() / "doggieA1" / "spots" / "colors.npy",
             NpyArray::FromDoubles(rgb, {anime_.frames[0].rows(), 3}, DType::kFloat32));
    options_.source_dir = dir_ / "src";
    options_.appearance_dir = app();
  }
  fs::path app() const { return dir_ / "appearance"; }
  TempDir dir_;
  Anime anime_;
  PlanOptions options_;
};

TEST_F(AppearanceFixture, ScanFindsVariantsAndThePlanRecordsOnePerSource) {
  auto scanned = ScanAppearance(app());
  ASSERT_EQ(scanned.size(), 1u);
  ASSERT_EQ(scanned["doggieA1"].size(), 3u);
  EXPECT_EQ(scanned["doggieA1"][0].name, "dark");
  EXPECT_EQ(scanned["doggieA1"][0].kind, "textured_mesh");
  EXPECT_EQ(scanned["doggieA1"][2].kind, "vertex_colors");
  Plan plan = MakePlan(options_);
  std::map<std::string, std::set<std::string>> variants_of_source;
  for (const auto& j : plan.jobs) variants_of_source[j.source].insert(j.params.appearance);
  for (const auto& [source, v] : variants_of_source) {
    ASSERT_EQ(v.size(), 1u) << source;  // all camera modes of a source share its variant
    if (source == "foxB2_walk") EXPECT_EQ(*v.begin(), "") << "no appearance for foxB2: procedural coat";
    else EXPECT_TRUE(v.count("dark") || v.count("sandy") || v.count("spots")) << source;
  }
  // Round trip through plan.json; the machine path stays out of the dataset's copy.
  WritePlan(dir_ / "plan.json", plan);
  Plan back = ReadPlan(dir_ / "plan.json");
  EXPECT_EQ(PlanToJson(back).dump(), PlanToJson(plan).dump());
  EXPECT_EQ(back.appearance.at("doggieA1").size(), 3u);
  EXPECT_EQ(ReadJson(dir_ / "plan.json")["appearance_dir"], fs::absolute(app()).lexically_normal().string());
  EXPECT_FALSE(Json::parse(CanonicalPlanBytes(dir_ / "plan.json")).contains("appearance_dir"));
  // Render-side: UVs on the .anime vertices for a textured variant, colours for the other.
  for (const auto& job : plan.jobs) {
    if (job.params.appearance.empty()) continue;
    const JobGeometry g = ComputeJobGeometry(plan, job);
    if (job.params.appearance == "spots") {
      EXPECT_EQ(g.appearance.kind, "vertex_colors");
      EXPECT_EQ(g.appearance.colors.rows(), anime_.frames[0].rows());
    } else {
      EXPECT_EQ(g.appearance.kind, "textured_mesh");
      EXPECT_LT(g.appearance.max_distance_m, 1e-6);  // the textured mesh is the rest pose, placed alike
      ASSERT_EQ(g.appearance.uv.rows(), anime_.frames[0].rows());
      for (int i = 0; i < g.appearance.uv.rows(); ++i)
        EXPECT_LT((g.appearance.uv.row(i).transpose() - AnalyticUv(anime_.frames[0].row(i).transpose())).norm(), 1e-5);
    }
  }
}

TEST_F(AppearanceFixture, BadAppearanceIsAClearError) {
  fs::create_directories(app() / "foxB2" / "empty");
  ExpectError<FormatError>([&] { ScanAppearance(app()); }, "holds neither mesh.glb|mesh.gltf|mesh.obj");
  fs::remove_all(app() / "foxB2");
  fs::remove(app() / "doggieA1" / "dark" / "texture.png");
  ExpectError<FormatError>([&] { ScanAppearance(app()); }, "mesh.obj without texture.png or texture.jpg");
  fs::remove_all(app() / "doggieA1" / "dark");
  // Colours of the wrong length, and a textured mesh that is not this animal's rest pose.
  WriteNpy(app() / "doggieA1" / "spots" / "colors.npy", NpyArray::FromDoubles({0.5, 0.5, 0.5}, {1, 3}, DType::kFloat32));
  Mesh far = TexturedFromAnime(anime_);
  far.vertices.col(2).array() += 0.5;
  WriteObj(app() / "doggieA1" / "sandy" / "mesh.obj", far);
  Plan plan = MakePlan(options_);
  for (const auto& job : plan.jobs) {
    if (job.params.appearance == "spots")
      ExpectError<FormatError>([&] { ComputeJobGeometry(plan, job); }, "colors must have shape");
    if (job.params.appearance == "sandy")
      ExpectError<FormatError>([&] { ComputeJobGeometry(plan, job); }, "does not lie on the animal");
  }
}

// A GLB with its texture embedded (Blender's exporter, tests/data/gltf/README.md) and no
// texture.png next to it: the variant's texture is the embedded image (texture_file "").
TEST_F(AppearanceFixture, GlbWithEmbeddedTextureNeedsNoImageFile) {
  const fs::path fixture = fs::path(paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", ".")) / "tests/data/gltf/blender_textured_quad.glb";
  fs::create_directories(app() / "foxB2" / "embedded");
  fs::copy_file(fixture, app() / "foxB2" / "embedded" / "mesh.glb");
  const auto scanned = ScanAppearance(app());
  ASSERT_EQ(scanned.at("foxB2").size(), 1u);
  const AppearanceVariant& v = scanned.at("foxB2")[0];
  EXPECT_EQ(v.kind, "textured_mesh");
  EXPECT_EQ(v.mesh_file, "foxB2/embedded/mesh.glb");
  EXPECT_EQ(v.texture_file, "");
  EXPECT_EQ(AppearanceVariant::FromJson(v.ToJson(), "plan.json").texture_file, "");
  // A texture.png next to it wins over the embedded image.
  WritePng(app() / "foxB2" / "embedded" / "texture.png", cv::Mat(4, 4, CV_8UC3, cv::Scalar(1, 2, 3)));
  EXPECT_EQ(ScanAppearance(app()).at("foxB2")[0].texture_file, "foxB2/embedded/texture.png");
  // A glTF whose material names no texture, and no texture.png: a clear error.
  fs::remove(app() / "foxB2" / "embedded" / "texture.png");
  fs::remove(app() / "foxB2" / "embedded" / "mesh.glb");
  WriteObj(app() / "foxB2" / "embedded" / "mesh.obj", TexturedFromAnime(anime_));
  ExpectError<FormatError>([&] { ScanAppearance(app()); }, "mesh.obj without texture.png or texture.jpg");
}

// User terrain (--terrain): glTF/GLB read as +Y up and rotated to Z up; flat at z = 0 and
// covering the ground under the path, checked on the surface, not only at vertices.
TEST(UserTerrain, GltfIsRotatedToZUpAndTheGroundUnderThePathIsChecked) {
  const fs::path fixture = fs::path(paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", ".")) / "tests/data/gltf/blender_textured_quad.glb";
  const Mesh quad = ReadTerrainMesh(fixture);  // modelled in Blender (Z up): z = y / 2, x in [0, 2], y in [0, 1]
  ASSERT_EQ(quad.num_vertices(), 4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(quad.vertices(i, 2), 0.5 * quad.vertices(i, 1), 1e-6);
    EXPECT_GE(quad.vertices(i, 1), -1e-6);
  }
  const Vec2d lo(-1, -0.5), hi(1, 0.5);  // the animal's path (x, y)
  auto plane = [](double half, const Vec3d& slope) {  // two triangles over [-half, half]², z = slope · (x, y, 1)
    Mesh m;
    m.vertices.resize(4, 3);
    const double c[4][2] = {{-half, -half}, {half, -half}, {half, half}, {-half, half}};
    for (int i = 0; i < 4; ++i) m.vertices.row(i) << c[i][0], c[i][1], slope.dot(Vec3d(c[i][0], c[i][1], 1));
    m.faces.resize(2, 3);
    m.faces << 0, 1, 2, 0, 2, 3;
    return m;
  };
  EXPECT_NO_THROW(CheckTerrainUnderPath(plane(50, Vec3d::Zero()), lo, hi, "flat.glb"));
  // Tilted by 2 cm per metre, all four vertices far outside the path: only the surface check sees it.
  ExpectError<FormatError>([&] { CheckTerrainUnderPath(plane(50, Vec3d(0.02, 0, 0)), lo, hi, "tilted.obj"); },
                           "tilted.obj: the terrain is not flat at z = 0 under the animal's path: the surface at");
  ExpectError<FormatError>([&] { CheckTerrainUnderPath(plane(0.5, Vec3d::Zero()), lo, hi, "small.obj"); },
                           "small.obj: the terrain does not cover the ground under the animal's path");
  Mesh bump = plane(50, Vec3d::Zero());
  bump.vertices.conservativeResize(5, 3);
  bump.vertices.row(4) << 0.2, 0.1, 0.05;  // a 5 cm bump inside the path
  bump.faces.conservativeResize(4, 3);
  bump.faces.row(1) << 0, 1, 4;
  bump.faces.row(2) << 1, 2, 4;
  bump.faces.row(3) << 2, 3, 4;
  bump.faces.conservativeResize(5, 3);
  bump.faces.row(4) << 3, 0, 4;
  bump.faces.row(0) << 0, 0, 0;  // degenerate, ignored
  ExpectError<FormatError>([&] { CheckTerrainUnderPath(bump, lo, hi, "bump.ply"); }, "bump.ply: the terrain is not flat at z = 0 under the animal's path: vertex 4");
}

TEST(HdriDir, AcceptsEquirectangularAndRejectsOthers) {
  TempDir dir;
  testing::WriteSource(dir / "src", "doggieA1_walk", testing::BoxAnimal(30, 30));
  fs::create_directories(dir / "hdri");
  cv::Mat sky(64, 128, CV_32FC1, cv::Scalar(1.5f));
  WriteExr(dir / "hdri" / "meadow_4k.exr", {{"R", sky}, {"G", sky}, {"B", sky * 2}});
  PlanOptions o;
  o.source_dir = dir / "src";
  o.hdri_dir = dir / "hdri";
  Plan plan = MakePlan(o);
  for (const auto& job : plan.jobs) EXPECT_EQ(job.params.hdri, "meadow_4k.exr");
  ASSERT_EQ(plan.hdri_files.size(), 1u);
  EXPECT_EQ(plan.hdri_files[0]["width"], 128);
  EXPECT_EQ(CheckEquirectangular(dir / "hdri" / "meadow_4k.exr"), cv::Size(128, 64));
  cv::Mat square(64, 64, CV_32FC1, cv::Scalar(1.0f));
  WriteExr(dir / "hdri" / "square.exr", {{"R", square}, {"G", square}, {"B", square}});
  ExpectError<FormatError>([&] { MakePlan(o); }, "square.exr: HDRI is 64×64, not equirectangular");
  fs::remove(dir / "hdri" / "square.exr");
  WriteFileAtomic(dir / "hdri" / "broken.hdr", "#?RADIANCE\nnot really\n");
  ExpectError<FormatError>([&] { MakePlan(o); }, "broken.hdr: cannot decode the HDRI");
}

}  // namespace
}  // namespace paw4d::gen
