// Method importers on fixtures written in each method's own conventions: a known mesh placed with
// a known camera must come back where the method would have drawn it.
#include "baselines_io/methods.h"

#include <gtest/gtest.h>

#include <iterator>
#include <map>
#include <random>

#include "baselines_io/commands.h"
#include "cli/cli.h"
#include "core/errors.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "fixtures.h"
#include "model/model.h"
#include "tests/test_util.h"

namespace paw4d::io {
namespace {

using paw4d::testing::TempDir;
using namespace paw4d::io::testing;

// Reads PRED/<seq>: meshes and cameras; checks the manifest's basic fields.
struct Imported {
  std::vector<Mesh> meshes;
  CameraSequence cameras;
  Json manifest;
};
Imported ReadPrediction(const fs::path& pred, const std::string& seq) {
  Imported r;
  r.manifest = ReadJson(pred / "manifest.json");
  EXPECT_EQ(r.manifest["format"], "paw4d.prediction");
  for (int f = 0;; ++f) {
    fs::path p = pred / seq / "mesh" / FrameFileName(f, ".ply");
    if (!fs::exists(p)) break;
    r.meshes.push_back(ReadMesh(p));
  }
  if (fs::exists(pred / seq / "cameras.json")) r.cameras = ReadCameras(pred / seq / "cameras.json");
  return r;
}

// ---- AniMer OBJ ----------------------------------------------------------------------------

TEST(AnimerObj, OpenGlObjComesBackInOpenCvAndProjectsLikeAniMer) {
  TempDir tmp;
  const int W = 640, H = 480;
  const double f = 1000.0 / 256.0 * 640;  // AniMer's full-image focal length
  std::vector<MatX3d> truth;               // vertices in the OpenCV camera frame
  Mesh base = TestMesh(0.4);
  for (int t = 0; t < 3; ++t) {
    MatX3d v = base.vertices;
    for (int i = 0; i < v.rows(); ++i) v.row(i) += Eigen::RowVector3d(0.3 * t - 0.2, 0.1 * t, 12.0 + t);
    truth.push_back(v);
    // AniMer's demo: trimesh of (V + t) rotated 180° about x.
    MatX3d gl = v;
    gl.col(1) *= -1;
    gl.col(2) *= -1;
    WriteText(tmp / "animer" / fmt::format("frame{}_0.obj", t + 1), ObjText(gl, base.faces));
    WriteText(tmp / "animer" / fmt::format("frame{}_1.obj", t + 1), ObjText(gl * 2.0, base.faces));  // 2nd detection
  }
  AnimerOptions o;
  o.input = tmp / "animer";
  o.out = tmp / "pred";
  o.seq = "fox_walk_fixed";
  o.width = W;
  o.height = H;
  ImportAnimer(o);
  Imported r = ReadPrediction(o.out, o.seq);
  ASSERT_EQ(r.meshes.size(), 3u);
  ASSERT_EQ(r.cameras.frames.size(), 3u);
  EXPECT_EQ(r.manifest["method"], "AniMer");
  EXPECT_EQ(r.manifest["mesh_frame"], "camera");
  EXPECT_EQ(r.manifest["uses_gt_cameras"], false);
  for (int t = 0; t < 3; ++t) {
    const Camera& cam = r.cameras.frames[t];
    EXPECT_TRUE(cam.world_from_camera.isApprox(Isometry3d::Identity()));
    EXPECT_EQ(cam.intrinsics.width, W);
    for (int i = 0; i < truth[t].rows(); ++i) {
      Vec3d x = truth[t].row(i).transpose();
      EXPECT_LT((Vec3d(r.meshes[t].vertices.row(i).transpose()) - x).norm(), 1e-5);
      // AniMer/HMR projection: u = f·X/Z + W/2 in continuous coordinates (corners at integers).
      Vec2d expected(f * x.x() / x.z() + W / 2.0 - 0.5, f * x.y() / x.z() + H / 2.0 - 0.5);
      Vec2d got = cam.ProjectFromCamera(r.meshes[t].vertices.row(i).transpose());
      EXPECT_LT((got - expected).norm(), 1e-3) << "frame " << t << " vertex " << i;
    }
  }
  // Without the image size the camera is unknown: a usage error, not a guess.
  o.width = o.height = 0;
  EXPECT_THROW(ImportAnimer(o), UsageError);
  // A missing frame with --pattern is reported.
  o.width = W;
  o.height = H;
  o.frames.pattern = "frame(\\d+)_0\\.obj";
  o.frames.first_frame = 1;
  o.frames.num_frames = 4;
  EXPECT_THROW(ImportAnimer(o), ValueError);
}

TEST(AnimerObj, DatasetGivesSizeAndGtPlacement) {
  TempDir tmp;
  Mesh m = TestMesh(0.4);
  m.vertices.col(2).array() -= 10;  // OpenGL camera: in front is −z
  for (int t = 0; t < 3; ++t) WriteText(tmp / "in" / fmt::format("im{}_0.obj", t), ObjText(m.vertices, m.faces));
  CameraSequence gt;
  std::mt19937 rng(1);
  for (int t = 0; t < 3; ++t) {
    Camera c;
    c.intrinsics = Intrinsics::FromFocal(700, 320, 240);
    c.world_from_camera.linear() = RandomRotation(rng);
    c.world_from_camera.translation() = Vec3d(t, 1, 2);
    gt.frames.push_back(c);
  }
  WriteMiniDataset(tmp / "ds", "s", gt);
  AnimerOptions o;
  o.input = tmp / "in";
  o.out = tmp / "pred";
  o.seq = "s";
  o.dataset = tmp / "ds";
  o.gt_placement = true;
  ImportAnimer(o);
  Imported r = ReadPrediction(o.out, "s");
  EXPECT_EQ(r.manifest["uses_gt_cameras"], true);
  EXPECT_EQ(r.manifest["places_in_world"], false);  // GT poses are no recovered placement
  for (int t = 0; t < 3; ++t) {
    EXPECT_LT((r.cameras.frames[t].world_from_camera.matrix() - gt.frames[t].world_from_camera.matrix()).norm(), 1e-9);
    EXPECT_EQ(r.cameras.frames[t].intrinsics.width, 320);
    EXPECT_NEAR(r.cameras.frames[t].intrinsics.fx, 1000.0 / 256 * 320, 1e-9);  // AniMer's focal, not the GT's
  }
  // The dataset has 3 frames: a 4th OBJ is an extra frame.
  WriteText(tmp / "in" / "im3_0.obj", ObjText(m.vertices, m.faces));
  EXPECT_THROW(ImportAnimer(o), ValueError);
  o.seq = "unknown_seq";
  EXPECT_THROW(ImportAnimer(o), ValueError);
}

// ---- AniMer parameter dumps ----------------------------------------------------------------

TEST(AnimerParams, FullImageCameraAgreesWithTheCropCameraOnThePlaneZ0) {
  // For a point at model depth Z = 0 the full-image camera and the crop camera (focal 1000,
  // 256 crop, tz = 2·1000/(256·s), mapped to the box) must project identically.
  AnimerFrame fr;
  fr.pred_cam = Vec3d(0.7, 0.12, -0.08);
  fr.box_center = Vec2d(402.0, 170.0);
  fr.box_size = 190.0;
  const int W = 640, H = 480;
  Intrinsics K;
  Vec3d t = AnimerFullCameraTranslation(fr, W, H, 1000, 256, &K);
  for (Vec3d X : {Vec3d(0.3, -0.2, 0.0), Vec3d(-0.5, 0.4, 0.0)}) {
    // Crop camera, continuous crop pixels → continuous full pixels.
    double tzc = 2 * 1000 / (256 * fr.pred_cam[0]);
    double uc = 1000 * (X.x() + fr.pred_cam[1]) / tzc + 128, vc = 1000 * (X.y() + fr.pred_cam[2]) / tzc + 128;
    double u_full = fr.box_center.x() + (uc - 128) * fr.box_size / 256;
    double v_full = fr.box_center.y() + (vc - 128) * fr.box_size / 256;
    Camera cam;
    cam.intrinsics = K;
    Vec2d got = cam.ProjectFromCamera(X + t);
    EXPECT_NEAR(got.x(), u_full - 0.5, 1e-9);
    EXPECT_NEAR(got.y(), v_full - 0.5, 1e-9);
  }
  EXPECT_NEAR(K.fx, 1000.0 / 256 * 640, 1e-12);
  EXPECT_NEAR(K.cx, 319.5, 1e-12);
}

TEST(AnimerParams, DumpsArePosedWithTheModelAndPlaced) {
  TempDir tmp;
  model::ArticulatedModel model = TinySmalModel();
  model::SaveModel(tmp / "smal.npz", model);
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 0.2);
  const int W = 640, H = 480, T = 2;
  std::vector<model::ModelParams> truth;
  std::vector<AnimerFrame> frames;
  for (int t = 0; t < T; ++t) {
    model::ModelParams p = model::ModelParams::Zero(model);
    for (int k = 0; k < model.num_joints(); ++k) p.pose.row(k) << n(rng), n(rng), n(rng);
    p.betas = Eigen::VectorXd::Zero(model.num_betas());
    p.betas[0] = 0.5;
    std::vector<Mat3d> rots;
    for (int k = 0; k < model.num_joints(); ++k) rots.push_back(model::AxisAngleToMatrix(p.pose.row(k).transpose()));
    NpzArchive npz;
    npz["global_orient"] = NpyArray::FromDoubles(Flatten({rots[0]}), {1, 3, 3}, DType::kFloat32);
    npz["pose"] = NpyArray::FromDoubles(Flatten(std::vector<Mat3d>(rots.begin() + 1, rots.end())), {34, 3, 3}, DType::kFloat32);
    npz["betas"] = NpyArray::FromDoubles(std::vector<double>(p.betas.data(), p.betas.data() + p.betas.size()),
                                         {p.betas.size()}, DType::kFloat32);
    npz["pred_cam"] = NpyArray::FromDoubles({0.8, 0.05 * t, -0.1}, {3}, DType::kFloat32);
    npz["box_center"] = NpyArray::FromDoubles({300.0 + 20 * t, 260.0}, {2}, DType::kFloat32);
    npz["box_size"] = Scalar(200.0);
    npz["img_size"] = NpyArray::FromDoubles({W * 1.0, H * 1.0}, {2}, DType::kFloat32);
    WriteNpz(tmp / "dumps" / fmt::format("img_{:03d}.npz", t), npz);
    truth.push_back(p);
  }
  AnimerOptions o;
  o.input = tmp / "dumps";
  o.out = tmp / "pred";
  o.seq = "dog_trot_follow";
  o.model = tmp / "smal.npz";
  ImportAnimer(o);
  Imported r = ReadPrediction(o.out, o.seq);
  ASSERT_EQ(r.meshes.size(), static_cast<size_t>(T));
  EXPECT_EQ(r.manifest["joint_layout"], "smal35");
  NpyArray joints = ReadNpy(o.out / o.seq / "joints.npy");
  ASSERT_EQ(joints.shape, (std::vector<int64_t>{T, 35, 3}));
  auto jv = joints.ToDoubles();
  for (int t = 0; t < T; ++t) {
    // Reference placement (formulas of the AniMer/HMR2 demo, written out here).
    double s = 0.8, tx = 0.05 * t, ty = -0.1, b = 200, cx = 300.0 + 20 * t, cy = 260.0;
    double fl = 1000.0 / 256 * std::max(W, H);
    Vec3d tr(tx + 2 * (cx - W / 2.0) / (b * s), ty + 2 * (cy - H / 2.0) / (b * s), 2 * fl / (b * s));
    model::ModelParams p = truth[t];
    p.translation = tr;
    model::ModelOutput out = model::Forward(model, p);
    ASSERT_EQ(r.meshes[t].num_vertices(), model.num_vertices());
    double worst = 0;
    for (int i = 0; i < model.num_vertices(); ++i)
      worst = std::max(worst, (r.meshes[t].vertices.row(i) - out.vertices.row(i)).norm());
    EXPECT_LT(worst, 1e-4);  // float32 dump and PLY
    for (int k = 0; k < 35; ++k)
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(jv[(t * 35 + k) * 3 + c], out.joints(k, c), 1e-4);
    EXPECT_NEAR(r.cameras.frames[t].intrinsics.fx, fl, 1e-9);
  }
  // A model with the wrong number of betas for the dump, or a non-rotation, is refused.
  NpzArchive bad = ReadNpz(tmp / "dumps" / "img_000.npz");
  bad["pose"] = NpyArray::FromDoubles(std::vector<double>(34 * 9, 0.5), {34, 3, 3}, DType::kFloat32);
  WriteNpz(tmp / "dumps" / "img_000.npz", bad);
  EXPECT_THROW(ImportAnimer(o), ValueError);
  bad["pose"] = ReadNpz(tmp / "dumps" / "img_001.npz").at("pose");
  bad.erase("pred_cam");
  WriteNpz(tmp / "dumps" / "img_000.npz", bad);
  EXPECT_THROW(ImportAnimer(o), FormatError);
}

// ---- 3D-Fauna ------------------------------------------------------------------------------

// 3D-Fauna's projection of object point v: w2c = [R | t − (0,0,10)] with R = reshape(pose[:9])ᵀ,
// then the OpenGL perspective of 3DAnimals (mat[1][1] = 1/(−tan(fov/2)): the y flip), NDC →
// crop pixels (ndc+1)/2·256, crop → full frame by the box, and −0.5 for pixel centres.
Vec2d FaunaPixel(const std::vector<double>& pose, const Vec3d& v, const CropBox& box, double fov_deg = 25) {
  Mat3d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = pose[3 * c + r];  // transpose of the row-major 3x3
  Vec3d t(pose[9], pose[10], pose[11] - 10);
  Vec3d xc = R * v + t;  // OpenGL camera coordinates, looking down −z
  double y = std::tan(fov_deg * M_PI / 360);
  Eigen::Vector4d clip(xc.x() / y, xc.y() / -y, 0, -xc.z());
  double ndc_x = clip.x() / clip.w(), ndc_y = clip.y() / clip.w();
  double uc = (ndc_x + 1) / 2 * 256, vc = (ndc_y + 1) / 2 * 256;
  return Vec2d(box.x0 + uc * box.w / 256 - 0.5, box.y0 + vc * box.h / 256 - 0.5);
}

TEST(Fauna3d, MeshAndPoseProjectWhere3DFaunaDrawsThem) {
  TempDir tmp;
  std::mt19937 rng(5);
  Mesh obj = TestMesh(0.8);
  const int T = 3;
  std::vector<std::vector<double>> poses;
  std::vector<CropBox> boxes = {{100, 40, 240, 240}, {130.5, 60, 220, 220}, {90, 20, 300, 300}};
  std::string box_rows;
  for (int t = 0; t < T; ++t) {
    std::string prefix = fmt::format("{:07d}_{:10d}", 120000, t);
    Mat3d R = RandomRotation(rng, 0.6);
    std::vector<double> pose;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) pose.push_back(R(c, r));  // pose[0:9] = Rᵀ row-major
    pose.insert(pose.end(), {0.1 * t, -0.05, 0.3});
    std::string txt;
    for (double x : pose) txt += fmt::format("{:.17g}\n", x);
    WriteText(tmp / "fauna" / (prefix + "_pose.txt"), txt);
    WriteText(tmp / "fauna" / (prefix + "_mesh.obj"), ObjText(obj.vertices, obj.faces, /*fauna_quirk=*/true));
    WriteText(tmp / "fauna" / (prefix + "_arti_params.txt"), "0 0 0\n");
    WriteText(tmp / "boxes" / fmt::format("{:07d}_box.txt", t),
              fmt::format("{}, {}, {}, {}, {}, 640, 480, 1.0\n", t, boxes[t].x0, boxes[t].y0, boxes[t].w, boxes[t].h));
    poses.push_back(pose);
  }
  FaunaOptions o;
  o.input = tmp / "fauna";
  o.out = tmp / "pred";
  o.seq = "horse_gallop_orbit";
  o.boxes = tmp / "boxes";  // full size 640x480 comes from the box files
  Import3dFauna(o);
  Imported r = ReadPrediction(o.out, o.seq);
  ASSERT_EQ(r.meshes.size(), static_cast<size_t>(T));
  EXPECT_EQ(r.manifest["method"], "3D-Fauna");
  for (int t = 0; t < T; ++t) {
    const Camera& cam = r.cameras.frames[t];
    EXPECT_EQ(cam.intrinsics.width, 640);
    EXPECT_EQ(cam.intrinsics.height, 480);
    for (int i = 0; i < obj.num_vertices(); ++i) {
      Vec3d x = r.meshes[t].vertices.row(i).transpose();
      EXPECT_GT(x.z(), 5);  // in front of the camera, ≈ 10 units away
      Vec2d expected = FaunaPixel(poses[t], obj.vertices.row(i).transpose(), boxes[t]);
      EXPECT_LT((cam.ProjectFromCamera(x) - expected).norm(), 2e-3) << "frame " << t << " vertex " << i;
    }
    // Rigid: distances between vertices are kept.
    EXPECT_NEAR((r.meshes[t].vertices.row(0) - r.meshes[t].vertices.row(4)).norm(),
                (obj.vertices.row(0) - obj.vertices.row(4)).norm(), 1e-5);
  }
  // Broken pose file: a clear format error.
  std::string prefix = fmt::format("{:07d}_{:10d}", 120000, 1);
  WriteText(tmp / "fauna" / (prefix + "_pose.txt"), "1\n2\n3\n");
  EXPECT_THROW(Import3dFauna(o), FormatError);
  fs::remove(tmp / "fauna" / (prefix + "_pose.txt"));
  EXPECT_THROW(Import3dFauna(o), IoError);
}

// ---- 4D-Fauna ------------------------------------------------------------------------------

TEST(Fauna4d, CameraFittedFromNdcReprojectsOntoTheCrop) {
  TempDir tmp;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  // A non-planar "mesh" with enough vertices: jittered sphere points, octahedron faces on the first 6.
  Mesh m = TestMesh(0.7);
  MatX3d v(30, 3);
  v.topRows(6) = m.vertices;
  for (int i = 6; i < 30; ++i) v.row(i) << u(rng), u(rng), u(rng);
  m.vertices = v;
  const int T = 2;
  const int W = 640, H = 480;
  std::vector<std::array<double, 4>> crops = {{{200, 100, 456, 356}}, {{150, 80, 350, 280}}};
  std::vector<std::vector<Vec2d>> expected(T);
  for (int t = 0; t < T; ++t) {
    Mat3d R = RandomRotation(rng, 0.8);
    Vec3d tr(0.1, -0.2, -9.0 - t);  // OpenGL camera: object in front at z < 0
    double y = std::tan(25 * M_PI / 360);
    std::string aux;
    for (int i = 0; i < v.rows(); ++i) {
      Vec3d xc = R * Vec3d(v.row(i).transpose()) + tr;
      double ndc_x = (xc.x() / y) / -xc.z(), ndc_y = (xc.y() / -y) / -xc.z();  // y down
      aux += fmt::format("{:.17g} {:.17g} 0.5 1\n", ndc_x, ndc_y);
      const auto& c = crops[t];
      expected[t].push_back(Vec2d(c[0] + (ndc_x + 1) / 2 * (c[2] - c[0]) - 0.5, c[1] + (ndc_y + 1) / 2 * (c[3] - c[1]) - 0.5));
    }
    std::string id = fmt::format("{:05d}", t);
    WriteText(tmp / "aif" / (id + "_mesh_4dfauna.obj"), ObjText(v, m.faces));
    WriteText(tmp / "aif" / (id + "_eval_aux_4dfauna.txt"), aux);
    WriteText(tmp / "aif" / (id + "_keypoint_4dfauna.txt"), "0 0 0 0\n");
    // frame_size_wh at twice the image size: the box is given in that frame and must be halved.
    Json meta = {{"crop_box_xyxy", {2 * crops[t][0], 2 * crops[t][1], 2 * crops[t][2], 2 * crops[t][3]}},
                 {"frame_size_wh", {2 * W, 2 * H}}, {"video_id", "test"}};
    WriteJson(tmp / "aif" / (id + "_metadata.json"), meta);
  }
  FourDFaunaOptions o;
  o.input = tmp / "aif";
  o.out = tmp / "pred";
  o.seq = "wolf_walk_follow";
  o.width = W;
  o.height = H;
  Import4dFauna(o);
  Imported r = ReadPrediction(o.out, o.seq);
  ASSERT_EQ(r.meshes.size(), static_cast<size_t>(T));
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < v.rows(); ++i) {
      Vec3d x = r.meshes[t].vertices.row(i).transpose();
      EXPECT_GT(x.z(), 0);
      EXPECT_LT((r.cameras.frames[t].ProjectFromCamera(x) - expected[t][i]).norm(), 2e-3);
    }
  // An NDC file that belongs to another mesh cannot be fitted within the tolerance.
  std::string aux;
  for (int i = 0; i < v.rows(); ++i) aux += fmt::format("{} {} 0 1\n", u(rng) * 0.5, u(rng) * 0.5);
  WriteText(tmp / "aif" / "00001_eval_aux_4dfauna.txt", aux);
  EXPECT_THROW(Import4dFauna(o), ValueError);
  // Row count must match the vertices.
  WriteText(tmp / "aif" / "00001_eval_aux_4dfauna.txt", "0 0 0 1\n");
  EXPECT_THROW(Import4dFauna(o), FormatError);
}

// ---- GenZoo --------------------------------------------------------------------------------

TEST(Genzoo, OrthographicCameraBecomesAFarPerspectiveCameraWithinTolerance) {
  TempDir tmp;
  Mesh m = TestMesh(0.9);
  const int T = 2;
  const double S = 256;
  std::vector<CropBox> boxes = {{200, 100, 256, 256}, {150, 90, 300, 300}};
  std::string box_rows;
  std::vector<double> scales = {0.35, 0.3}, txs = {0.05, -0.1}, tys = {-0.02, 0.08};
  for (int t = 0; t < T; ++t) {
    NpzArchive npz;
    npz["vertices_3d"] = NpyArray::FromMatrix(m.vertices, DType::kFloat32);
    MatXd v2(m.num_vertices(), 2);
    for (int i = 0; i < m.num_vertices(); ++i) {
      v2(i, 0) = (scales[t] * m.vertices(i, 0) + txs[t] + 0.5) * S;
      v2(i, 1) = (scales[t] * m.vertices(i, 1) + tys[t] + 0.5) * S;
    }
    npz["vertices_2d"] = NpyArray::FromMatrix(v2, DType::kFloat32);
    npz["scale"] = Scalar(scales[t]);
    npz["tx"] = Scalar(txs[t]);
    npz["ty"] = Scalar(tys[t]);
    npz["beta"] = NpyArray::FromDoubles(std::vector<double>(145, 0.0), {145}, DType::kFloat32);
    WriteNpz(tmp / "genzoo" / "data" / fmt::format("frame_{:04d}.npz", t), npz);
    WriteText(tmp / "genzoo" / "obj" / fmt::format("frame_{:04d}.obj", t), ObjText(m.vertices, m.faces));
    box_rows += fmt::format("{} {} {} {}\n", boxes[t].x0, boxes[t].y0, boxes[t].w, boxes[t].h);
  }
  WriteText(tmp / "boxes.txt", box_rows);
  GenzooOptions o;
  o.input = tmp / "genzoo";
  o.out = tmp / "pred";
  o.seq = "cat_jump_fixed";
  o.width = 640;
  o.height = 480;
  o.boxes = tmp / "boxes.txt";
  ImportGenzoo(o);
  Imported r = ReadPrediction(o.out, o.seq);
  ASSERT_EQ(r.meshes.size(), static_cast<size_t>(T));
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < m.num_vertices(); ++i) {
      double u = (scales[t] * m.vertices(i, 0) + txs[t] + 0.5) * S, v = (scales[t] * m.vertices(i, 1) + tys[t] + 0.5) * S;
      Vec2d expected(boxes[t].x0 + u * boxes[t].w / S - 0.5, boxes[t].y0 + v * boxes[t].h / S - 0.5);
      Vec2d got = r.cameras.frames[t].ProjectFromCamera(r.meshes[t].vertices.row(i).transpose());
      EXPECT_LT((got - expected).norm(), 0.05) << "frame " << t << " vertex " << i;
    }
  // Inconsistent vertices_2d (not this camera) are refused rather than imported.
  NpzArchive npz = ReadNpz(tmp / "genzoo" / "data" / "frame_0001.npz");
  npz["tx"] = Scalar(0.4);
  WriteNpz(tmp / "genzoo" / "data" / "frame_0001.npz", npz);
  EXPECT_THROW(ImportGenzoo(o), ValueError);
}

// A non-square frame given to GenZoo whole: its network sees the centred, zero-padded square of
// side max(W, H) (inference_genzoo.py passes bbox = [0, 0, W, H]; generate_image_patch_cv2_resize
// pads), so s, tx, ty are relative to that square, while GenZoo's own vertices_2d scale by W only.
TEST(Genzoo, NonSquareFrameUsesThePaddedSquareCrop) {
  for (const auto& [W, H] : {std::pair{160, 120}, std::pair{120, 160}}) {
    SCOPED_TRACE(fmt::format("{}x{}", W, H));
    TempDir tmp;
    Mesh m = TestMesh(0.9);
    const double s = 0.3, tx = 0.04, ty = -0.03, B = std::max(W, H);
    NpzArchive npz;
    npz["vertices_3d"] = NpyArray::FromMatrix(m.vertices, DType::kFloat32);
    MatXd v2(m.num_vertices(), 2);  // as inference_genzoo.py writes them: resolution = W
    for (int i = 0; i < m.num_vertices(); ++i) {
      v2(i, 0) = (s * m.vertices(i, 0) + tx + 0.5) * W;
      v2(i, 1) = (s * m.vertices(i, 1) + ty + 0.5) * W;
    }
    npz["vertices_2d"] = NpyArray::FromMatrix(v2, DType::kFloat32);
    npz["scale"] = Scalar(s);
    npz["tx"] = Scalar(tx);
    npz["ty"] = Scalar(ty);
    WriteNpz(tmp / "genzoo" / "data" / "img_0.npz", npz);
    WriteText(tmp / "genzoo" / "obj" / "img_0.obj", ObjText(m.vertices, m.faces));
    GenzooOptions o;
    o.input = tmp / "genzoo";
    o.out = tmp / "pred";
    o.seq = "cat_jump_fixed";
    o.width = W;
    o.height = H;
    ImportGenzoo(o);
    Imported r = ReadPrediction(o.out, o.seq);
    ASSERT_EQ(r.meshes.size(), 1u);
    for (int i = 0; i < m.num_vertices(); ++i) {
      // Network square in continuous full-image pixels: corner ((W − B)/2, (H − B)/2), side B.
      Vec2d expected((W - B) / 2 + (s * m.vertices(i, 0) + tx + 0.5) * B - 0.5,
                     (H - B) / 2 + (s * m.vertices(i, 1) + ty + 0.5) * B - 0.5);
      Vec2d got = r.cameras.frames[0].ProjectFromCamera(r.meshes[0].vertices.row(i).transpose());
      EXPECT_LT((got - expected).norm(), 0.05) << "vertex " << i;
    }
  }
}

// ---- ORMA ----------------------------------------------------------------------------------

TEST(Orma, IdentityImportCopiesAndValidates) {
  TempDir tmp;
  PredictionInfo info;
  info.method = "ORMA";
  info.mesh_frame = "world";
  PredictionWriter w(tmp / "recon", info);
  Mesh m = TestMesh();
  w.WriteSequence("s1", {m, m, m}, nullptr);
  ImportOptions o;
  o.input = tmp / "recon";
  o.out = tmp / "pred";
  ImportOrma(o);
  Imported r = ReadPrediction(o.out, "s1");
  EXPECT_EQ(r.meshes.size(), 3u);
  EXPECT_EQ(r.manifest["method"], "ORMA");
  EXPECT_EQ(r.manifest["mesh_frame"], "world");
  EXPECT_LT((r.meshes[2].vertices - m.vertices).norm(), 1e-5);
  // A gap in the frames is an error.
  fs::remove(tmp / "recon" / "s1" / "mesh" / "000001.ply");
  EXPECT_THROW(ImportOrma(o), ValueError);
  o.out = o.input;
  EXPECT_THROW(ImportOrma(o), UsageError);
}

// A paw4d-recon-like prediction directory: `count` sequences of 3 frames with the per-sequence
// files the reconstruction also leaves there (params.npz, fit_log.json), which an identity
// import must not copy, and the format 1.1 flags of a run on simulated priors.
fs::path WriteReconOutput(const fs::path& dir, int count) {
  PredictionInfo info;
  info.method = "ORMA";
  info.mesh_frame = "world";
  info.uses_gt_cameras = false;
  info.uses_gt_masks = false;
  info.uses_gt_depth = true;
  info.places_in_world = true;
  PredictionWriter w(dir, info);
  const Mesh m = TestMesh();
  CameraSequence cams;
  cams.frames.assign(3, Camera{});
  for (auto& c : cams.frames) c.intrinsics = {50.0, 50.0, 31.5, 23.5, 64, 48};
  for (int i = 0; i < count; ++i) {
    const std::string seq = fmt::format("s{}", i);
    w.WriteSequence(seq, {m, m, m}, &cams, std::vector<MatX3d>(3, MatX3d::Zero(4, 3)));
    WriteText(dir / seq / "params.npz", "not copied");
    WriteText(dir / seq / "fit_log.json", "{}");
  }
  // As paw4d-recon writes its joints for the built-in animals: a custom layout with its map.
  Json manifest = ReadJson(dir / "manifest.json");
  manifest["joint_layout"] = "custom";
  manifest["joint_map"] = {{0, 0}, {3, 10}};
  manifest["joint_names"] = {"root", "a", "b", "paw"};
  manifest["trajectory_point"] = "root_joint";
  manifest["trajectory_source"] = "the model's own root joint";
  manifest["joint_source"] = {{"joints", "map"}};
  manifest["dataset"] = {{"path", "/data/paw4d"}, {"manifest_sha256", "9f2c"}};
  WriteJson(dir / "manifest.json", manifest);
  return dir;
}

int RunImport(const std::vector<std::string>& args) {
  return RunTool({"paw4d-import", "test"}, args, [](CLI::App& app) { AddImportCommands(app); });
}

// Everything under `dir` (relative path -> bytes), to compare folders exactly.
std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = ReadFileBytes(e.path());
  return files;
}

TEST(Orma, ImportCarriesTheGtUseFlagsAndCopiesNoFitFiles) {
  TempDir tmp;
  const fs::path recon = WriteReconOutput(tmp / "recon", 2);
  ASSERT_EQ(RunImport({"orma", "-i", recon.string(), "-o", (tmp / "pred").string()}), 0);
  const Json m = ReadJson(tmp / "pred" / "manifest.json");
  EXPECT_EQ(m["uses_gt_cameras"], false);
  EXPECT_EQ(m["uses_gt_masks"], false);
  EXPECT_EQ(m["uses_gt_depth"], true);
  EXPECT_EQ(m["places_in_world"], true);
  const Json source = ReadJson(recon / "manifest.json");
  for (const char* key : {"joint_layout", "joint_map", "joint_names", "joint_source", "trajectory_point",
                          "trajectory_source", "dataset"})
    EXPECT_EQ(m[key], source[key]) << key;
  for (const char* seq : {"s0", "s1"}) {
    EXPECT_TRUE(fs::exists(tmp / "pred" / seq / "cameras.json"));
    EXPECT_FALSE(fs::exists(tmp / "pred" / seq / "params.npz"));
    EXPECT_FALSE(fs::exists(tmp / "pred" / seq / "fit_log.json"));
  }
  // A source that does not state them: the import does not invent them.
  Json unstated = source;
  unstated.erase("uses_gt_masks");
  unstated["uses_gt_depth"] = nullptr;
  WriteJson(recon / "manifest.json", unstated);
  ASSERT_EQ(RunImport({"orma", "-i", recon.string(), "-o", (tmp / "pred2").string()}), 0);
  const Json m2 = ReadJson(tmp / "pred2" / "manifest.json");
  EXPECT_FALSE(m2.contains("uses_gt_masks"));
  EXPECT_FALSE(m2.contains("uses_gt_depth"));
}

TEST(Orma, FailingImportLeavesNoManifestAndNoPartialSequences) {
  TempDir tmp;
  const fs::path recon = WriteReconOutput(tmp / "recon", 4);
  WriteText(recon / "s2" / "mesh" / "000001.ply", "ply\nformat ascii 1.0\nelement vertex 3\n");  // broken mid-way
  const fs::path out = tmp / "out" / "pred";
  EXPECT_EQ(RunImport({"orma", "-i", recon.string(), "-o", out.string()}), 1);
  EXPECT_FALSE(fs::exists(out));  // no manifest, no s0/s1 written before s2 failed
  ASSERT_TRUE(fs::is_directory(tmp / "out"));
  EXPECT_TRUE(fs::is_empty(tmp / "out")) << "staging folder left behind";

  // Over an existing prediction: a failing import leaves it byte for byte as it was.
  const fs::path good = WriteReconOutput(tmp / "good", 1);
  ASSERT_EQ(RunImport({"orma", "-i", good.string(), "-o", out.string()}), 0);
  const auto before = Snapshot(out);
  EXPECT_EQ(RunImport({"orma", "-i", recon.string(), "-o", out.string()}), 1);
  EXPECT_EQ(Snapshot(out), before);
  EXPECT_EQ(std::distance(fs::directory_iterator(tmp / "out"), fs::directory_iterator()), 1);
  // Fixed, the same import succeeds and merges: s0 (old) plus s0..s3 (new).
  WriteReconOutput(tmp / "fixed", 4);
  ASSERT_EQ(RunImport({"orma", "-i", (tmp / "fixed").string(), "-o", out.string()}), 0);
  EXPECT_EQ(ReadJson(out / "manifest.json")["sequences"], Json({"s0", "s1", "s2", "s3"}));
  // Onto its own input: a usage error, the input untouched.
  const auto input = Snapshot(tmp / "fixed");
  EXPECT_EQ(RunImport({"orma", "-i", (tmp / "fixed").string(), "-o", (tmp / "fixed").string()}), 2);
  EXPECT_EQ(Snapshot(tmp / "fixed"), input);
}

TEST(Importers, AFailingMethodImportKeepsTheEarlierSequencesOfThePrediction) {
  // animer into an existing prediction: a bad OBJ for the second sequence changes nothing.
  TempDir tmp;
  Mesh m = TestMesh(0.4);
  m.vertices.col(2).array() -= 10;  // OpenGL: in front is -z
  WriteText(tmp / "in" / "a_0.obj", ObjText(m.vertices, m.faces));
  const fs::path pred = tmp / "p";
  ASSERT_EQ(RunImport({"animer", "-i", (tmp / "in").string(), "-o", pred.string(), "--seq", "s", "--width", "64",
                       "--height", "48"}),
            0);
  const auto before = Snapshot(pred);
  WriteText(tmp / "bad" / "a_0.obj", "v 0 0 -10\nv 1 0 -10\nv 0 1 -10\nf 1 2 9\n");  // face index 9 of 3
  EXPECT_EQ(RunImport({"animer", "-i", (tmp / "bad").string(), "-o", pred.string(), "--seq", "t", "--width", "64",
                       "--height", "48"}),
            1);
  EXPECT_EQ(Snapshot(pred), before);
  EXPECT_EQ(std::distance(fs::directory_iterator(tmp.path()), fs::directory_iterator()), 3);  // in, bad, p
}

// ---- Command line --------------------------------------------------------------------------

TEST(Command, ExitCodes) {
  TempDir tmp;
  auto run = [](const std::vector<std::string>& args) {
    return RunTool({"paw4d-import", "test"}, args, [](CLI::App& app) { AddImportCommands(app); });
  };
  EXPECT_EQ(run({"--help"}), 0);
  EXPECT_EQ(run({"animer", "--input", "x"}), 2);  // missing required options
  EXPECT_EQ(run({"3dfauna", "--input", (tmp / "nope").string(), "--out", (tmp / "p").string(), "--seq", "s", "--width",
                 "64", "--height", "48"}),
            1);  // missing input folder: an error line, exit 1
  Mesh m = TestMesh(0.4);
  m.vertices.col(2).array() -= 10;  // OpenGL: in front is −z
  WriteText(tmp / "in" / "a_0.obj", ObjText(m.vertices, m.faces));
  EXPECT_EQ(run({"animer", "-i", (tmp / "in").string(), "-o", (tmp / "p").string(), "--seq", "s", "--width", "64",
                 "--height", "48"}),
            0);
  EXPECT_TRUE(fs::exists(tmp / "p" / "s" / "mesh" / "000000.ply"));
}

}  // namespace
}  // namespace paw4d::io
