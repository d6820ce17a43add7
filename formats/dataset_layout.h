#pragma once
// The dataset directory layout (docs/formats/dataset.md, "Layout"), spelled once:
//
//   DATASET/manifest.json, DATASET/plan.json
//   DATASET/<seq>/rgb/000000.png  mask/000000.png  depth/000000.exr  mesh/000000.ply
//   DATASET/<seq>/cameras.json  joints.npy  transforms.json  meta.json
//
// Prediction directories (docs/formats/prediction.md) use the same names for the files they
// share with a dataset sequence (mesh/, cameras.json, joints.npy) plus trajectory.npy and
// render/000000.png; a prediction mesh may have any extension core reads.
#include <string>

#include "core/fs.h"

namespace paw4d::formats {

namespace layout {
inline constexpr const char* kManifestFile = "manifest.json";
inline constexpr const char* kPlanCopyFile = "plan.json";
inline constexpr const char* kMetaFile = "meta.json";
inline constexpr const char* kCamerasFile = "cameras.json";
inline constexpr const char* kJointsFile = "joints.npy";
inline constexpr const char* kTrajectoryFile = "trajectory.npy";
inline constexpr const char* kTransformsFile = "transforms.json";
inline constexpr const char* kRgbDir = "rgb";
inline constexpr const char* kMaskDir = "mask";
inline constexpr const char* kDepthDir = "depth";
inline constexpr const char* kMeshDir = "mesh";
inline constexpr const char* kRenderDir = "render";  // predictions only
inline constexpr const char* kRgbExtension = ".png";
inline constexpr const char* kMaskExtension = ".png";
inline constexpr const char* kDepthExtension = ".exr";
inline constexpr const char* kMeshExtension = ".ply";  // dataset meshes (and paw4d-recon's)
inline constexpr const char* kRenderExtension = ".png";
}  // namespace layout

// Paths inside one sequence folder: DATASET/<seq>/ (or PRED/<seq>/ for the files a prediction
// shares with it). Pure path arithmetic: nothing is checked or created.
struct SequenceLayout {
  fs::path dir;

  fs::path Meta() const { return dir / layout::kMetaFile; }
  fs::path Cameras() const { return dir / layout::kCamerasFile; }
  fs::path Joints() const { return dir / layout::kJointsFile; }
  fs::path Trajectory() const { return dir / layout::kTrajectoryFile; }
  fs::path Transforms() const { return dir / layout::kTransformsFile; }

  fs::path RgbDir() const { return dir / layout::kRgbDir; }
  fs::path MaskDir() const { return dir / layout::kMaskDir; }
  fs::path DepthDir() const { return dir / layout::kDepthDir; }
  fs::path MeshDir() const { return dir / layout::kMeshDir; }
  fs::path RenderDir() const { return dir / layout::kRenderDir; }

  // Per-frame files (frame 0-based: 000000.png, ...).
  fs::path Rgb(int frame) const { return RgbDir() / FrameFileName(frame, layout::kRgbExtension); }
  fs::path Mask(int frame) const { return MaskDir() / FrameFileName(frame, layout::kMaskExtension); }
  fs::path Depth(int frame) const { return DepthDir() / FrameFileName(frame, layout::kDepthExtension); }
  fs::path Mesh(int frame) const { return MeshDir() / FrameFileName(frame, layout::kMeshExtension); }
  fs::path Render(int frame) const { return RenderDir() / FrameFileName(frame, layout::kRenderExtension); }
};

// The layout of sequence `name` inside the dataset (or prediction) directory `root`.
inline SequenceLayout SequenceAt(const fs::path& root, const std::string& name) { return {root / name}; }

}  // namespace paw4d::formats
