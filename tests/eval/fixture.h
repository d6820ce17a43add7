#pragma once
// A tiny synthetic PAW4D dataset and prediction directories written with the core APIs, for
// the evaluator's end-to-end and bad-input tests.
#include <optional>
#include <random>
#include <string>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/image.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/raster.h"
#include "core/version.h"
#include "formats/dataset.h"
#include "tests/eval/test_meshes.h"

namespace paw4d::eval::testing {

inline constexpr int kWidth = 96, kHeight = 72, kFrames = 6;
inline constexpr double kFps = 24;

// GT mesh of frame t: an icosphere "body" elongated along x, moving along x.
inline Mesh GtMesh(int t) {
  TriMesh s = Icosphere(0.25, Vec3d(0, 0, 0), 2);
  Mesh m;
  m.vertices = s.v;
  for (Eigen::Index i = 0; i < m.vertices.rows(); ++i) {
    m.vertices(i, 0) *= 1.8;
    m.vertices(i, 2) += 0.3;
    m.vertices(i, 0) += 0.05 * t + 0.02 * t * t * 0.1;
  }
  m.faces = s.f;
  return m;
}

inline Camera GtCamera(int t) {
  return LookAt(Vec3d(0.3 + 0.02 * t, -2.5, 1.2), Vec3d(0.1, 0, 0.3), Intrinsics::FromFocal(90, kWidth, kHeight));
}

inline MatX3d GtJoints(const Mesh& m) {
  MatX3d j(35, 3);
  for (int k = 0; k < 35; ++k) j.row(k) = m.vertices.row((k * 7) % m.vertices.rows()) * 0.8;
  j.row(0) = m.vertices.colwise().mean();
  return j;
}

inline cv::Mat Background(int t) {
  cv::Mat bg(kHeight, kWidth, CV_8UC3);
  cv::RNG rng(100 + t);
  rng.fill(bg, cv::RNG::UNIFORM, 0, 256);
  return bg;
}

// Renders `mesh` with per-vertex colours over the frame's background.
inline cv::Mat RenderRgb(const Camera& cam, const Mesh& mesh, int t, cv::Mat* mask = nullptr) {
  const RasterResult r = Rasterize(cam, mesh.vertices, mesh.faces);
  MatXd colors(mesh.vertices.rows(), 3);
  for (Eigen::Index i = 0; i < colors.rows(); ++i)
    colors.row(i) << 60 + 150 * (mesh.vertices(i, 2) > 0.3), 90, 200 - 100 * (mesh.vertices(i, 1) > 0);
  cv::Mat attr = InterpolateVertexAttribute(r, mesh.faces, colors), rendered;
  attr.convertTo(rendered, CV_8UC3);
  cv::Mat rgb = Background(t);
  rendered.copyTo(rgb, r.Mask());
  if (mask) *mask = r.Mask();
  return rgb;
}

inline Json ToolJson() { return Json{{"name", "test"}, {"version", "0"}, {"git", "none"}}; }

// DATASET with one sequence "foxA_walk_follow" (split eval) and one "dogB_run_orbit" (ablation).
inline void WriteDataset(const fs::path& root) {
  std::vector<formats::DatasetSequence> seqs;
  Json files = Json::object();
  for (const auto& [name, species, mode, split] :
       std::vector<std::tuple<std::string, std::string, std::string, std::string>>{
           {"foxA_walk_follow", "fox", "follow", "eval"}, {"dogB_run_orbit", "dog", "orbit", "ablation"}}) {
    const fs::path dir = root / name;
    CameraSequence cams;
    std::vector<double> joints;
    for (int t = 0; t < kFrames; ++t) {
      const Mesh m = GtMesh(t);
      const Camera cam = GtCamera(t);
      cams.frames.push_back(cam);
      WritePly(dir / "mesh" / FrameFileName(t, ".ply"), m, true);
      cv::Mat mask;
      WritePng(dir / "rgb" / FrameFileName(t, ".png"), RenderRgb(cam, m, t, &mask));
      WritePng(dir / "mask" / FrameFileName(t, ".png"), mask);
      WriteExrDepth(dir / "depth" / FrameFileName(t, ".exr"), Rasterize(cam, m.vertices, m.faces).depth);
      const MatX3d j = GtJoints(m);
      for (int k = 0; k < 35; ++k)
        for (int c = 0; c < 3; ++c) joints.push_back(j(k, c));
    }
    WriteCameras(dir / "cameras.json", cams);
    WriteNpy(dir / "joints.npy", NpyArray::FromDoubles(joints, {kFrames, 35, 3}, DType::kFloat64));
    // meta.json and manifest.json by the generator's writers (formats/dataset.h).
    formats::SequenceMeta meta;
    meta.sequence = {name, species, mode, split, kFrames, kFps};
    meta.width = kWidth;
    meta.height = kHeight;
    meta.records["files"] = formats::SequenceFileHashes(dir);
    formats::WriteSequenceMeta(dir, meta);
    seqs.push_back(meta.sequence);
    files[name + "/meta.json"] = Sha256File(dir / "meta.json");
  }
  formats::WriteDatasetManifest(root, "paw4d-gen", Json::object(), seqs, files);
}

// A similarity x ↦ scale·R·x + t that moves a whole prediction into another world.
struct WorldMove {
  double scale = 1;
  Mat3d rotation = Mat3d::Identity();
  Vec3d translation = Vec3d::Zero();
  Vec3d Apply(const Vec3d& x) const { return scale * (rotation * x) + translation; }
  // A camera of the moved world: same view of the moved scene (rigid pose, centre moved).
  Isometry3d Apply(const Isometry3d& world_from_camera) const {
    Isometry3d m = Isometry3d::Identity();
    m.linear() = rotation * world_from_camera.linear();
    m.translation() = Apply(Vec3d(world_from_camera.translation()));
    return m;
  }
};

struct PredSpec {
  std::string mesh_frame = "world";
  std::string appearance = "renders";
  double scale = 1.0;           // about the GT surface centroid (world) / camera origin (camera)
  Vec3d offset = Vec3d::Zero();  // world metres
  bool joints = true;
  std::string format_version = "1.0.0";
  bool uses_gt_cameras = true;
  bool cameras = false;          // write cameras.json (world frame: the GT cameras, moved)
  WorldMove move{};              // world-frame meshes, joints and cameras in this world
  std::optional<bool> places_in_world{};
  fs::path dataset{};            // recorded as "dataset" when set
};

inline Json PredManifest(const PredSpec& spec) {
  Json m = MakeManifest("paw4d.prediction", kPredictionFormatVersion, "paw4d-import");
  m["format_version"] = spec.format_version;
  m["method"] = "TestMethod";
  m["method_version"] = "1";
  m["mesh_frame"] = spec.mesh_frame;
  m["uses_gt_cameras"] = spec.uses_gt_cameras;
  if (spec.places_in_world) m["places_in_world"] = *spec.places_in_world;
  if (!spec.dataset.empty())
    m["dataset"] = {{"path", spec.dataset.string()}, {"manifest_sha256", Sha256File(spec.dataset / "manifest.json")}};
  m["appearance"] = spec.appearance;
  m["vertex_correspondence"] = "gt";
  if (spec.joints) m["joint_layout"] = "smal35";
  return m;
}

inline void WritePrediction(const fs::path& root, const PredSpec& spec) {
  WriteJson(root / "manifest.json", PredManifest(spec));
  for (const std::string name : {"foxA_walk_follow", "dogB_run_orbit"}) {
    std::vector<double> joints;
    CameraSequence cams;
    for (int t = 0; t < kFrames; ++t) {
      Mesh m = GtMesh(t);
      const Vec3d c = m.vertices.colwise().mean();
      for (Eigen::Index i = 0; i < m.vertices.rows(); ++i)
        m.vertices.row(i) = ((m.vertices.row(i).transpose() - c) * spec.scale + c + spec.offset).transpose();
      MatX3d j = GtJoints(m);
      const Camera cam = GtCamera(t);
      Camera moved_cam = cam;
      moved_cam.world_from_camera = spec.move.Apply(cam.world_from_camera);
      cams.frames.push_back(moved_cam);
      if (spec.appearance == "renders") {
        cv::Mat mask;
        const cv::Mat rgb = RenderRgb(cam, m, t, &mask);
        cv::Mat rgba;
        cv::Mat channels[] = {rgb, mask};
        std::vector<cv::Mat> split;
        cv::split(rgb, split);
        split.push_back(mask);
        cv::merge(split, rgba);
        WritePng(root / name / "render" / FrameFileName(t, ".png"), rgba);
      }
      if (spec.mesh_frame == "camera") {
        // Camera coordinates, and a scale-free size (×0.5 about the camera origin).
        for (Eigen::Index i = 0; i < m.vertices.rows(); ++i)
          m.vertices.row(i) = (0.5 * cam.CameraFromWorld(m.vertices.row(i).transpose())).transpose();
      } else {
        for (Eigen::Index i = 0; i < m.vertices.rows(); ++i)
          m.vertices.row(i) = spec.move.Apply(Vec3d(m.vertices.row(i).transpose())).transpose();
        for (Eigen::Index i = 0; i < j.rows(); ++i) j.row(i) = spec.move.Apply(Vec3d(j.row(i).transpose())).transpose();
      }
      WritePly(root / name / "mesh" / FrameFileName(t, ".ply"), m, true);
      for (int k = 0; k < 35; ++k)
        for (int c2 = 0; c2 < 3; ++c2) joints.push_back(j(k, c2));
    }
    if (spec.joints) WriteNpy(root / name / "joints.npy", NpyArray::FromDoubles(joints, {kFrames, 35, 3}));
    if (spec.cameras) WriteCameras(root / name / "cameras.json", cams);
  }
}

}  // namespace paw4d::eval::testing
