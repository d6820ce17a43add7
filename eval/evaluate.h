#pragma once
// The PAW4D evaluation protocol (docs/metrics.md, protocol 1.0.0): scores a prediction
// directory against a dataset and produces results.json (docs/formats/results.md) and the
// per-frame CSV. `paw4d-eval` is a thin CLI over RunEval / RunCheck.
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "core/fs.h"
#include "core/json_io.h"

namespace paw4d::eval {

struct EvalOptions {
  fs::path pred_dir;                // prediction directory (docs/formats/prediction.md)
  fs::path gt_dir;                  // dataset directory (docs/formats/dataset.md)
  fs::path out;                     // results.json; empty = do not write
  fs::path per_frame_csv;           // empty = do not write
  std::string split = "eval";       // eval | ablation | all
  std::vector<std::string> sequences;  // only these (empty = all of the split)
  std::string align = "auto";       // 3D alignment: auto | none | icp | se3 | sim3
  std::string traj_align = "sim3";  // trajectory alignment: none | se3 | sim3
  int samples = 10000;              // surface samples per mesh (Chamfer, F-score, ICP)
  uint64_t seed = 0;                // sampling seed
  double voxel_rel = 1.0 / 128.0;   // IoU3D voxel = voxel_rel × GT bbox diagonal
  double voxel_size = 0;            // metres; > 0 overrides voxel_rel
  bool allow_missing = false;       // score what exists, report coverage
  int threads = 0;                  // 0 = TBB default
};

// The protocol's fixed F-score thresholds (metres).
const std::vector<double>& FscoreThresholds();

// Runs the evaluation; returns results.json's content and fills `csv` (if non-null) with the
// per-frame CSV. Throws paw4d::Error with one clear message on bad input.
Json Evaluate(const EvalOptions& options, std::string* csv = nullptr);

// Evaluate, then write --out / --per-frame atomically and print a short summary on stdout.
void RunEval(const EvalOptions& options);

// `paw4d-eval check --pred DIR [--gt DATASET]`: prints problems; throws FormatError if any.
void RunCheck(const fs::path& pred_dir, const std::optional<fs::path>& gt_dir);

// Registers the top-level options and the `check` subcommand on a paw4d::RunTool app.
void AddEvalCommands(CLI::App& app);

}  // namespace paw4d::eval
