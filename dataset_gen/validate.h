#pragma once
// paw4d-gen validate: proves a PAW4D dataset's conventions. For every frame the GT world mesh
// (mesh/000000.ply) is rasterised with the stored camera (cameras.json) by the core CPU
// rasteriser and compared with what Blender rendered: the mask (IoU >= min_iou) and the depth
// (median relative error |z_blender - z_raster| / z_raster over pixels inside both masks <=
// max_depth_rel_error). Also checks the manifest, sequence counts, per-frame file counts and
// every SHA-256 recorded in manifest.json and meta.json, and checks every GT mesh with CGAL
// (closed, manifold, outward; self-intersections reported).
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/json_io.h"

namespace paw4d::gen {

struct ValidateOptions {
  fs::path dataset;
  double min_iou = 0.99;
  double max_depth_rel_error = 1e-3;
  // Captured sequences (meta.json capture.kind "real", e.g. PFERD): no depth; the mask is a real
  // segmentation and the GT mesh a fit, so their IoU is only required to reach this (a wrong
  // camera or frame offset gives ≈ 0).
  double min_iou_real = 0.5;
  bool check_hashes = true;
  std::vector<std::string> sequences;  // empty: all in the manifest
  int frame_step = 1;                  // check every n-th frame (1: all)
  void Check() const;                  // throws UsageError
};

struct FrameCheck {
  std::string sequence;
  int frame = 0;
  double iou = 0;                 // mask IoU, Blender vs rasterised GT
  double depth_median_rel = 0;    // median relative depth error inside both masks
  int mask_pixels = 0;            // Blender mask pixel count
  std::string problem;            // empty when the frame passes
  // CGAL checks of the GT mesh (geometry/mesh_checks.h): not closed / not a manifold / inward
  // are problems; self-intersections (LBS at tight bends) are reported only.
  bool mesh_closed_manifold = false, mesh_outward = false;
  int64_t mesh_self_intersections = 0;
};

struct ValidateReport {
  int sequences = 0, frames_checked = 0;
  double min_iou = 1, max_depth_median_rel = 0;
  int gt_meshes_self_intersecting = 0;  // checked frames whose GT mesh intersects itself
  int64_t gt_mesh_self_intersections = 0;  // face pairs, summed over those frames
  std::vector<FrameCheck> bad_frames;
  std::vector<std::string> problems;  // structural: missing files, counts, hashes, manifest
  bool ok() const { return bad_frames.empty() && problems.empty(); }
  Json ToJson() const;
  std::string Text(int max_listed = 50) const;
};

// Never throws for dataset content problems (they go into the report); throws IoError /
// FormatError only when the dataset folder or its manifest cannot be read at all.
ValidateReport ValidateDataset(const ValidateOptions& options);

// Checks the channel layout of a depth EXR of a dataset of format version `dataset_version`:
// exactly one channel, named "Y" (format >= 1.1) or "Z" (1.0, still readable). Returns "" when
// the file is right, else the problem (for the report).
std::string DepthChannelProblem(const std::vector<std::string>& channels, const std::string& dataset_version);

// The per-frame comparison (exposed for tests). `blender_mask` CV_8UC1 0/255, `blender_depth`
// CV_32FC1 planar metres (0 = background), raster outputs from core Rasterize.
FrameCheck CompareFrame(const cv::Mat& blender_mask, const cv::Mat& blender_depth, const cv::Mat& raster_mask,
                        const cv::Mat& raster_depth);

}  // namespace paw4d::gen
