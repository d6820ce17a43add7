// Hunyuan3D import on a mesh built like the real output: a quadruped (body, neck, raised head,
// four legs, thin tail) normalised to a largest extent of ≈ 2, in the input view's glTF axes
// (+Y up, +Z towards the camera) at an arbitrary heading, UV seams duplicating vertices, written
// as a GLB. With the default --axes view the importer must find the heading: the animal's length
// along toolkit x with the head at +x, up along z; the manifest states the view axes and the
// estimated heading.
#include <gtest/gtest.h>

#include <cmath>

#include "baselines_io/hunyuan.h"
#include "baselines_io/priors.h"
#include "core/errors.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "tests/test_util.h"

namespace paw4d::io {
namespace {

using paw4d::testing::TempDir;

struct Part {
  Vec3d centre, radii;  // ellipsoid in the animal frame (x forward, y left, z up)
};

// A quadruped in its own frame; the head is the highest part, at the front.
std::vector<Part> Quadruped() {
  std::vector<Part> parts = {{{0, 0, 0.5}, {0.6, 0.2, 0.2}},         // body
                             {{0.6, 0, 0.72}, {0.14, 0.1, 0.2}},     // neck
                             {{0.78, 0, 0.88}, {0.17, 0.11, 0.11}},  // head
                             {{-0.85, 0, 0.5}, {0.28, 0.04, 0.04}}};  // tail
  for (double x : {-0.4, 0.4})
    for (double y : {-0.12, 0.12}) parts.push_back({{x, y, 0.24}, {0.05, 0.05, 0.24}});  // legs
  return parts;
}

// Triangulated ellipsoids; every ring's first vertex is duplicated (a UV seam, as xatlas does).
Mesh Tessellate(const std::vector<Part>& parts) {
  const int nu = 24, nv = 12;
  std::vector<Vec3d> v;
  std::vector<Eigen::Vector3i> f;
  for (const Part& p : parts) {
    const int base = static_cast<int>(v.size());
    for (int i = 0; i <= nv; ++i)
      for (int j = 0; j <= nu; ++j) {  // j == nu duplicates j == 0
        const double th = M_PI * i / nv, ph = 2 * M_PI * j / nu;
        v.push_back(p.centre + Vec3d(p.radii.x() * std::sin(th) * std::cos(ph), p.radii.y() * std::sin(th) * std::sin(ph),
                                     p.radii.z() * std::cos(th)));
      }
    for (int i = 0; i < nv; ++i)
      for (int j = 0; j < nu; ++j) {
        const int a = base + i * (nu + 1) + j, b = a + 1, c = a + nu + 1, d = c + 1;
        f.push_back({a, c, b});
        f.push_back({b, c, d});
      }
  }
  Mesh m;
  m.vertices.resize(static_cast<int>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) m.vertices.row(static_cast<int>(i)) = v[i].transpose();
  m.faces.resize(static_cast<int>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.faces.row(static_cast<int>(i)) = f[i].transpose();
  return m;
}

// Animal frame → the input view's glTF axes with the animal heading `yaw` in the z-up view frame
// (x_v = glTF z, y_v = glTF x, z_v = glTF y), then Hunyuan3D's normalisation: bounding box
// centred, largest extent 1.98.
struct ViewPlacement {
  Mat3d gltf_from_animal;
  Vec3d offset;
  double scale;
  Vec3d Apply(const Vec3d& p) const { return scale * (gltf_from_animal * p) + offset; }
};
ViewPlacement PlaceInView(const Mesh& animal, double yaw) {
  ViewPlacement pl;
  pl.gltf_from_animal = ZUpFromViewAxes().transpose() * Eigen::AngleAxisd(yaw, Vec3d::UnitZ()).toRotationMatrix();
  MatX3d g = (animal.vertices * pl.gltf_from_animal.transpose());
  const Vec3d lo = g.colwise().minCoeff().transpose(), hi = g.colwise().maxCoeff().transpose();
  pl.scale = 1.98 / (hi - lo).maxCoeff();
  pl.offset = -pl.scale * 0.5 * (lo + hi);
  return pl;
}

// GLB with POSITION (float32) and uint32 indices, as trimesh exports Hunyuan3D's meshes.
void WriteGlb(const fs::path& path, const Mesh& mesh) {
  std::string bin;
  std::vector<float> pos;
  for (int i = 0; i < mesh.num_vertices(); ++i)
    for (int c = 0; c < 3; ++c) pos.push_back(static_cast<float>(mesh.vertices(i, c)));
  std::vector<uint32_t> idx;
  for (int i = 0; i < mesh.num_faces(); ++i)
    for (int c = 0; c < 3; ++c) idx.push_back(static_cast<uint32_t>(mesh.faces(i, c)));
  bin.append(reinterpret_cast<const char*>(pos.data()), pos.size() * 4);
  const size_t idx_offset = bin.size();
  bin.append(reinterpret_cast<const char*>(idx.data()), idx.size() * 4);
  const Vec3d lo = mesh.vertices.colwise().minCoeff().transpose(), hi = mesh.vertices.colwise().maxCoeff().transpose();
  Json j = {{"asset", {{"version", "2.0"}, {"generator", "trimesh"}}},
            {"scene", 0},
            {"scenes", {{{"nodes", {0}}}}},
            {"nodes", {{{"mesh", 0}}}},
            {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}, {"mode", 4}}}}}}},
            {"accessors",
             {{{"bufferView", 0}, {"componentType", 5126}, {"count", mesh.num_vertices()}, {"type", "VEC3"},
               {"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}},
              {{"bufferView", 1}, {"componentType", 5125}, {"count", idx.size()}, {"type", "SCALAR"}}}},
            {"bufferViews",
             {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", idx_offset}},
              {{"buffer", 0}, {"byteOffset", idx_offset}, {"byteLength", idx.size() * 4}}}},
            {"buffers", {{{"byteLength", bin.size()}}}}};
  std::string json = j.dump();
  while (json.size() % 4) json += ' ';
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  std::string glb = "glTF" + u32(2) + u32(static_cast<uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  glb += u32(static_cast<uint32_t>(json.size())) + u32(0x4E4F534A) + json;
  glb += u32(static_cast<uint32_t>(bin.size())) + u32(0x004E4942) + bin;
  WriteFileAtomic(path, glb);
}

Json HunyuanEntry(const fs::path& priors, const std::string& seq) {
  return ReadJson(priors / "manifest.json")["sequences"][seq]["priors"]["reference_mesh"];
}

class HunyuanHeadingTest : public ::testing::TestWithParam<double> {};

TEST_P(HunyuanHeadingTest, ViewAxesMeshComesOutHeadForwardUpZ) {
  const double yaw = GetParam() * M_PI / 180.0;
  const std::vector<Part> parts = Quadruped();
  const Mesh animal = Tessellate(parts);
  const ViewPlacement pl = PlaceInView(animal, yaw);
  Mesh view = animal;
  for (int i = 0; i < view.num_vertices(); ++i) view.vertices.row(i) = pl.Apply(animal.vertices.row(i).transpose()).transpose();
  const Vec3d extent = (view.vertices.colwise().maxCoeff() - view.vertices.colwise().minCoeff()).transpose();
  ASSERT_NEAR(extent.maxCoeff(), 1.98, 1e-9);  // like the real output's ≈ 2
  TempDir tmp;
  WriteGlb(tmp / "fox.glb", view);

  HunyuanOptions o;  // default --axes view
  o.input = tmp / "fox.glb";
  o.out = tmp / "priors";
  o.seq = "s";
  ImportHunyuanPrior(o);

  const Json e = HunyuanEntry(o.out, "s");
  EXPECT_EQ(e["source_axes"], "view");
  EXPECT_NE(e["source_axes_meaning"].get<std::string>().find("towards the input camera"), std::string::npos);
  EXPECT_NEAR(std::remainder(e["heading"]["yaw_in_view_deg"].get<double>() - GetParam(), 360.0), 0.0, 3.0);
  EXPECT_FALSE(e["heading"]["axis_ambiguous"].get<bool>());
  EXPECT_FALSE(e["heading"]["head_end_uncertain"].get<bool>());

  // The imported mesh: length along x, head (the highest part) at +x on the body axis, up = z.
  const Mesh out = ReadMesh(o.out / "s" / "reference_mesh.ply");
  ASSERT_EQ(out.num_vertices(), view.num_vertices());
  const Vec3d oext = (out.vertices.colwise().maxCoeff() - out.vertices.colwise().minCoeff()).transpose();
  EXPECT_GT(oext.x(), 2.5 * oext.y());
  Mat3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = e["toolkit_from_source"][r][c].get<double>();
  EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
  const Vec3d head = R * pl.Apply(parts[2].centre), body = R * pl.Apply(parts[0].centre);
  const Vec3d d = (head - body) / pl.scale;  // back to the animal's units
  EXPECT_NEAR(d.x(), 0.78, 0.03);
  EXPECT_NEAR(d.y(), 0.0, 0.03);
  EXPECT_NEAR(d.z(), 0.38, 1e-6);  // up stays up exactly
}

INSTANTIATE_TEST_SUITE_P(Headings, HunyuanHeadingTest, ::testing::Values(0.0, 37.0, 90.0, 151.0, -100.0));

TEST(HunyuanHeading, RoundBlobIsFlaggedAmbiguous) {
  const Mesh blob = Tessellate({{{0, 0, 0}, {0.5, 0.48, 0.4}}});
  const HeadingEstimate h = EstimateHeading(blob);
  EXPECT_TRUE(h.axis_ambiguous);
  EXPECT_TRUE(h.head_end_uncertain);  // symmetric: neither end reaches higher
}

TEST(HunyuanHeading, FixedGltfMapStillAvailable) {
  const Mesh animal = Tessellate(Quadruped());
  TempDir tmp;
  WriteGlb(tmp / "a.glb", animal);
  HunyuanOptions o;
  o.input = tmp / "a.glb";
  o.out = tmp / "priors";
  o.seq = "s";
  o.axes = SourceAxes::kGltf;
  ImportHunyuanPrior(o);
  const Json e = HunyuanEntry(o.out, "s");
  EXPECT_EQ(e["source_axes"], "gltf");
  EXPECT_FALSE(e.contains("heading"));
  const Mesh out = ReadMesh(o.out / "s" / "reference_mesh.ply");
  for (int i = 0; i < out.num_vertices(); i += 97) {
    const Vec3d p = animal.vertices.row(i).transpose();
    EXPECT_LT((Vec3d(out.vertices.row(i).transpose()) - Vec3d(p.z(), p.x(), p.y())).norm(), 1e-6);
  }
}

}  // namespace
}  // namespace paw4d::io
