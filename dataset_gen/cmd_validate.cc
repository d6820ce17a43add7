// paw4d-gen validate: rasterise every GT mesh with its stored camera and compare with Blender's
// mask and depth; check counts, manifests and hashes.
#include <memory>

#include <fmt/core.h>

#include "core/errors.h"
#include "dataset_gen/commands.h"
#include "dataset_gen/validate.h"

namespace paw4d::gen {

void AddValidateCommand(CLI::App& app) {
  auto o = std::make_shared<ValidateOptions>();
  auto dataset = std::make_shared<std::string>();
  auto report = std::make_shared<std::string>();
  auto no_hashes = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand(
      "validate", "Check a PAW4D dataset: GT mesh rasterised with the stored camera vs Blender's mask (IoU) and depth "
                  "(median relative error), file counts, manifests, SHA-256s; exit 1 listing bad frames");
  cmd->add_option("dataset", *dataset, "Dataset folder (with manifest.json)")->required();
  cmd->add_option("--min-iou", o->min_iou, "Smallest accepted mask IoU per frame, in [0, 1]")->capture_default_str();
  cmd->add_option("--min-iou-real", o->min_iou_real,
                  "Smallest accepted mask IoU per frame of a captured sequence (real segmentation vs a fitted GT "
                  "mesh, e.g. PFERD), in [0, 1]")
      ->capture_default_str();
  cmd->add_option("--max-depth-error", o->max_depth_rel_error,
                  "Largest accepted median relative depth error per frame, inside both masks")->capture_default_str();
  cmd->add_flag("--no-hashes", *no_hashes, "Skip the SHA-256 checks (faster)");
  cmd->add_option("--sequence", o->sequences, "Check only these sequences (repeatable; default: all)");
  cmd->add_option("--frame-step", o->frame_step, "Check every n-th frame (1: all)")->capture_default_str();
  cmd->add_option("--report", *report, "Also write the report as JSON to this file")->default_str("none");
  cmd->callback([o, dataset, report, no_hashes]() {
    o->dataset = *dataset;
    o->check_hashes = !*no_hashes;
    ValidateReport r = ValidateDataset(*o);
    if (!report->empty()) WriteJson(*report, r.ToJson());
    fmt::print("{}", r.Text());
    std::fflush(stdout);
    if (!r.ok())
      throw ValueError(*dataset, fmt::format("{} bad frames, {} problems (listed above)", r.bad_frames.size(), r.problems.size()),
                       "re-render the listed sequences (delete their folders and rerun paw4d-gen render)");
  });
}

}  // namespace paw4d::gen
