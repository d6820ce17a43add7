#pragma once
// The PAW4D evaluation protocol (docs/metrics.md, protocol 1.1.0): scores a prediction
// directory against a dataset and produces results.json (docs/formats/results.md) and the
// per-frame CSV. Evaluate() loads the files (eval/loading.h) and calls the pure scoring
// functions over in-memory data (eval/scoring.h); `paw4d-eval` (eval/cmd_*.cc) is a thin
// command over it.
//
//   EvalOptions o;
//   o.pred_dir = "predictions/orma";   // o.gt_dir empty: the dataset the prediction records
//   o.Check();
//   const Json results = Evaluate(o);
#include <string>
#include <vector>

#include "core/fs.h"
#include "core/json_io.h"
#include "eval/world_alignment.h"
#include "formats/prediction.h"
#include "geometry/similarity.h"

namespace paw4d::eval {

using formats::ParseSplit;
using formats::Split;
using formats::SplitName;
using geometry::AlignMode;
using geometry::AlignModeName;
using geometry::ParseAlignMode;

// Per-frame 3-D alignment before IoU3D / Chamfer (docs/metrics.md, "Alignment").
enum class FrameAlign { kAuto, kNone, kIcp, kSe3, kSim3 };
FrameAlign ParseFrameAlign(const std::string& text);  // "auto" | "none" | "icp" | "se3" | "sim3"
const char* FrameAlignName(FrameAlign align);

struct EvalOptions {
  fs::path pred_dir;                      // prediction directory (docs/formats/prediction.md)
  fs::path gt_dir;                        // dataset directory; empty = the prediction manifest's
                                          //   "dataset", else $PAW4D_DATASET (ResolveDataset)
  Split split = Split::kEval;
  std::vector<std::string> sequences;     // only these (empty = all of the split)
  FrameAlign align = FrameAlign::kAuto;   // per-frame 3-D alignment
  WorldAlign world_align = WorldAlign::kAuto;  // one Sim(3) per sequence (eval/world_alignment.h)
  int align_frames = kDefaultAlignFrames; // k of --world-align first-frames
  AlignMode traj_align = AlignMode::kSim3;  // trajectory alignment (evo): none | se3 | sim3
  int samples = 10000;                    // surface samples per mesh (Chamfer, F-score, ICP)
  uint64_t seed = 0;                      // sampling seed
  double voxel_rel = 1.0 / 128.0;         // IoU3D voxel = voxel_rel × GT bbox diagonal
  double voxel_size = 0;                  // metres; > 0 overrides voxel_rel
  bool allow_missing = false;             // score what exists, report coverage
  int threads = 0;                        // 0 = TBB default
  fs::path voxels_out;                    // each scored frame's IoU3D occupancy as .vdb files
                                          //   (eval/voxel_export.h); empty = none; no number changes

  // Throws UsageError naming the option, its bad value and the allowed range.
  void Check() const;
};

// The protocol's fixed F-score thresholds (metres).
const std::vector<double>& FscoreThresholds();

// Runs the evaluation; returns results.json's content and fills `csv` (if non-null) with the
// per-frame CSV. Calls options.Check(). Throws paw4d::Error with one clear message on bad input.
Json Evaluate(const EvalOptions& options, std::string* csv = nullptr);

}  // namespace paw4d::eval
