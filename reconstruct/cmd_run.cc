// paw4d-recon run: the command line of RunRecon (reconstruct/pipeline.h).
#include <memory>
#include <string>

#include "cli/cli.h"
#include "core/errors.h"
#include "reconstruct/commands.h"
#include "reconstruct/pipeline.h"

namespace paw4d::recon {

void AddRunCommand(CLI::App& app) {
  auto opts = std::make_shared<RunOptions>();
  auto split = std::make_shared<std::string>("all");
  auto preset = std::make_shared<std::string>("auto");
  CLI::App* run = app.add_subcommand("run", "Fit the articulated model to sequences (ORMA motion stage) and write a prediction directory.");
  run->add_option("--seq", opts->seq, "one sequence folder DATASET/SEQ (exclusive with --all)");
  run->add_option("--all", opts->all, "a dataset folder: fit every sequence of --split (exclusive with --seq)");
  run->add_option("--split", *split, "with --all: eval | ablation | all")->default_val("all")->check(CLI::IsMember({"eval", "ablation", "all"}));
  run->add_option("--priors", opts->priors, "priors directory (docs/formats/priors.md); default: the dataset's GT masks, cameras and depth");
  run->add_option("--out", opts->out, "prediction directory to write (docs/formats/prediction.md)")->required();
  run->add_option("--config", opts->config, "JSON fit configuration (docs/reconstruction.md); flags below override it");
  run->add_option("--model", opts->model, "articulated model .npz (docs/formats/model.md); default: the built-in quadruped");
  run->add_option("--preset", *preset, "shape: a preset name of the model, 'auto' (species of meta.json) or 'mean'")->default_val("auto");
  run->add_option("--method-name", opts->method_name, "method name written to the prediction manifest")->default_val("ORMA");
  run->add_option("--fit-size", opts->fit_size, "longest image side used for fitting, pixels (>= 16)")->default_val(256);
  run->add_option("--iterations", opts->iterations, "maximum epochs of the whole motion stage, both passes when RSC runs a second pass (which takes min(--rsc-refine-iterations, N/2) of them); 0 = write the initialisation; -1 = the configuration's value (default 300)")->default_val(-1);
  std::string term_names;  // the built-in terms, in log-column order (fitter.h BuiltinTerms)
  for (const TermInfo& t : BuiltinTerms()) term_names += " " + t.name;
  AddListOption(run, "--weight", &opts->weights, "TERM=VALUE: set a loss weight (repeatable); terms:" + term_names);
  AddListOption(run, "--disable", &opts->disable, "TERM: switch a loss term off (repeatable)");
  run->add_flag("--no-depth", opts->no_depth, "switch off surface_depth, root_depth and depth_points (ablation)");
  run->add_flag("--no-temporal", opts->no_temporal, "switch off the three temporal terms (ablation)");
  run->add_flag("--fit-shape", opts->fit_shape, "fit shape coefficients shared by all frames (the default: every frame's silhouette and depth refine the species preset's betas, or the reference shape's with --reference-shape, whose per-vertex offsets stay)");
  run->add_flag("--no-fit-shape", opts->no_fit_shape, "keep the betas of the reference stage (or the preset) fixed in the motion stage");
  run->add_flag("--fit-offsets", opts->fit_offsets, "fit per-vertex rest-frame offsets shared by all frames (the default since the issue-17 dev sweep; SMALify/BARC-style instance deformation of the model against every frame's mask and depth) from epoch --offsets-start on, regularised by the terms offsets_lap (uniform-Laplacian smoothness) and offsets_l2 (magnitude); the offsets reach the written meshes and params.npz (docs/reconstruction.md 'Fitted instance offsets')");
  run->add_flag("--no-fit-offsets", opts->no_fit_offsets, "keep the per-vertex offsets fixed (none, or the reference shape's): the motion stage fits pose, root and β only, as before the dev sweep");
  run->add_option("--offsets-start", opts->offsets_start, "with --fit-offsets: first epoch that moves the offsets; -1 = the configuration's offsets_start_iteration (default 150)")->default_val(-1);
  run->add_option("--lr-offsets", opts->lr_offsets, "with --fit-offsets: Adam step of the offsets, model units (metres for the built-in model); -1 = the configuration's lr_offsets (default 0.002)")->default_val(-1);
  run->add_flag("--force", opts->force, "redo sequences already reconstructed with the same configuration");
  run->add_option("--shape", opts->shape, "shape.npz (or its folder) from `paw4d-recon shape`: its betas, per-vertex offsets and scale replace the reference stage's shape");
  run->add_flag("--reference-shape", opts->reference_shape, "use the reference stage's instance shape (betas + per-vertex offsets + scale fitted to the reference frame's depth, or to a priors reference_mesh) in the motion stage instead of the preset shape (off by default since the dev sweep, docs/reconstruction.md 'Development protocol')");
  run->add_flag("--no-reference-shape", opts->no_reference_shape, "keep the preset shape (--preset), the default; RSC still bakes on the model the shape stage placed");
  run->add_flag("--no-rsc", opts->no_rsc, "switch off the robust semantic correspondence term (same as --disable rsc; its default weight is 0 since the dev sweep, --weight rsc=0.5 switches it on)");
  run->add_option("--rsc-refine-iterations", opts->rsc_refine_iterations, "with RSC features baked from the reference frame: epochs of the second pass after re-baking at the first pass's pose, taken out of --iterations (at most half of them; 0 = one pass with the shape stage's placement)")->default_val(100)->check(CLI::NonNegativeNumber);
  run->add_option("--shape-frames", opts->shape_frames, "multi-frame reference shape (with --reference-shape): fuse the depth of this many frames (evenly spread, the reference frame included), carried into the reference frame's pose by the first motion pass, and refit the instance shape to them before the second pass; 1 = the reference frame's depth only")->default_val(1)->check(CLI::PositiveNumber);
  run->add_option("--reference-frame", opts->reference_frame, "reference frame of the shape stage and of RSC feature baking (0-based); -1 = the first frame with the mask away from the border and a large area")->default_val(-1);
  run->add_option("--init-yaws", opts->init_yaws, "heading candidates of the mask/depth initialisation (>= 1)")->default_val(8);
  run->add_flag("--both-ends,!--no-both-ends", opts->both_ends,
                "fit twice, from the initial placement and from it turned end to end (head and tail swapped), and keep the fit "
                "that moves head first when both travel at least half a body length along their body axis, else the one "
                "with the lower final loss (the default since the issue-17 dev sweep; about twice the fit time; undoes "
                "head-to-tail starts, docs/reconstruction.md 'Both ends'); fit_log.json records both losses and travels. "
                "--no-both-ends fits from the placement only");
  run->add_flag("--ends-by-loss", opts->ends_by_loss,
                "with --both-ends: always keep the fit with the lower final loss, also when the direction of travel would "
                "decide (for animals that move backwards)");
  run->add_option("--animal-size", opts->animal_size,
                  "the animal's assumed size over its species preset's, which sets the estimated world scale of the fit "
                  "(docs/reconstruction.md \"Estimated priors\"; the built-in generator's animals: 0.86 on the dev set); "
                  "the outputs stay in the input cameras' world, so with metric cameras it changes no unit, only the fit")
      ->default_val(1.0);
  run->add_flag("--metric-fit-world", opts->metric_fit_world,
                "with the dataset's metric Z-up cameras, fit in metres with +Z up (the former default) instead of "
                "the world scale and ground normal estimated from the scene as for priors; the fit then depends on the "
                "world the inputs are written in, and a run on level-0 priors is no longer this run moved");
  const auto joints = AddJointOptions(run, &opts->joints);
  run->callback([opts, split, preset, joints]() {
    opts->split = formats::ParseSplit(*split);
    opts->joints.source = ParseJointSource(*joints);
    opts->preset = ShapePreset::Parse(*preset);
    const int failed = RunRecon(*opts);
    if (failed)
      throw ValueError((opts->out / "manifest.json").string(),
                       fmt::format("{} sequence(s) failed and were not written (failed_sequences)", failed),
                       "each entry's hint says what helps, e.g. without --reference-shape and L_RSC when the reference frame has too few depth points (tiny images)");
  });
}

}  // namespace paw4d::recon
