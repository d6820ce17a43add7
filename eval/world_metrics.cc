#include "eval/world_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"
#include "geometry/similarity.h"

namespace paw4d::eval {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Rows [begin, end) of the track stacked into one point set per side.
void Stack(const PointTrack& track, size_t begin, size_t end, MatX3d* pred, MatX3d* gt) {
  const Eigen::Index n = track.pred.empty() ? 0 : track.pred[0].rows();
  pred->resize(static_cast<Eigen::Index>(end - begin) * n, 3);
  gt->resize(pred->rows(), 3);
  for (size_t i = begin; i < end; ++i) {
    pred->middleRows(static_cast<Eigen::Index>(i - begin) * n, n) = track.pred[i];
    gt->middleRows(static_cast<Eigen::Index>(i - begin) * n, n) = track.gt[i];
  }
}

double MeanPointDistance(const MatX3d& a, const MatX3d& b) { return (a - b).rowwise().norm().mean(); }

}  // namespace

void CheckTrack(const PointTrack& track) {
  PAW4D_CHECK(track.pred.size() == track.frames.size() && track.gt.size() == track.frames.size(),
              "track has {} frames, {} predicted and {} GT point sets", track.frames.size(), track.pred.size(),
              track.gt.size());
  for (size_t i = 0; i < track.size(); ++i) {
    PAW4D_CHECK(track.pred[i].rows() == track.pred[0].rows() && track.gt[i].rows() == track.pred[0].rows(),
                "track row {} has {} predicted and {} GT points, row 0 has {}", i, track.pred[i].rows(),
                track.gt[i].rows(), track.pred[0].rows());
    PAW4D_CHECK(i == 0 || track.frames[i] > track.frames[i - 1], "track frames are not increasing at row {}", i);
  }
}

double FiniteMean(const std::vector<double>& values) {
  double sum = 0;
  int n = 0;
  for (double v : values)
    if (std::isfinite(v)) sum += v, ++n;
  return n > 0 ? sum / n : kNaN;
}

std::vector<double> SegmentAlignedJointErrors(const PointTrack& track, int segment_length, int align_frames) {
  CheckTrack(track);
  PAW4D_CHECK(segment_length > 0, "segment length must be positive");
  std::vector<double> errors(track.size(), kNaN);
  size_t begin = 0;
  while (begin < track.size()) {
    const int segment = track.frames[begin] / segment_length;
    size_t end = begin;
    while (end < track.size() && track.frames[end] / segment_length == segment) ++end;
    const size_t fit_end = align_frames > 0 ? std::min(end, begin + static_cast<size_t>(align_frames)) : end;
    MatX3d fit_pred, fit_gt;
    Stack(track, begin, fit_end, &fit_pred, &fit_gt);
    try {
      const geometry::Similarity s = geometry::Umeyama(fit_pred, fit_gt, geometry::AlignMode::kSim3);
      for (size_t i = begin; i < end; ++i) errors[i] = 1000.0 * MeanPointDistance(s.Apply(track.pred[i]), track.gt[i]);
    } catch (const ValueError&) {
      // Fewer than 3 points or no spread: the segment has no defined alignment (NaN rows).
    }
    begin = end;
  }
  return errors;
}

double RootTranslationError(const PointTrack& root) {
  CheckTrack(root);
  if (root.size() < 3) return kNaN;
  MatX3d pred, gt;
  Stack(root, 0, root.size(), &pred, &gt);
  PAW4D_CHECK(pred.rows() == static_cast<Eigen::Index>(root.size()), "RTE needs one root point per frame");
  double path = 0;
  for (Eigen::Index t = 0; t + 1 < gt.rows(); ++t) path += (gt.row(t + 1) - gt.row(t)).norm();
  if (!(path >= 1e-3)) return kNaN;
  const geometry::Similarity rigid = geometry::Umeyama(pred, gt, geometry::AlignMode::kSe3);
  return 100.0 * MeanPointDistance(rigid.Apply(pred), gt) / path;
}

double AccelerationError(const PointTrack& track, double fps) {
  CheckTrack(track);
  double sum = 0;
  int n = 0;
  for (size_t i = 1; i + 1 < track.size(); ++i) {
    if (track.frames[i - 1] != track.frames[i] - 1 || track.frames[i + 1] != track.frames[i] + 1) continue;
    const MatX3d accel_pred = track.pred[i + 1] - 2 * track.pred[i] + track.pred[i - 1];
    const MatX3d accel_gt = track.gt[i + 1] - 2 * track.gt[i] + track.gt[i - 1];
    sum += (accel_pred - accel_gt).rowwise().norm().mean() * fps * fps;
    ++n;
  }
  return n > 0 ? sum / n : kNaN;
}

double PawSliding(const PointTrack& paws, double fps, const PlantedPaw& planted) {
  CheckTrack(paws);
  if (paws.size() < 2) return kNaN;
  const Eigen::Index n = paws.gt[0].rows();
  std::vector<double> lowest(n, std::numeric_limits<double>::infinity());
  for (const MatX3d& g : paws.gt)
    for (Eigen::Index j = 0; j < n; ++j) lowest[j] = std::min(lowest[j], g(j, 2));
  double sum = 0;
  int count = 0;
  for (size_t i = 0; i + 1 < paws.size(); ++i) {
    if (paws.frames[i + 1] != paws.frames[i] + 1) continue;
    for (Eigen::Index j = 0; j < n; ++j) {
      const double height = paws.gt[i](j, 2) - lowest[j];
      const double gt_speed = (paws.gt[i + 1].row(j) - paws.gt[i].row(j)).norm() * fps;
      if (height > planted.max_height_m || gt_speed > planted.max_speed_mps) continue;
      const Eigen::RowVector3d d = paws.pred[i + 1].row(j) - paws.pred[i].row(j);
      sum += std::hypot(d(0), d(1)) * fps;
      ++count;
    }
  }
  return count > 0 ? sum / count : kNaN;
}

}  // namespace paw4d::eval
