#pragma once
// Overlay thumbnails for the HTML leaderboard's per-sequence drill-down: a few GT RGB frames
// with the contour of the GT mask (green) and of the predicted silhouette (magenta) drawn on
// them. The predicted silhouette is the one paw4d-eval's IoU scores: the prediction's mesh
// rasterised, unaligned, with the evaluation camera (EvaluationCamera). Thumbnails are written
// under OUT/overlays/<method>/<sequence>/<frame>.<jpg|png> and linked relatively, so the page
// works offline and when OUT is copied.
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/fs.h"
#include "core/mesh.h"
#include "formats/prediction.h"
#include "leaderboard/results.h"

namespace paw4d::board {

// Overlay thumbnail encoding (--overlay-format).
enum class OverlayFormat { kJpg, kPng };
OverlayFormat ParseOverlayFormat(const std::string& text);  // "jpg" | "png"; UsageError otherwise
const char* OverlayFormatName(OverlayFormat format);         // also the file extension

struct OverlayOptions {
  int frames = 3;               // thumbnails per sequence and method, evenly spaced; 0 = none
  int max_width = 320;          // thumbnail width cap in pixels (smaller frames keep their size)
  OverlayFormat format = OverlayFormat::kJpg;  // JPEG (quality 90) | PNG (lossless)
  // The user asked for overlays explicitly (--overlays, --dataset or --pred given): missing
  // datasets or predictions are errors. Otherwise they give one warning line and no overlays.
  bool required = false;
  std::string dataset;                              // overrides every result's dataset.path
  std::map<std::string, std::string> predictions;  // method -> directory, overrides prediction.path
  void Check() const;  // UsageError naming the option
};

// BGR colours of the contours.
inline const cv::Vec3b kGtContourColor(0, 255, 0);      // green: GT mask
inline const cv::Vec3b kPredContourColor(255, 0, 255);  // magenta: predicted silhouette

// `count` frames evenly spaced over [0, num_frames), first and last included (the middle frame
// for count 1); fewer when the sequence is shorter. Sorted, distinct.
std::vector<int> OverlayFrames(int num_frames, int count);

// The camera that paw4d-eval rasterises a prediction's mesh with for IoU: the one function both
// use (formats::EvaluationCamera). No 3D alignment is involved: IoU scores the mesh as predicted.
using formats::EvaluationCamera;

// The predicted mesh's silhouette under `eval_camera` (CV_8UC1, 0/255, the camera's size).
cv::Mat PredictedSilhouette(const Camera& eval_camera, const Mesh& prediction);

// Inner border of a 0/255 mask: mask pixels with a 4-neighbour outside the mask (pixels beyond
// the image edge do not count as outside). CV_8UC1 0/255.
cv::Mat MaskBorder(const cv::Mat& mask);

// The thumbnail: `gt_rgb` (CV_8UC3 BGR) scaled to at most `max_width` pixels wide (area
// filter; masks scaled with the same factor and thresholded at half), the GT mask's border in
// kGtContourColor, then the predicted silhouette's border (when `pred_mask` is non-empty) in
// kPredContourColor on top, one pixel wide at the thumbnail's resolution.
cv::Mat DrawOverlay(const cv::Mat& gt_rgb, const cv::Mat& gt_mask, const cv::Mat& pred_mask, int max_width);

struct OverlayImage {
  int frame = 0;
  std::string file;        // relative to OUT, '/' separated
  bool predicted = false;  // false: the prediction has no mesh for this frame (GT contour only)
};
// method -> sequence -> thumbnails, in frame order.
using OverlayIndex = std::map<std::string, std::map<std::string, std::vector<OverlayImage>>>;

// Writes the thumbnails of every method and sequence of `results` under `out`/overlays and
// appends the files to `written`. Dataset and prediction directories come from the results
// (dataset.path, prediction.path) unless overridden. Problems (a directory that does not
// exist, an unreadable file) throw when `options.required`; otherwise the methods concerned get
// no overlays and one warning line sums the problems up.
OverlayIndex WriteOverlays(const std::vector<MethodResult>& results, const OverlayOptions& options, const fs::path& out,
                           std::vector<std::string>* written);

}  // namespace paw4d::board
