// Prior importers: MegaSaM cameras/depth, SAM masks (PNG, logits, COCO RLE), Hunyuan3D meshes
// (GLB written here byte by byte, OBJ + MTL), AniMer+ pose initialisation, dense features.
#include "baselines_io/priors.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "baselines_io/methods.h"
#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "fixtures.h"
#include "model/model.h"
#include "tests/test_util.h"

namespace paw4d::io {
namespace {

using paw4d::testing::TempDir;
using namespace paw4d::io::testing;

Json PriorEntry(const fs::path& dir, const std::string& seq, const std::string& kind) {
  Json m = ReadJson(dir / "manifest.json");
  EXPECT_EQ(m["format"], "paw4d.priors");
  return m["sequences"][seq]["priors"][kind];
}

// ---- MegaSaM -------------------------------------------------------------------------------

// IEEE half bit patterns written by hand (not through the library's converter).
uint16_t HalfBits(double v) {
  if (v == 1.5) return 0x3E00;
  if (v == 2.25) return 0x4080;
  if (v == 0.5) return 0x3800;
  if (v == 100.0) return 0x5640;
  ADD_FAILURE() << "no half pattern for " << v;
  return 0;
}

TEST(MegasamPrior, CamerasResizedDepthKeptScaleArbitrary) {
  TempDir tmp;
  const int T = 2, h = 4, w = 6;
  const double vals[4] = {1.5, 2.25, 0.5, 100.0};
  NpyArray depths;
  depths.dtype = DType::kFloat16;
  depths.shape = {T, h, w};
  depths.bytes.resize(T * h * w * 2);
  std::vector<double> expected;
  for (int i = 0; i < T * h * w; ++i) {
    uint16_t b = HalfBits(vals[i % 4]);
    std::memcpy(depths.bytes.data() + 2 * i, &b, 2);
    expected.push_back(vals[i % 4]);
  }
  NpzArchive npz;
  npz["depths"] = depths;
  npz["images"] = NpyArray::FromInt64(std::vector<int64_t>(T * h * w * 3, 7), {T, h, w, 3}, DType::kUInt8);
  npz["intrinsic"] = NpyArray::FromDoubles({5, 0, 3, 0, 5.5, 2, 0, 0, 1}, {3, 3}, DType::kFloat32);
  std::mt19937 rng(2);
  std::vector<Mat4d> c2w;
  std::vector<double> flat;
  for (int t = 0; t < T; ++t) {
    Mat4d m = Mat4d::Identity();
    m.topLeftCorner<3, 3>() = RandomRotation(rng);
    m.topRightCorner<3, 1>() = Vec3d(0.1 * t, 0.2, -0.3);
    c2w.push_back(m);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) flat.push_back(m(r, c));
  }
  npz["cam_c2w"] = NpyArray::FromDoubles(flat, {T, 4, 4}, DType::kFloat32);
  WriteNpz(tmp / "fox_sgd_cvd_hr.npz", npz);

  PriorOptions o;
  o.input = tmp / "fox_sgd_cvd_hr.npz";
  o.out = tmp / "priors";
  o.seq = "fox_walk_follow";
  o.width = 12;
  o.height = 8;
  ImportMegasamPrior(o);
  CameraSequence cams = ReadCameras(o.out / o.seq / "cameras.json");
  ASSERT_EQ(cams.frames.size(), 2u);
  const Intrinsics& k = cams.frames[0].intrinsics;
  // Principal point (3, 2) in pixel-index coordinates at 6x4 (as MegaSaM's cvd_opt.py uses
  // K), doubled about pixel corners: (3.5·2 − 0.5, 2.5·2 − 0.5). 6x4 is not MegaSaM's resize of
  // 12x8, so the depth maps are taken as the whole frame scaled.
  EXPECT_NEAR(k.fx, 10, 1e-6);
  EXPECT_NEAR(k.fy, 11, 1e-6);
  EXPECT_NEAR(k.cx, 6.5, 1e-6);
  EXPECT_NEAR(k.cy, 4.5, 1e-6);
  EXPECT_EQ(k.width, 12);
  for (int t = 0; t < T; ++t) EXPECT_LT((cams.frames[t].world_from_camera.matrix() - c2w[t]).norm(), 1e-5);
  for (int t = 0; t < T; ++t) {
    cv::Mat z = ReadExr(o.out / o.seq / "depth" / FrameFileName(t, ".exr"));
    ASSERT_EQ(z.cols, w);
    ASSERT_EQ(z.rows, h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) EXPECT_EQ(z.at<float>(y, x), expected[(t * h + y) * w + x]);
  }
  Json depth = PriorEntry(o.out, o.seq, "depth");
  EXPECT_EQ(depth["depth_scale"], "arbitrary");
  EXPECT_EQ(depth["width"], w);
  EXPECT_NEAR(depth["intrinsics"]["cx"].get<double>(), 3.0, 1e-9);  // the stored K, unchanged
  EXPECT_EQ(PriorEntry(o.out, o.seq, "cameras")["scale"], "arbitrary");
  EXPECT_EQ(ReadJson(o.out / "manifest.json")["sequences"][o.seq]["image_width"], 12);
  // Wrong frame count for the sequence.
  o.frames.num_frames = 3;
  EXPECT_THROW(ImportMegasamPrior(o), ValueError);
  // Missing key.
  npz.erase("cam_c2w");
  WriteNpz(tmp / "bad.npz", npz);
  o.frames.num_frames = -1;
  o.input = tmp / "bad.npz";
  EXPECT_THROW(ImportMegasamPrior(o), FormatError);
}

// MegaSaM's own resolution for a 16:9 video (camera_tracking_scripts/test_demo.py): frames
// resized to int(W·r)×int(H·r), r = √(384·512/(W·H)) → 591×332, then cropped at the top left to
// 584×328 with K only scaled. The full-frame camera must undo the resize (591, not 584, wide).
TEST(MegasamPrior, StoredResolutionIsMegasamsResizeThenCrop) {
  TempDir tmp;
  const int W = 160, H = 90, w = 584, h = 328, w1 = 591, h1 = 332;
  NpyArray depths;
  depths.dtype = DType::kFloat16;
  depths.shape = {1, h, w};
  depths.bytes.resize(static_cast<size_t>(h) * w * 2);
  for (int i = 0; i < h * w; ++i) {
    const uint16_t b = HalfBits(2.25);
    std::memcpy(depths.bytes.data() + 2 * i, &b, 2);
  }
  const double fx = 450, fy = 452, cx = 296.0, cy = 167.5;  // pixel-index coordinates of the 584×328 maps
  NpzArchive npz;
  npz["depths"] = depths;
  npz["intrinsic"] = NpyArray::FromDoubles({fx, 0, cx, 0, fy, cy, 0, 0, 1}, {3, 3}, DType::kFloat64);
  npz["cam_c2w"] = NpyArray::FromDoubles({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}, {1, 4, 4}, DType::kFloat64);
  WriteNpz(tmp / "v_sgd_cvd_hr.npz", npz);
  PriorOptions o;
  o.input = tmp / "v_sgd_cvd_hr.npz";
  o.out = tmp / "priors";
  o.seq = "fox_walk_follow";
  o.width = W;
  o.height = H;
  ImportMegasamPrior(o);
  const Intrinsics k = ReadCameras(o.out / o.seq / "cameras.json").frames[0].intrinsics;
  // A camera-frame point seen at stored pixel index (u, v) is at original pixel centre
  // (u + 0.5)·W/w1 − 0.5 (cv2.resize maps pixel centres so; the crop keeps indices).
  for (const Vec3d& x : {Vec3d(0.3, -0.2, 2.0), Vec3d(-0.5, 0.4, 3.0)}) {
    const double u = fx * x.x() / x.z() + cx, v = fy * x.y() / x.z() + cy;
    EXPECT_NEAR(k.fx * x.x() / x.z() + k.cx, (u + 0.5) * W / w1 - 0.5, 1e-9);
    EXPECT_NEAR(k.fy * x.y() / x.z() + k.cy, (v + 0.5) * H / h1 - 0.5, 1e-9);
  }
  EXPECT_EQ(k.width, W);
  EXPECT_EQ(PriorEntry(o.out, o.seq, "cameras")["source_resize"], "megasam: 160x90 resized to 591x332, cropped to 584x328");
}

// ---- SAM -----------------------------------------------------------------------------------

// pycocotools' rleToString, written from its description, for round trips.
std::string EncodeRle(const std::vector<int64_t>& cnts) {
  std::string s;
  for (size_t i = 0; i < cnts.size(); ++i) {
    int64_t x = cnts[i];
    if (i > 2) x -= cnts[i - 2];
    bool more = true;
    while (more) {
      int64_t c = x & 0x1f;
      x >>= 5;
      more = (c & 0x10) ? x != -1 : x != 0;
      if (more) c |= 0x20;
      s += static_cast<char>(c + 48);
    }
  }
  return s;
}

TEST(Rle, ColumnMajorRunsAndCompressedCounts) {
  // 3x4 mask, column-major runs: 2 background, 3 animal, 7 background.
  Json rle = {{"size", {3, 4}}, {"counts", {2, 3, 7}}};
  cv::Mat m = DecodeCocoRle(rle, "t");
  // Column-major: indices 2,3,4 → (row 2, col 0), (row 0, col 1), (row 1, col 1).
  EXPECT_EQ(m.at<uint8_t>(2, 0), 255);
  EXPECT_EQ(m.at<uint8_t>(0, 1), 255);
  EXPECT_EQ(m.at<uint8_t>(1, 1), 255);
  EXPECT_EQ(m.at<uint8_t>(0, 0), 0);
  EXPECT_EQ(m.at<uint8_t>(2, 1), 0);
  EXPECT_EQ(cv::countNonZero(m), 3);
  // Compressed string of a random mask (long runs and deltas of both signs).
  std::mt19937 rng(4);
  const int h = 37, w = 23;
  std::vector<int64_t> counts;
  int64_t total = 0;
  std::uniform_int_distribution<int> run(0, 60);
  while (total < h * w) {
    int64_t r = std::min<int64_t>(run(rng), h * w - total);
    counts.push_back(r);
    total += r;
  }
  Json compressed = {{"size", {h, w}}, {"counts", EncodeRle(counts)}};
  Json list = {{"size", {h, w}}, {"counts", counts}};
  cv::Mat a = DecodeCocoRle(compressed, "t"), b = DecodeCocoRle(list, "t");
  EXPECT_EQ(cv::countNonZero(a != b), 0);
  // Runs that do not cover the mask exactly are an error.
  EXPECT_THROW(DecodeCocoRle(Json{{"size", {3, 4}}, {"counts", {2, 3}}}, "t"), FormatError);
  EXPECT_THROW(DecodeCocoRle(Json{{"size", {3, 4}}, {"counts", {20}}}, "t"), FormatError);
  EXPECT_THROW(DecodeCocoRle(Json{{"counts", {12}}}, "t"), FormatError);
}

TEST(SamPrior, PngLogitsAndRleBecomeBinaryMasks) {
  TempDir tmp;
  const int W = 8, H = 6;
  cv::Mat truth(H, W, CV_8UC1, cv::Scalar(0));
  truth(cv::Rect(2, 1, 4, 3)).setTo(255);
  // PNG with value 200 (not 255) for the animal, 3 frames.
  for (int t = 0; t < 3; ++t) {
    cv::Mat m = truth / 255 * 200;
    WritePng(tmp / "png" / fmt::format("{:05d}.png", t), m);
  }
  SamOptions o;
  o.input = tmp / "png";
  o.out = tmp / "priors";
  o.seq = "s";
  ImportSamPrior(o);
  for (int t = 0; t < 3; ++t) {
    cv::Mat m = ReadImage(o.out / "s" / "masks" / FrameFileName(t, ".png"));
    EXPECT_EQ(cv::countNonZero(m != truth), 0);
  }
  EXPECT_EQ(PriorEntry(o.out, "s", "masks")["source_kind"], "png");
  // Logits (1, H, W): positive inside.
  std::vector<double> logits;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) logits.push_back(truth.at<uint8_t>(y, x) ? 3.5 : -0.25);
  for (int t = 0; t < 3; ++t) WriteNpy(tmp / "logits" / fmt::format("{}.npy", t), NpyArray::FromDoubles(logits, {1, H, W}, DType::kFloat32));
  o.input = tmp / "logits";
  o.out = tmp / "priors2";
  ImportSamPrior(o);
  EXPECT_EQ(cv::countNonZero(ReadImage(o.out / "s" / "masks" / "000002.png") != truth), 0);
  EXPECT_EQ(PriorEntry(o.out, "s", "masks")["threshold"], 0.0);
  // RLE JSON (SAM automatic-mask style list of annotations), resized to 16x12 (nearest).
  std::vector<int64_t> counts;
  uint8_t cur = 0;
  int64_t n = 0;
  for (int x = 0; x < W; ++x)
    for (int y = 0; y < H; ++y) {
      uint8_t v = truth.at<uint8_t>(y, x) ? 1 : 0;
      if (v != cur) {
        counts.push_back(n);
        n = 0;
        cur = v;
      }
      ++n;
    }
  counts.push_back(n);
  Json ann = Json::array({{{"segmentation", {{"size", {H, W}}, {"counts", EncodeRle(counts)}}}, {"area", 12}}});
  for (int t = 0; t < 3; ++t) WriteJson(tmp / "rle" / fmt::format("{}.json", t), ann);
  o.input = tmp / "rle";
  o.out = tmp / "priors3";
  o.width = 16;
  o.height = 12;
  ImportSamPrior(o);
  cv::Mat big = ReadImage(o.out / "s" / "masks" / "000001.png");
  ASSERT_EQ(big.cols, 16);
  cv::Mat up(12, 16, CV_8UC1);  // nearest-neighbour ×2
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 16; ++x) up.at<uint8_t>(y, x) = truth.at<uint8_t>(y / 2, x / 2);
  EXPECT_EQ(cv::countNonZero(big != up), 0);
  // Object index out of range.
  o.object_index = 3;
  EXPECT_THROW(ImportSamPrior(o), ValueError);
}

// ---- Hunyuan3D -----------------------------------------------------------------------------

// A 2x2 texture: top-left red, top-right green, bottom-left blue, bottom-right white (BGR).
cv::Mat QuadTexture() {
  cv::Mat tex(2, 2, CV_8UC3);
  tex.at<cv::Vec3b>(0, 0) = {0, 0, 255};
  tex.at<cv::Vec3b>(0, 1) = {0, 255, 0};
  tex.at<cv::Vec3b>(1, 0) = {255, 0, 0};
  tex.at<cv::Vec3b>(1, 1) = {255, 255, 255};
  return tex;
}
const Vec3d kQuadColors[4] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};  // RGB of vertices 0..3
const float kQuadPositions[4][3] = {{0.1f, 0.2f, 0.9f}, {0.5f, 0.2f, 0.9f}, {0.1f, -0.4f, 0.7f}, {0.5f, -0.4f, 0.6f}};

// A GLB (glTF 2.0 binary) of a textured quad, written byte by byte. glTF UV (0,0) is the
// top-left of the image: vertex 0 samples the top-left texel, vertex 3 the bottom-right one.
void WriteQuadGlb(const fs::path& path, const fs::path& tmp_png) {
  WritePng(tmp_png, QuadTexture());
  std::string png = ReadFileBytes(tmp_png);
  const float uv[4][2] = {{0.25f, 0.25f}, {0.75f, 0.25f}, {0.25f, 0.75f}, {0.75f, 0.75f}};
  const uint16_t idx[6] = {0, 2, 1, 1, 2, 3};
  std::string bin;
  bin.append(reinterpret_cast<const char*>(kQuadPositions), 48);
  bin.append(reinterpret_cast<const char*>(uv), 32);
  bin.append(reinterpret_cast<const char*>(idx), 12);
  size_t png_offset = bin.size();  // 92, a multiple of 4
  bin += png;
  while (bin.size() % 4) bin += '\0';
  Json j = {{"asset", {{"version", "2.0"}}},
            {"scene", 0},
            {"scenes", {{{"nodes", {0}}}}},
            {"nodes", {{{"mesh", 0}}}},
            {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}}, {"indices", 2}, {"material", 0}}}}}}},
            {"materials", {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}}},
            {"textures", {{{"source", 0}}}},
            {"images", {{{"bufferView", 3}, {"mimeType", "image/png"}}}},
            {"accessors",
             {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}, {"min", {0.1, -0.4, 0.6}}, {"max", {0.5, 0.2, 0.9}}},
              {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}},
              {{"bufferView", 2}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}},
            {"bufferViews",
             {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
              {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 32}},
              {{"buffer", 0}, {"byteOffset", 80}, {"byteLength", 12}},
              {{"buffer", 0}, {"byteOffset", png_offset}, {"byteLength", png.size()}}}},
            {"buffers", {{{"byteLength", bin.size()}}}}};
  std::string json = j.dump();
  while (json.size() % 4) json += ' ';
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  std::string glb = "glTF" + u32(2) + u32(12 + 8 + json.size() + 8 + bin.size());
  glb += u32(json.size()) + u32(0x4E4F534A) + json;
  glb += u32(bin.size()) + u32(0x004E4942) + bin;
  WriteText(path, glb);
}

void ExpectQuadImported(const fs::path& priors, const std::string& seq, bool gltf_axes) {
  Mesh m = ReadMesh(priors / seq / "reference_mesh.ply");
  ASSERT_EQ(m.num_vertices(), 4);
  ASSERT_EQ(m.colors.rows(), 4);
  for (int i = 0; i < 4; ++i) {
    Vec3d p(kQuadPositions[i][0], kQuadPositions[i][1], kQuadPositions[i][2]);
    Vec3d expected = gltf_axes ? Vec3d(p.z(), p.x(), p.y()) : p;  // toolkit x = front, y = left, z = up
    EXPECT_LT((Vec3d(m.vertices.row(i).transpose()) - expected).norm(), 1e-6) << i;
    EXPECT_LT((Vec3d(m.colors.row(i).transpose()) - kQuadColors[i]).norm(), 1e-6) << "vertex " << i << " colour "
                                                                                  << m.colors.row(i);
  }
  Json e = PriorEntry(priors, seq, "reference_mesh");
  EXPECT_EQ(e["texture"], "vertex_colors");
  EXPECT_TRUE(fs::exists(priors / seq / "reference_texture.png"));
  // The UV OBJ reproduces the same colours through the OBJ convention.
  Mesh uvmesh = ReadMesh(priors / seq / "reference_mesh_uv.obj");
  ASSERT_EQ(uvmesh.uvs.rows(), 4);
}

TEST(HunyuanPrior, GlbAxesAndTextureColours) {
  TempDir tmp;
  WriteQuadGlb(tmp / "quad.glb", tmp / "tex_for_glb.png");
  HunyuanOptions o;
  o.input = tmp / "quad.glb";
  o.out = tmp / "priors";
  o.seq = "s";
  o.axes = SourceAxes::kGltf;  // the fixed map; the default "view" estimates the heading (hunyuan_test.cc)
  ImportHunyuanPrior(o);
  ExpectQuadImported(o.out, "s", true);
  Mat3d R = ToolkitFromGltfAxes();
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_LT((R * Vec3d(0, 1, 0) - Vec3d(0, 0, 1)).norm(), 1e-12);  // glTF up → toolkit up
  EXPECT_LT((R * Vec3d(0, 0, 1) - Vec3d(1, 0, 0)).norm(), 1e-12);  // glTF front → toolkit forward
  EXPECT_LT((R * Vec3d(1, 0, 0) - Vec3d(0, 1, 0)).norm(), 1e-12);  // glTF +X (model's left) → toolkit left
}

TEST(HunyuanPrior, ObjWithMtlTextureSameColours) {
  TempDir tmp;
  WritePng(tmp / "src" / "albedo.png", QuadTexture());
  // OBJ UVs: v = 0 at the bottom of the image, so the top-left texel is at (0.25, 0.75).
  std::string obj = "mtllib quad.mtl\nusemtl m\n";
  for (auto& p : kQuadPositions) obj += fmt::format("v {} {} {}\n", p[0], p[1], p[2]);
  obj += "vt 0.25 0.75\nvt 0.75 0.75\nvt 0.25 0.25\nvt 0.75 0.25\n";
  obj += "f 1/1 3/3 2/2\nf 2/2 3/3 4/4\n";
  WriteText(tmp / "src" / "quad.obj", obj);
  WriteText(tmp / "src" / "quad.mtl", "newmtl m\nmap_Kd albedo.png\n");
  HunyuanOptions o;
  o.input = tmp / "src" / "quad.obj";
  o.out = tmp / "priors";
  o.seq = "s";
  o.axes = SourceAxes::kToolkit;
  ImportHunyuanPrior(o);
  ExpectQuadImported(o.out, "s", false);
  EXPECT_THROW(ParseSourceAxes("y-up"), UsageError);  // parsed once, on the command line
  o.out.clear();
  EXPECT_THROW(ImportHunyuanPrior(o), UsageError);  // Check(): --out is required
}

// ---- AniMer+ pose initialisation ------------------------------------------------------------

TEST(AnimerPosePrior, RotationsBecomeAxisAngleWithFullImageCamera) {
  TempDir tmp;
  std::mt19937 rng(21);
  std::normal_distribution<double> n(0, 0.4);
  const int T = 3;
  std::vector<MatX3d> aa(T, MatX3d(35, 3));
  for (int t = 0; t < T; ++t) {
    std::vector<Mat3d> rots;
    for (int k = 0; k < 35; ++k) {
      aa[t].row(k) << n(rng), n(rng), n(rng);
      rots.push_back(model::AxisAngleToMatrix(aa[t].row(k).transpose()));
    }
    NpzArchive npz;
    // AniMer+ style: all 35 rotations in one (35,3,3) array.
    npz["pose"] = NpyArray::FromDoubles(Flatten(rots), {35, 3, 3}, DType::kFloat64);
    npz["betas"] = NpyArray::FromDoubles(std::vector<double>(41, 0.1 * t), {41}, DType::kFloat32);
    npz["pred_cam"] = NpyArray::FromDoubles({0.9, 0.0, 0.1}, {3}, DType::kFloat64);
    npz["box_center"] = NpyArray::FromDoubles({320.0, 240.0}, {2}, DType::kFloat64);
    npz["box_size"] = Scalar(256);
    WriteNpz(tmp / "dumps" / fmt::format("{}.npz", t), npz);
  }
  PosePriorOptions o;
  o.input = tmp / "dumps";
  o.out = tmp / "priors";
  o.seq = "s";
  o.width = 640;
  o.height = 480;
  ImportAnimerPosePrior(o);
  NpzArchive out = ReadNpz(o.out / "s" / "pose_init.npz");
  ASSERT_EQ(out.at("pose").shape, (std::vector<int64_t>{T, 35, 3}));
  auto pose = out.at("pose").ToDoubles();
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < 35; ++k)
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(pose[(t * 35 + k) * 3 + c], aa[t](k, c), 1e-5);
  auto g = out.at("global_orient").ToDoubles();
  EXPECT_NEAR(g[3], aa[1](0, 0), 1e-5);
  auto betas = out.at("betas").ToDoubles();
  ASSERT_EQ(betas.size(), 41u);
  EXPECT_NEAR(betas[0], 0.1, 1e-6);  // mean of 0, 0.1, 0.2
  auto transl = out.at("transl").ToDoubles();
  double f = 1000.0 / 256 * 640;
  EXPECT_NEAR(transl[2], 2 * f / (256 * 0.9), 1e-3);
  EXPECT_NEAR(transl[1], 0.1, 1e-6);  // box centred on the image: ty' = ty
  auto K = out.at("K").ToDoubles();
  EXPECT_NEAR(K[0], f, 1e-9);
  EXPECT_NEAR(K[2], 319.5, 1e-9);
  EXPECT_EQ(out.at("image_size").ToInt64(), (std::vector<int64_t>{640, 480}));
  Json e = PriorEntry(o.out, "s", "pose_init");
  EXPECT_EQ(e["rotation"], "axis-angle");
  EXPECT_EQ(e["num_betas"], 41);
  // Frame 1 without a dump: an error by default, valid = 0 with --allow-missing.
  fs::remove(tmp / "dumps" / "1.npz");
  o.frames.pattern = "(\\d+)\\.npz";
  o.frames.num_frames = 3;
  EXPECT_THROW(ImportAnimerPosePrior(o), ValueError);
  o.allow_missing = true;
  o.out = tmp / "priors_missing";
  ImportAnimerPosePrior(o);
  NpzArchive gap = ReadNpz(o.out / "s" / "pose_init.npz");
  EXPECT_EQ(gap.at("valid").ToInt64(), (std::vector<int64_t>{1, 0, 1}));
  EXPECT_EQ(gap.at("pose").ToDoubles()[35 * 3 + 4], 0.0);
  EXPECT_NEAR(gap.at("betas").ToDoubles()[0], 0.1, 1e-6);  // mean of 0 and 0.2
  EXPECT_EQ(PriorEntry(o.out, "s", "pose_init")["valid_frames"], 2);
  o.width = o.height = 0;
  EXPECT_THROW(ImportAnimerPosePrior(o), UsageError);  // dumps without img_size need the size
}

// ---- Features ------------------------------------------------------------------------------

TEST(FeaturePrior, ChwBecomesHwcWithStride) {
  TempDir tmp;
  const int C = 3, h = 2, w = 4;
  std::vector<double> v;
  for (int k = 0; k < C; ++k)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) v.push_back(100 * k + 10 * y + x);
  for (int t = 0; t < 2; ++t) WriteNpy(tmp / "feat" / fmt::format("{:04d}.npy", t), NpyArray::FromDoubles(v, {C, h, w}, DType::kFloat16));
  FeatureOptions o;
  o.input = tmp / "feat";
  o.out = tmp / "priors";
  o.seq = "s";
  o.width = 56;  // 4 cells of 14 pixels
  o.height = 28;
  o.name = "dinov2-vits14";
  ImportFeaturePrior(o);  // auto: (3, 2, 4) has the image's 2:1 aspect in its last two axes
  NpyArray a = ReadNpy(o.out / "s" / "features" / "000001.npy");
  ASSERT_EQ(a.shape, (std::vector<int64_t>{h, w, C}));
  EXPECT_EQ(a.dtype, DType::kFloat32);
  auto out = a.ToDoubles();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int k = 0; k < C; ++k) EXPECT_EQ(out[(y * w + x) * C + k], 100 * k + 10 * y + x);
  Json e = PriorEntry(o.out, "s", "features");
  EXPECT_EQ(e["layout"], "HWC");
  EXPECT_EQ(e["source_layout"], "CHW");
  EXPECT_DOUBLE_EQ(e["stride_x"].get<double>(), 14.0);
  EXPECT_EQ(e["channels"], C);
  // Ambiguous shape for auto: (4, 4, 4) on a square image.
  WriteNpy(tmp / "amb" / "0.npy", NpyArray::FromDoubles(std::vector<double>(64, 1.0), {4, 4, 4}, DType::kFloat32));
  o.input = tmp / "amb";
  o.out = tmp / "priors_amb";
  o.width = o.height = 28;
  EXPECT_THROW(ImportFeaturePrior(o), UsageError);
}

TEST(Priors, KindsMergeIntoOneManifest) {
  TempDir tmp;
  std::vector<double> v(2 * 3 * 4, 0.5);
  WriteNpy(tmp / "feat" / "0.npy", NpyArray::FromDoubles(v, {2, 3, 4}, DType::kFloat32));
  WritePng(tmp / "masks" / "0.png", cv::Mat(6, 8, CV_8UC1, cv::Scalar(255)));
  FeatureOptions f;
  f.input = tmp / "feat";
  f.out = tmp / "priors";
  f.seq = "s";
  f.layout = FeatureLayout::kHwc;
  f.stride = 2;
  f.width = 8;
  f.height = 6;
  ImportFeaturePrior(f);
  SamOptions s;
  s.input = tmp / "masks";
  s.out = tmp / "priors";
  s.seq = "s";
  ImportSamPrior(s);
  Json m = ReadJson(tmp / "priors" / "manifest.json");
  EXPECT_TRUE(m["sequences"]["s"]["priors"].contains("features"));
  EXPECT_TRUE(m["sequences"]["s"]["priors"].contains("masks"));
  // Two mask frames where the sequence has one: refused.
  WritePng(tmp / "masks" / "1.png", cv::Mat(6, 8, CV_8UC1, cv::Scalar(0)));
  EXPECT_THROW(ImportSamPrior(s), ValueError);
}

// ---- Options: enum-like values parsed once, Check() naming the option ------------------------

TEST(PriorOptions, EnumLikeValuesRoundTripThroughTheirNames) {
  for (SamMaskFormat f : {SamMaskFormat::kAuto, SamMaskFormat::kPng, SamMaskFormat::kLogits, SamMaskFormat::kRle})
    EXPECT_EQ(ParseSamMaskFormat(SamMaskFormatName(f)), f);
  for (SourceAxes a : {SourceAxes::kView, SourceAxes::kGltf, SourceAxes::kToolkit})
    EXPECT_EQ(ParseSourceAxes(SourceAxesName(a)), a);
  for (FeatureLayout l : {FeatureLayout::kAuto, FeatureLayout::kHwc, FeatureLayout::kChw})
    EXPECT_EQ(ParseFeatureLayout(FeatureLayoutName(l)), l);
  EXPECT_STREQ(SamMaskFormatName(SamMaskFormat::kLogits), "logits");  // the names the manifests record
  EXPECT_STREQ(SourceAxesName(SourceAxes::kView), "view");
  EXPECT_STREQ(FeatureLayoutName(FeatureLayout::kChw), "chw");
  paw4d::testing::ExpectError<UsageError>([] { ParseSamMaskFormat("jpeg"); }, "png | logits | rle");
  paw4d::testing::ExpectError<UsageError>([] { ParseFeatureLayout("whc"); }, "--layout");
}

TEST(PriorOptions, CheckNamesTheOption) {
  SamOptions s;
  s.input = "masks";
  s.out = "priors";
  s.seq = "fox";
  EXPECT_NO_THROW(s.Check());
  s.png_threshold = 300;
  paw4d::testing::ExpectError<UsageError>([&] { s.Check(); }, "--png-threshold");
  s.png_threshold = 127;
  s.width = 64;  // without --height
  paw4d::testing::ExpectError<UsageError>([&] { s.Check(); }, "--width/--height");
  s.width = 0;
  s.seq = "../up";
  paw4d::testing::ExpectError<UsageError>([&] { s.Check(); }, "is not a sequence name");
  PosePriorOptions p;
  p.input = "dumps";
  p.out = "priors";
  p.crop_size = 0;
  paw4d::testing::ExpectError<UsageError>([&] { p.Check(); }, "--crop-size");
  const PriorOptions& base = p;  // the importers call Check() through the base: the kind's checks run
  paw4d::testing::ExpectError<UsageError>([&] { base.Check(); }, "--crop-size");
  FeatureOptions f;
  f.input = "feat";
  paw4d::testing::ExpectError<UsageError>([&] { f.Check(); }, "--out");
}

}  // namespace
}  // namespace paw4d::io
