#pragma once
// Reading paw4d-eval result files (docs/formats/results.md) for the leaderboard.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/json_io.h"

namespace paw4d::board {

// One metric column as declared by a results file.
struct MetricInfo {
  std::string name;       // key in the per-sequence "metrics" objects, e.g. "chamfer"
  std::string label;      // shown in tables, e.g. "Chamfer"; defaults to name
  bool higher_is_better = true;
  std::string unit;       // "m", "mm", "dB", "" ...
  std::string group;      // "2D Appearance", "3D Geometry", "Trajectory", "3D Pose", ...
  bool paper_column = false;  // the results file names it as a column of the paper's tables
};

struct SequenceResult {
  std::string name, species, camera_mode;
  int num_frames = 0;
  double coverage = 1.0;                   // fraction of frames that had a prediction
  std::map<std::string, double> metrics;   // metric name -> value (absent = not computed)
  Json extra;                              // optional drill-down data (trajectory, per_frame)
};

struct MethodResult {
  std::string file;                        // where it was read from
  std::string method;
  std::string protocol_version;
  std::string dataset_id;                  // dataset manifest SHA-256 (or "" if absent)
  std::string prediction_id;               // prediction manifest SHA-256 (or "" if absent)
  std::string dataset_path, prediction_path;  // directories evaluated (dataset.path, prediction.path; "" if absent)
  std::vector<MetricInfo> metrics;
  std::vector<SequenceResult> sequences;
  // Which 3-D alignment the method's numbers got, e.g. "Sim(3)/seq: cameras" (one similarity
  // per sequence into the GT world) or "ICP/frame"; "" when the file does not say (AlignmentLabel).
  std::string alignment;
};

// The alignment label of a results file: from summary.alignment (protocol 1.1) — world
// alignments other than none as "Sim(3)/seq: <mode>" (with counts "cameras 9, camera_pose 3" when they differ), per-frame ones as "ICP/frame",
// "SE(3)/frame", "Sim(3)/frame", joined by " + ", "none" when neither — else from
// options.align (1.0); "" when absent.
std::string AlignmentLabel(const Json& results);

// Reads and validates one results file; throws FormatError naming the file.
MethodResult LoadResult(const fs::path& path);

// Checks that all results share a protocol major version and a dataset; throws ValueError
// naming the two files that differ unless `allow_mixed`, in which case it returns a note that
// the tables print. Returns "" when everything matches.
std::string CheckComparable(const std::vector<MethodResult>& results, bool allow_mixed);

// The union of the metrics of all results, in the order they first appear, grouped by group:
// the paper's groups first in the paper's order (2D Appearance, 3D Geometry, Trajectory,
// 3D Pose), then other groups in order of first appearance.
std::vector<MetricInfo> MergeMetrics(const std::vector<MethodResult>& results);

}  // namespace paw4d::board
