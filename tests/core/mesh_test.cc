// Mesh readers (OBJ, PLY, OFF, glTF), writers, validation and normals.
#include "core/mesh.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <string>

#include "core/errors.h"
#include "core/fs.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::TempDir;

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// A mesh with scrambled (non-spatial) vertex order and every attribute, so that any reordering
// or merging by a reader shows.
Mesh RandomMesh(int nv, int nf, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> x(-2, 2), c(0, 1);
  std::uniform_int_distribution<int> index(0, nv - 1);
  Mesh m;
  m.vertices.resize(nv, 3);
  m.normals.resize(nv, 3);
  m.colors.resize(nv, 3);
  m.uvs.resize(nv, 2);
  for (int v = 0; v < nv; ++v) {
    m.vertices.row(v) << x(rng), x(rng), x(rng);
    m.normals.row(v) = Vec3d(x(rng), x(rng), x(rng)).normalized();
    m.colors.row(v) << c(rng), c(rng), c(rng);
    m.uvs.row(v) << c(rng), c(rng);
  }
  m.vertices.row(1) = m.vertices.row(0);  // two vertices at the same place must stay two
  m.faces.resize(nf, 3);
  for (int f = 0; f < nf; ++f) {
    int a = index(rng), b = index(rng), cc = index(rng);
    while (b == a) b = index(rng);
    while (cc == a || cc == b) cc = index(rng);
    m.faces.row(f) << a, b, cc;
  }
  return m;
}

// Unit cube, 8 vertices, 12 faces, counter-clockwise seen from outside.
Mesh Cube() {
  Mesh m;
  m.vertices.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.vertices.row(i) << (i & 1), (i >> 1) & 1, (i >> 2) & 1;
  m.faces.resize(12, 3);
  m.faces << 0, 2, 1, 1, 2, 3,  // z = 0 (normal -z)
      4, 5, 6, 5, 7, 6,         // z = 1
      0, 1, 4, 1, 5, 4,         // y = 0
      2, 6, 3, 3, 6, 7,         // y = 1
      0, 4, 2, 2, 4, 6,         // x = 0
      1, 3, 5, 3, 7, 5;         // x = 1
  return m;
}

template <typename E, typename F>
std::string ExpectThrowNaming(F&& f, const fs::path& file) {
  try {
    f();
  } catch (const E& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file.filename().string()), std::string::npos) << what;
    return what;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no exception for " << file;
  return {};
}

TEST(Mesh, BinaryPlyRoundTripKeepsVertexOrderAndAttributes) {
  TempDir dir;
  const Mesh m = RandomMesh(200, 300, 1);
  WritePly(dir / "a.ply", m);
  const Mesh r = ReadMesh(dir / "a.ply");
  ASSERT_EQ(r.num_vertices(), 200);
  ASSERT_EQ(r.num_faces(), 300);
  EXPECT_EQ(r.faces, m.faces);
  EXPECT_LT((r.vertices - m.vertices).cwiseAbs().maxCoeff(), 1e-6);  // float32
  EXPECT_LT((r.normals - m.normals).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((r.colors - m.colors).cwiseAbs().maxCoeff(), 0.5 / 255 + 1e-9);  // uchar
  EXPECT_LT((r.uvs - m.uvs).cwiseAbs().maxCoeff(), 1e-6);
  // Double precision is exact.
  WritePly(dir / "d.ply", m, /*double_precision=*/true);
  EXPECT_EQ(ReadMesh(dir / "d.ply").vertices, m.vertices);
  // Size: header + 200 × (12 + 12 + 3 + 8) + 300 × 13 bytes.
  const auto size = fs::file_size(dir / "a.ply");
  const std::string bytes = ReadFileBytes(dir / "a.ply");
  const size_t header = bytes.find("end_header\n") + 11;
  EXPECT_EQ(size, header + 200 * 35 + 300 * 13);
}

TEST(Mesh, BinaryPlyIsReadableByNumpy) {
  const std::string python = testing::SystemPythonWith("numpy");
  if (python.empty()) GTEST_SKIP() << "no /usr/bin/python3 with numpy";
  TempDir dir;
  Mesh m = Cube();
  WritePly(dir / "cube.ply", m);
  // An independent reader: numpy structured dtypes over the body.
  const std::string script = R"(
import sys, numpy as np
data = open(sys.argv[1], 'rb').read()
end = data.index(b'end_header\n') + 11
header = data[:end].decode()
assert 'binary_little_endian' in header
v = np.frombuffer(data, dtype='<f4', count=8 * 3, offset=end).reshape(8, 3)
f = np.frombuffer(data, dtype=np.dtype([('n', 'u1'), ('i', '<i4', 3)]), count=12, offset=end + 8 * 12)
assert (f['n'] == 3).all()
assert np.allclose(v[5], [1, 0, 1]) and tuple(f['i'][1]) == (1, 2, 3)
assert end + 8 * 12 + 12 * 13 == len(data)
)";
  WriteText(dir / "check.py", script);
  EXPECT_EQ(testing::RunCommand(python + " " + (dir / "check.py").string() + " " + (dir / "cube.ply").string()), 0);
}

TEST(Mesh, ObjRoundTripIsExact) {
  TempDir dir;
  const Mesh m = RandomMesh(50, 80, 2);
  WriteObj(dir / "a.obj", m);
  const Mesh r = ReadMesh(dir / "a.obj");
  EXPECT_EQ(r.vertices, m.vertices);  // shortest round-trip decimal representation
  EXPECT_EQ(r.faces, m.faces);
  EXPECT_EQ(r.colors, m.colors);
  EXPECT_EQ(r.normals, m.normals);
  EXPECT_EQ(r.uvs, m.uvs);
  Mesh plain;
  plain.vertices = m.vertices;
  plain.faces = m.faces;
  WriteMesh(dir / "b.OBJ", plain);
  const Mesh rb = ReadMesh(dir / "b.OBJ");
  EXPECT_EQ(rb.vertices, m.vertices);
  EXPECT_EQ(rb.colors.rows(), 0);
  EXPECT_EQ(rb.normals.rows(), 0);
  EXPECT_THROW(WriteMesh(dir / "c.stl", plain), ValueError);
}

TEST(Mesh, ObjPolygonsNegativeIndicesAndThe3dFaunaQuirk) {
  TempDir dir;
  // 3D-Fauna: faces "f v/t/n" but no vt lines. Also a quad with negative (relative) indices,
  // comments, groups and a line element.
  WriteText(dir / "fauna.obj",
            "# exported\nmtllib x.mtl\no body\n"
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\r\n"
            "vn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n"
            "usemtl m\ns off\n"
            "f 1/1/1 2/2/2 3/3/3\n"
            "f -4//4 -2//3 -1//4   # comment\n"
            "v 2 0 0\nv 2 1 0\n"
            "f 2 5 6 3\n"
            "l 1 2\n");
  const Mesh m = ReadMesh(dir / "fauna.obj");
  ASSERT_EQ(m.num_vertices(), 6);
  ASSERT_EQ(m.num_faces(), 4);
  MatX3i expected(4, 3);
  expected << 0, 1, 2, 0, 2, 3, 1, 4, 5, 1, 5, 2;
  EXPECT_EQ(m.faces, expected);
  EXPECT_EQ(m.uvs.rows(), 0);      // no vt lines
  EXPECT_EQ(m.normals.rows(), 0);  // vertices 4 and 5 have no normal
  EXPECT_EQ(m.vertices.row(4), Eigen::RowVector3d(2, 0, 0));
}

TEST(Mesh, AsciiPlyWithQuadsExtraElementsAndOddPropertyOrder) {
  TempDir dir;
  WriteText(dir / "a.ply",
            "ply\r\nformat ascii 1.0\r\ncomment hand written\r\n"
            "element vertex 5\r\nproperty uchar red\r\nproperty float z\r\nproperty float y\r\n"
            "property float x\r\nproperty uchar green\r\nproperty uchar blue\r\nproperty float quality\r\n"
            "element face 2\r\nproperty uchar flags\r\nproperty list uchar int vertex_indices\r\n"
            "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\n"
            "end_header\r\n"
            "255 0 0 0 0 0 0.5\n0 0 0 1 255 0 1\n0 0 1 1 0 255 1\n0 0 1 0 0 0 1\n10 3 2 1 51 102 1e3\n"
            "7 4 0 1 2 3\n0 3 1 4 2\n"
            "0 1\n");
  const Mesh m = ReadMesh(dir / "a.ply");
  ASSERT_EQ(m.num_vertices(), 5);
  ASSERT_EQ(m.num_faces(), 3);
  MatX3i expected(3, 3);
  expected << 0, 1, 2, 0, 2, 3, 1, 4, 2;
  EXPECT_EQ(m.faces, expected);
  EXPECT_EQ(m.vertices.row(4), Eigen::RowVector3d(1, 2, 3));
  EXPECT_NEAR(m.colors(4, 0), 10 / 255.0, 1e-12);
  EXPECT_NEAR(m.colors(4, 2), 0.4, 1e-12);
  EXPECT_EQ(m.colors(0, 0), 1.0);
}

TEST(Mesh, BigEndianBinaryPly) {
  TempDir dir;
  std::string data =
      "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
      "property double z\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n";
  auto put = [&data](const void* p, size_t n) {
    const char* c = static_cast<const char*>(p);
    for (size_t i = 0; i < n; ++i) data.push_back(c[n - 1 - i]);  // host little → big endian
  };
  const double coords[9] = {0.1, 0.2, 0.3, 1, 2, 3, -4, 5.5, 6};
  for (double c : coords) put(&c, 8);
  data.push_back(3);
  for (uint32_t i : {2u, 0u, 1u}) put(&i, 4);
  WriteText(dir / "be.ply", data);
  const Mesh m = ReadMesh(dir / "be.ply");
  EXPECT_EQ(m.vertices(0, 1), 0.2);
  EXPECT_EQ(m.vertices(2, 0), -4);
  EXPECT_EQ(m.faces.row(0), Eigen::RowVector3i(2, 0, 1));
}

TEST(Mesh, OffVariants) {
  TempDir dir;
  WriteText(dir / "a.off", "OFF\n# comment\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0.5 1\n4 0 1 2 3\n3 0 1 4 255 0 0\n");
  Mesh m = ReadMesh(dir / "a.off");
  ASSERT_EQ(m.num_vertices(), 5);
  ASSERT_EQ(m.num_faces(), 3);
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(0, 2, 3));
  WriteText(dir / "c.off", "COFF 3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n");
  m = ReadMesh(dir / "c.off");
  ASSERT_EQ(m.colors.rows(), 3);
  EXPECT_EQ(m.colors.row(1), Eigen::RowVector3d(0, 1, 0));
  WriteText(dir / "extra.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "extra.off"); }, dir / "extra.off");
  WriteText(dir / "short.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "short.off"); }, dir / "short.off");
  WriteText(dir / "counts.off", "OFF\n9223372036854775807 9223372036854775807 0\n0 0 0\n");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "counts.off"); }, dir / "counts.off");
  WriteText(dir / "range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "range.off"); }, dir / "range.off");
}

std::string Base64(const std::string& in) {
  static const char* kTable = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    uint32_t n = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    for (int k = 3; k >= 0; --k) out += kTable[(n >> (6 * k)) & 63];
  }
  if (i + 1 == in.size()) {
    uint32_t n = uint8_t(in[i]) << 16;
    out += kTable[(n >> 18) & 63];
    out += kTable[(n >> 12) & 63];
    out += "==";
  } else if (i + 2 == in.size()) {
    uint32_t n = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += kTable[(n >> 18) & 63];
    out += kTable[(n >> 12) & 63];
    out += kTable[(n >> 6) & 63];
    out += '=';
  }
  return out;
}

TEST(Mesh, GltfThroughAssimpKeepsVertexOrderAndAppliesNodeTransforms) {
  TempDir dir;
  // 4 vertices (two at the same position), 2 triangles, node translation (10, 0, 0).
  const float pos[12] = {0, 0, 0, 1, 0, 0, 1, 0, 0, 0, 1, 0};
  const uint16_t idx[6] = {0, 1, 3, 2, 3, 1};
  std::string buffer(reinterpret_cast<const char*>(pos), sizeof(pos));
  buffer.append(reinterpret_cast<const char*>(idx), sizeof(idx));
  const std::string gltf = R"({
 "asset": {"version": "2.0"},
 "scene": 0, "scenes": [{"nodes": [0]}],
 "nodes": [{"mesh": 0, "translation": [10, 0, 0]}],
 "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}]}],
 "buffers": [{"byteLength": 60, "uri": "data:application/octet-stream;base64,)" +
                           Base64(buffer) + R"("}],
 "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48, "target": 34962},
                 {"buffer": 0, "byteOffset": 48, "byteLength": 12, "target": 34963}],
 "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                "min": [0, 0, 0], "max": [1, 1, 0]},
               {"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}]
})";
  WriteText(dir / "quad.gltf", gltf);
  const Mesh m = ReadMesh(dir / "quad.gltf");
  ASSERT_EQ(m.num_vertices(), 4);
  ASSERT_EQ(m.num_faces(), 2);
  MatX3i expected(2, 3);
  expected << 0, 1, 3, 2, 3, 1;
  EXPECT_EQ(m.faces, expected);
  for (int v = 0; v < 4; ++v) {
    EXPECT_EQ(m.vertices(v, 0), pos[3 * v] + 10);
    EXPECT_EQ(m.vertices(v, 1), pos[3 * v + 1]);
  }
  // The same scene as binary glTF (GLB): 12-byte header, JSON chunk, BIN chunk.
  {
    std::string json = gltf;
    const std::string uri_start = "\"uri\": \"data:";
    const size_t a = json.find(uri_start), b = json.find('"', a + uri_start.size());
    json.erase(a, b + 1 - a);  // no "uri": the buffer is the BIN chunk
    json.replace(json.find("\"byteLength\": 60, "), 18, "\"byteLength\": 60");
    while (json.size() % 4) json += ' ';
    std::string bin = buffer;
    while (bin.size() % 4) bin += '\0';
    std::string glb;
    auto put32 = [&glb](uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
    put32(0x46546C67);  // "glTF"
    put32(2);
    put32(static_cast<uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
    put32(static_cast<uint32_t>(json.size()));
    put32(0x4E4F534A);  // "JSON"
    glb += json;
    put32(static_cast<uint32_t>(bin.size()));
    put32(0x004E4942);  // "BIN"
    glb += bin;
    WriteText(dir / "quad.glb", glb);
    const Mesh g = ReadMesh(dir / "quad.glb");
    EXPECT_EQ(g.faces, expected);
    EXPECT_EQ(g.vertices, m.vertices);
  }
  EXPECT_FALSE(ReadBaseColorTexture(dir / "quad.gltf").found());  // no material at all
  WriteText(dir / "junk.glb", "glTF but not really");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "junk.glb"); }, dir / "junk.glb");
  ExpectThrowNaming<FormatError>([&] { ReadBaseColorTexture(dir / "junk.glb"); }, dir / "junk.glb");
}

// A GLB written by Blender 3.4's own glTF exporter (tests/data/gltf/README.md): a quad modelled
// in Blender's Z-up world, UVs (x / 2, y) with Blender's bottom-left origin, an embedded 2×2 PNG
// (top row red, green; bottom row blue, white). ReadMesh returns the positions as glTF stores
// them (+Y up: Blender's (x, y, z) as (x, z, -y)) and the UVs back in the bottom-left convention
// (assimp undoes glTF's top-left origin); ReadBaseColorTexture returns the embedded image.
TEST(Mesh, GlbFromBlendersExporterUvOriginAxesAndEmbeddedTexture) {
  const fs::path glb = fs::path(testing::EnvOr("PAW4D_SOURCE_DIR", ".")) / "tests/data/gltf/blender_textured_quad.glb";
  const Mesh m = ReadMesh(glb);
  ASSERT_EQ(m.num_faces(), 2);
  ASSERT_EQ(m.uvs.rows(), m.num_vertices());
  for (int i = 0; i < m.num_vertices(); ++i) {
    const double x = m.vertices(i, 0), y = -m.vertices(i, 2), z = m.vertices(i, 1);  // Blender's axes
    EXPECT_NEAR(z, 0.5 * y, 1e-6) << i;
    EXPECT_NEAR(m.uvs(i, 0), x / 2, 1e-6) << i;
    EXPECT_NEAR(m.uvs(i, 1), y, 1e-6) << i;
  }
  const BaseColorTexture t = ReadBaseColorTexture(glb);
  ASSERT_TRUE(t.found());
  EXPECT_TRUE(t.uri.empty());
  EXPECT_EQ(t.extension, ".png");
  const std::vector<uchar> bytes(t.embedded_bytes.begin(), t.embedded_bytes.end());
  const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_EQ(image.size(), cv::Size(2, 2));
  EXPECT_EQ(image.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 255));      // top-left red (BGR)
  EXPECT_EQ(image.at<cv::Vec3b>(0, 1), cv::Vec3b(0, 255, 0));      // top-right green
  EXPECT_EQ(image.at<cv::Vec3b>(1, 0), cv::Vec3b(255, 0, 0));      // bottom-left blue
  EXPECT_EQ(image.at<cv::Vec3b>(1, 1), cv::Vec3b(255, 255, 255));  // bottom-right white
}

TEST(Mesh, ValidationCountsOnCubeOpenCubeAndNonManifold) {
  Mesh cube = Cube();
  MeshReport r = ValidateMesh(cube);
  EXPECT_EQ(r.num_vertices, 8);
  EXPECT_EQ(r.num_faces, 12);
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.degenerate_faces, 0);
  EXPECT_TRUE(r.watertight());
  EXPECT_NE(r.Summary().find("watertight"), std::string::npos);

  Mesh open = cube;  // drop the top (z = 1) face: a square hole of 4 boundary edges
  open.faces = MatX3i(10, 3);
  open.faces << cube.faces.topRows(2), cube.faces.bottomRows(8);
  r = ValidateMesh(open);
  EXPECT_EQ(r.boundary_edges, 4);
  EXPECT_FALSE(r.watertight());

  Mesh fin = cube;  // a third face on edge 0-1, to a new vertex
  fin.vertices.conservativeResize(9, 3);
  fin.vertices.row(8) << 0.5, -1, -1;
  fin.faces.conservativeResize(13, 3);
  fin.faces.row(12) << 0, 1, 8;
  r = ValidateMesh(fin);
  EXPECT_EQ(r.non_manifold_edges, 1);
  EXPECT_EQ(r.boundary_edges, 2);

  Mesh bad = cube;
  bad.vertices(3, 2) = std::nan("");
  bad.faces.conservativeResize(15, 3);
  bad.faces.row(12) << 0, 0, 1;   // repeated index
  bad.faces.row(13) << 0, 1, 99;  // out of range
  bad.vertices.conservativeResize(9, 3);
  bad.vertices.row(8) << 2, 0, 0;  // collinear with 0 and 1: zero area
  bad.faces.row(14) << 0, 1, 8;
  r = ValidateMesh(bad);
  EXPECT_EQ(r.non_finite_vertices, 1);
  EXPECT_EQ(r.bad_indices, 1);
  EXPECT_EQ(r.degenerate_faces, 2);
  EXPECT_FALSE(r.watertight());
}

TEST(Mesh, CheckMeshRejectsUnusableMeshes) {
  Mesh m = Cube();
  EXPECT_NO_THROW(CheckMesh(m, "cube"));
  Mesh nan = m;
  nan.vertices(2, 0) = INFINITY;
  EXPECT_THROW(CheckMesh(nan, "cube"), ValueError);
  Mesh range = m;
  range.faces(3, 1) = 8;
  EXPECT_THROW(CheckMesh(range, "cube"), ValueError);
  Mesh attr = m;
  attr.colors = MatX3d::Zero(7, 3);
  EXPECT_THROW(CheckMesh(attr, "cube"), FormatError);
  EXPECT_THROW(CheckMesh(Mesh{}, "empty"), FormatError);
  TempDir dir;
  EXPECT_THROW(WritePly(dir / "x.ply", nan), ValueError);
}

TEST(Mesh, BadFilesGiveFormatErrorsNamingTheFile) {
  TempDir dir;
  WritePly(dir / "good.ply", RandomMesh(100, 100, 3));
  const std::string good = ReadFileBytes(dir / "good.ply");
  // Truncated body.
  WriteText(dir / "truncated.ply", good.substr(0, good.size() - 7));
  std::string what = ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "truncated.ply"); }, dir / "truncated.ply");
  EXPECT_NE(what.find("face"), std::string::npos) << what;
  // Truncated header.
  WriteText(dir / "header.ply", good.substr(0, 40));
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "header.ply"); }, dir / "header.ply");
  // Oversized: bytes after the last element.
  WriteText(dir / "oversized.ply", good + "garbage");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "oversized.ply"); }, dir / "oversized.ply");
  // Wrong count: a header claiming 10^12 vertices must not try to allocate them.
  std::string huge = good;
  huge.replace(huge.find("element vertex 100"), 18, "element vertex 1000000000000");
  WriteText(dir / "huge.ply", huge);
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "huge.ply"); }, dir / "huge.ply");
  // An element without properties and an absurd count takes no bytes and no time.
  WriteText(dir / "empty_element.ply",
            "ply\nformat binary_little_endian 1.0\nelement nothing 1000000000000\nelement vertex 3\n"
            "property float x\nproperty float y\nproperty float z\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n" +
                std::string(36, '\0') + std::string("\x03\x00\x00\x00\x00\x01\x00\x00\x00\x02\x00\x00\x00", 13));
  EXPECT_EQ(ReadMesh(dir / "empty_element.ply").num_faces(), 1);
  // Out-of-range face index.
  WriteText(dir / "range.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "range.ply"); }, dir / "range.ply");
  // NaN vertex.
  WriteText(dir / "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
  what = ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "nan.obj"); }, dir / "nan.obj");
  EXPECT_NE(what.find("not finite"), std::string::npos) << what;
  // Out-of-range OBJ index, zero index, garbage number.
  WriteText(dir / "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n");
  what = ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "range.obj"); }, dir / "range.obj");
  EXPECT_NE(what.find("line 4"), std::string::npos) << what;
  WriteText(dir / "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "zero.obj"); }, dir / "zero.obj");
  WriteText(dir / "text.obj", "v 0 0 zero\n");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "text.obj"); }, dir / "text.obj");
  // No faces at all.
  WriteText(dir / "points.obj", "v 0 0 0\nv 1 0 0\n");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "points.obj"); }, dir / "points.obj");
  // Empty files of every kind.
  for (const char* name : {"empty.obj", "empty.ply", "empty.off", "empty.glb"}) {
    WriteText(dir / name, "");
    ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / name); }, dir / name);
  }
  // Unknown extension; missing file.
  WriteText(dir / "mesh.xyz", "1 2 3\n");
  ExpectThrowNaming<FormatError>([&] { ReadMesh(dir / "mesh.xyz"); }, dir / "mesh.xyz");
  ExpectThrowNaming<IoError>([&] { ReadMesh(dir / "missing.ply"); }, dir / "missing.ply");
  ExpectThrowNaming<IoError>([&] { ReadMesh(dir / "missing.glb"); }, dir / "missing.glb");
}

TEST(Mesh, EveryTruncationOfAPlyOrOffFileIsAFormatError) {
  TempDir dir;
  Mesh m = Cube();
  m.colors = MatX3d::Constant(8, 3, 0.5);
  WritePly(dir / "cube.ply", m);
  const std::string ply = ReadFileBytes(dir / "cube.ply");
  const size_t body = ply.find("end_header\n") + 11;
  for (size_t n = 0; n < ply.size(); n += n < body ? 5 : 1) {  // every 5th header byte, every body byte
    WriteText(dir / "cut.ply", ply.substr(0, n));
    EXPECT_THROW(ReadMesh(dir / "cut.ply"), FormatError) << "cut at " << n;
  }
  const std::string off = "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";
  for (size_t n = 0; n + 1 < off.size(); ++n) {  // (only the final newline may go)
    WriteText(dir / "cut.off", off.substr(0, n));
    EXPECT_THROW(ReadMesh(dir / "cut.off"), FormatError) << "cut at " << n;
  }
  // Random byte corruption: an error or a valid mesh, never a crash.
  std::mt19937 rng(4);
  for (int trial = 0; trial < 100; ++trial) {
    std::string bad = ply;
    for (int k = 0; k < 3; ++k) bad[rng() % bad.size()] = static_cast<char>(rng());
    WriteText(dir / "bad.ply", bad);
    try {
      const Mesh r = ReadMesh(dir / "bad.ply");
      CheckMesh(r, "bad.ply");
    } catch (const Error&) {
    }
  }
}

TEST(Mesh, VertexNormalsPointOutwardAndAreUnit) {
  Mesh cube = Cube();
  cube.vertices.array() -= 0.5;  // centred at the origin
  cube.vertices.conservativeResize(9, 3);
  cube.vertices.row(8) << 5, 5, 5;  // isolated vertex
  const MatX3d n = ComputeVertexNormals(cube.vertices, cube.faces);
  for (int v = 0; v < 8; ++v) {
    EXPECT_NEAR(n.row(v).norm(), 1.0, 1e-12);
    // Each corner's normal lies in its octant: along its position, up to area weighting.
    EXPECT_GT(n.row(v).dot(cube.vertices.row(v)), 0.5);
  }
  EXPECT_EQ(n.row(8).norm(), 0.0);
  // A flat quad: exactly +z.
  MatX3d V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  MatX3i F(2, 3);
  F << 0, 1, 2, 0, 2, 3;
  const MatX3d nq = ComputeVertexNormals(V, F);
  for (int v = 0; v < 4; ++v) EXPECT_EQ(nq.row(v), Eigen::RowVector3d(0, 0, 1));
}

}  // namespace
}  // namespace paw4d
