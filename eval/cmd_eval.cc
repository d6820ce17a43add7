// paw4d-eval --pred DIR [--gt DATASET]: scores a prediction directory (eval/evaluate.h), writes
// results.json and the per-frame CSV atomically, prints the paper's columns on stdout.
#include <memory>

#include <fmt/core.h>

#include "cli/cli.h"
#include "core/errors.h"
#include "core/fs.h"
#include "core/log.h"
#include "eval/commands.h"
#include "eval/evaluate.h"

namespace paw4d::eval {

namespace {

// The text of --voxel-rel: a number or a fraction a/b.
double ParseVoxelRel(const std::string& v) {
  try {
    const auto slash = v.find('/');
    size_t used = 0;
    if (slash == std::string::npos) {
      const double x = std::stod(v, &used);
      if (used != v.size()) throw std::invalid_argument(v);
      return x;
    }
    return std::stod(v.substr(0, slash)) / std::stod(v.substr(slash + 1));
  } catch (const std::exception&) {
    throw UsageError("", fmt::format("--voxel-rel '{}' is not a number or a fraction a/b", v), "e.g. 1/128 or 0.0078125");
  }
}

// The options as typed; enum-like ones are parsed once into EvalOptions' enums.
struct EvalCommandOptions {
  std::string pred, gt, out, per_frame;
  std::string split = "eval", align = "auto", world_align = "auto", traj_align = "sim3", voxel_rel = "1/128";
  EvalOptions eval;
};

void PrintSummary(const Json& results) {
  const Json& mean = results["summary"]["sequence_mean"];
  const Json& dataset = results["dataset"];
  fmt::print("{} on {} (dataset from {}; {} sequences, {} frames, coverage {:.1f}%)\n", results["method"].get<std::string>(),
             dataset["path"].get<std::string>(), dataset["source"].get<std::string>(),
             results["summary"]["coverage"]["sequences_scored"].get<int>(),
             results["summary"]["coverage"]["frames_scored"].get<int>(),
             100.0 * results["summary"]["coverage"]["fraction"].get<double>());
  for (const auto& m : results["metrics"]) {
    if (m["column"].is_null()) continue;
    const Json& v = mean[m["name"].get<std::string>()];
    fmt::print("  {:<20} {:>12} {}\n", m["column"].get<std::string>(), v.is_null() ? "n/a" : fmt::format("{:.4f}", v.get<double>()),
               m["unit"].get<std::string>());
  }
  // Which world alignment the sequences got (auto says which; details per sequence in results.json).
  std::string world;
  for (const auto& [mode, n] : results["summary"]["alignment"]["world"].items())
    if (mode != "none") world += fmt::format("{}{} {}", world.empty() ? "" : ", ", mode, n.get<int>());
  if (!world.empty()) fmt::print("  world alignment (sequences): {}\n", world);
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto c = std::make_shared<EvalCommandOptions>();
  EvalOptions& o = c->eval;
  app.add_option("--pred", c->pred, "Prediction directory (docs/formats/prediction.md)");
  app.add_option("--gt", c->gt,
                 "Dataset directory (docs/formats/dataset.md); default: the dataset the prediction manifest records "
                 "(\"dataset\": path and manifest SHA-256, checked), else $PAW4D_DATASET");
  app.add_option("--out", c->out, "Write results.json here (docs/formats/results.md); default: none, summary on stdout");
  app.add_option("--per-frame", c->per_frame, "Write the per-frame metrics CSV here");
  app.add_option("--split", c->split, "Sequences to score: eval | ablation | all")->capture_default_str();
  AddListOption(&app, "--sequence", &o.sequences, "Only these sequence names (repeatable); default: the whole split");
  app.add_option("--align", c->align,
                 "Per-frame 3D alignment before IoU3D/Chamfer: auto (none for world-frame metric predictions, icp "
                 "otherwise) | none | icp (per-frame multi-start similarity ICP) | se3 | sim3 (Umeyama on "
                 "corresponding vertices)")
      ->capture_default_str();
  app.add_option("--world-align", c->world_align,
                 "One Sim(3) per sequence from the prediction's world to GT's, before every 3D and world metric: auto "
                 "(none when the prediction used the GT cameras, else cameras when their centres are well "
                 "conditioned, else trajectory; says which) | none | cameras (Umeyama on camera centres) | trajectory "
                 "(on the root/centroid track) | first-frames (on the first --align-frames frames only); degenerate "
                 "cases fall back to the first camera pose (docs/metrics.md)")
      ->capture_default_str();
  app.add_option("--align-frames", o.align_frames, "Frames k of --world-align first-frames (count)")->capture_default_str();
  app.add_option("--traj-align", c->traj_align, "Trajectory alignment (evo-style Umeyama): none | se3 | sim3")
      ->capture_default_str();
  app.add_option("--samples", o.samples, "Surface samples per mesh for Chamfer / F-score / ICP (count)")
      ->capture_default_str();
  app.add_option("--seed", o.seed, "Seed of the surface sampling")->capture_default_str();
  app.add_option("--voxel-rel", c->voxel_rel, "IoU3D voxel size relative to the GT bbox diagonal (number or a/b)")
      ->capture_default_str();
  app.add_option("--voxel-size", o.voxel_size, "IoU3D voxel size in metres (overrides --voxel-rel); 0 = relative")
      ->capture_default_str();
  app.add_flag("--allow-missing", o.allow_missing,
               "Score the frames that have predictions and report coverage instead of failing");
  app.add_option("--threads", o.threads, "Worker threads (0 = all cores); results do not depend on it")
      ->capture_default_str();
  app.add_option("--voxels-out", o.voxels_out,
                 "Write each scored frame's IoU3D occupancy (GT, prediction, intersection) as OpenVDB files "
                 "DIR/<sequence>/{gt,pred,intersection}_<frame>.vdb (Blender: docs/evaluation.md); changes no number");

  app.callback([&app, c] {
    if (!app.get_subcommands().empty()) return;
    EvalOptions& eval = c->eval;
    eval.pred_dir = c->pred;
    eval.gt_dir = c->gt;
    eval.split = ParseSplit(c->split);
    eval.align = ParseFrameAlign(c->align);
    eval.world_align = ParseWorldAlign(c->world_align);
    eval.traj_align = ParseAlignMode(c->traj_align);
    eval.voxel_rel = ParseVoxelRel(c->voxel_rel);
    eval.Check();
    std::string csv;
    const Json results = Evaluate(eval, c->per_frame.empty() ? nullptr : &csv);
    if (!c->out.empty()) WriteJson(c->out, results);
    if (!c->per_frame.empty()) WriteFileAtomic(c->per_frame, csv);
    PrintSummary(results);
    if (!c->out.empty()) LogInfo("wrote {}", c->out);
  });
}

}  // namespace paw4d::eval
