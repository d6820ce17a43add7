#pragma once
// The toy dataset of the reconstruction tests (one sequence of the toy quadruped walking along +x
// under a moving camera).
#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/fs.h"
#include "core/image.h"
#include "core/json_io.h"
#include "core/raster.h"
#include "formats/dataset.h"
#include "reconstruct/fitter.h"
#include "tests/reconstruct/test_model.h"

namespace paw4d::recon::testing {

// Planar depth of the ground z = 0 at the pixels of `depth` that are 0 (background).
inline void AddGroundDepth(const Camera& cam, cv::Mat* depth) {
  const Intrinsics& k = cam.intrinsics;
  const Mat3d r = cam.world_from_camera.linear();
  const Vec3d c = cam.center_in_world();
  for (int v = 0; v < depth->rows; ++v)
    for (int u = 0; u < depth->cols; ++u) {
      float& z = depth->at<float>(v, u);
      if (z > 0) continue;
      const Vec3d ray_cam((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);  // planar depth 1
      const Vec3d ray = r * ray_cam;
      if (ray.z() < -1e-9) z = static_cast<float>(-c.z() / ray.z());
    }
}

inline constexpr double kToyFps = 24.0;  // frame rate recorded for the toy sequence

// A tiny dataset in the PAW4D layout rendered from the toy model with the core rasteriser;
// with `ground`, the depth of the background is that of the plane z = 0 (terrain) where the
// pixel's ray meets it, 0 (sky) elsewhere.
inline void WriteToyDataset(const fs::path& root, const fs::path& model_path, int frames = 4, int size = 64,
                            bool ground = false) {
  const model::ArticulatedModel m = testing::ToyQuadruped();
  model::SaveModel(model_path, m);
  const std::string name = "toyA1_walk_follow";
  const fs::path seq = root / name;
  fs::create_directories(seq / "rgb");
  fs::create_directories(seq / "mask");
  fs::create_directories(seq / "depth");
  CameraSequence cams;
  const Intrinsics k = Intrinsics::FromFocal(1.2 * size, size, size);
  for (int t = 0; t < frames; ++t) {
    FrameParams p;
    p.pose = MatX3d::Zero(m.num_joints(), 3);
    p.pose(0, 2) = 0.2;
    p.translation = Vec3d(0.05 * t, 0, 0);
    const model::ModelOutput body = PoseModel(m, Eigen::VectorXd(), 1.0, p);
    const Camera cam = LookAt(Vec3d(0.05 * t + 0.3, -2.6, 1.1), Vec3d(0.05 * t, 0, 0.35), k);
    cams.frames.push_back(cam);
    const RasterResult r = Rasterize(cam, body.vertices, m.faces);
    cv::Mat rgb(size, size, CV_8UC3, cv::Scalar(40, 120, 60));
    rgb.setTo(cv::Scalar(20, 90, 200), r.Mask());
    WritePng(seq / "rgb" / FrameFileName(t, ".png"), rgb);
    WritePng(seq / "mask" / FrameFileName(t, ".png"), r.Mask());
    cv::Mat depth = r.depth.clone();
    if (ground) AddGroundDepth(cam, &depth);
    WriteExrDepth(seq / "depth" / FrameFileName(t, ".exr"), depth);
  }
  WriteCameras(seq / "cameras.json", cams);
  // meta.json and manifest.json by the generator's writers (formats/dataset.h).
  formats::SequenceMeta meta;
  meta.sequence = {name, "toy", "follow", "eval", frames, kToyFps};
  meta.width = meta.height = size;
  meta.records["files"] = formats::SequenceFileHashes(seq);
  formats::WriteSequenceMeta(seq, meta);
  formats::WriteDatasetManifest(root, "test", Json::object(), {meta.sequence},
                                Json{{name + "/meta.json", Sha256File(seq / "meta.json")}});
}

// A copy of the toy sequence named `name` (e.g. "toyB1_walk_follow"), added to the dataset's
// manifest; returns its folder.
inline fs::path AddToySequenceCopy(const fs::path& data, const std::string& name) {
  const fs::path copy = data / name;
  fs::copy(data / "toyA1_walk_follow", copy, fs::copy_options::recursive);
  formats::SequenceMeta meta = formats::ReadSequenceMeta(copy);
  meta.sequence.name = name;
  formats::WriteSequenceMeta(copy, meta);
  const formats::DatasetManifest manifest = formats::ReadDatasetManifest(data);
  std::vector<formats::DatasetSequence> sequences = manifest.sequences;
  sequences.push_back(meta.sequence);
  Json files = manifest.json["files"];
  files[name + "/meta.json"] = Sha256File(copy / "meta.json");
  formats::WriteDatasetManifest(data, "test", Json::object(), sequences, files);
  return copy;
}

// Removes every wall-clock timing ("seconds" and "*_seconds" members) from `j`, recursively:
// they differ from run to run by nature.
inline void DropTimings(Json& j) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end();) {
      if (it.key() == "seconds" || it.key().find("_seconds") != std::string::npos) it = j.erase(it);
      else DropTimings(*it++);
    }
  } else if (j.is_array()) {
    for (Json& v : j) DropTimings(v);
  }
}

// Every file below `dir` (hidden ones included), relative to it.
inline std::vector<fs::path> FilesBelow(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    if (entry.is_regular_file()) files.push_back(fs::relative(entry.path(), dir));
  std::sort(files.begin(), files.end());
  return files;
}

// Expects the prediction directories `a` and `b` to hold the same files with the same bytes,
// JSON files compared apart from wall-clock timings and the output path (options.out), which
// are properties of a run, not results. Returns the number of files compared.
inline int ExpectSamePrediction(const fs::path& a, const fs::path& b) {
  const std::vector<fs::path> files = FilesBelow(a);
  EXPECT_EQ(FilesBelow(b), files) << a << " and " << b << " hold different files";
  int compared = 0;
  for (const fs::path& rel : files) {
    if (!fs::exists(b / rel)) continue;
    if (rel.extension() == ".json") {
      Json ja = ReadJson(a / rel), jb = ReadJson(b / rel);
      DropTimings(ja);
      DropTimings(jb);
      if (ja.contains("options")) ja["options"].erase("out"), jb["options"].erase("out");
      EXPECT_EQ(ja.dump(), jb.dump()) << rel;
    } else {
      EXPECT_EQ(ReadFileBytes(a / rel), ReadFileBytes(b / rel)) << rel << " differs";
    }
    ++compared;
  }
  return compared;
}

}  // namespace paw4d::recon::testing
