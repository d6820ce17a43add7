// paw4d-gen plan: scan a DeformingThings4D-layout folder, filter, and sample every job's
// parameters (docs/formats/plan.md, docs/generator.md).
#include <cstdio>
#include <map>
#include <memory>

#include "cli/cli.h"
#include "core/errors.h"
#include "core/log.h"
#include "dataset_gen/commands.h"
#include "dataset_gen/plan.h"

namespace paw4d::gen {

void AddPlanCommand(CLI::App& app) {
  auto o = std::make_shared<PlanOptions>();
  auto source = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto table = std::make_shared<std::string>();
  auto deny = std::make_shared<std::string>();
  auto print_table = std::make_shared<bool>(false);
  auto preset = std::make_shared<std::string>();
  auto targets = std::make_shared<std::string>();
  auto allow = std::make_shared<std::string>();
  auto ablation = std::make_shared<std::string>();
  auto all_modes = std::make_shared<bool>(false);
  auto one_mode = std::make_shared<bool>(false);
  auto hdri_dir = std::make_shared<std::string>();
  auto appearance_dir = std::make_shared<std::string>();
  auto terrain = std::make_shared<std::string>();
  auto camera_modes = std::make_shared<std::vector<std::string>>(CameraModeNames(o->camera_modes));
  auto source_up = std::make_shared<std::string>(SourceUpName(o->source_up));
  CLI::App* cmd = app.add_subcommand(
      "plan", "Scan a DeformingThings4D-layout folder, filter sequences (with reasons) and sample every job's render "
              "parameters into plan.json");
  cmd->add_option("--source", *source, "Source folder: SOURCE/<objectID>_<action>/<objectID>_<action>.anime (required)");
  cmd->add_option("--out", *out, "Plan file to write, e.g. plan.json (required)");
  cmd->add_option("--species-table", *table, "Species table JSON replacing the built-in one (see --print-species-table)")
      ->default_str("built-in");
  cmd->add_flag("--print-species-table", *print_table, "Print the built-in species table as JSON and exit");
  cmd->add_option("--deny-list", *deny, "Text file of sequence names or globs to exclude, one per line, '#' comments")
      ->default_str("none");
  cmd->add_option("--preset", *preset,
                  "paw4d: the paper's composition: --targets dog=51,fox=47,puma=13,bear=4, one camera mode per "
                  "animation (115 videos; --all-modes for 345), 6 ablation animations (docs/generator.md)")
      ->check(CLI::IsMember({"paw4d"}))->default_str("none");
  cmd->add_option("--targets", *targets,
                  "Animations per species, SPECIES=COUNT,... (selects the species): the COUNT usable animations with "
                  "the smallest hash of <seed>/select/<name>; an error lists the shortfall per species")
      ->default_str("none (all usable)");
  cmd->add_option("--allow-list", *allow, "Text file of sequence names or globs: only these are candidates ('#' comments)")
      ->default_str("none");
  cmd->add_flag("--all-modes", *all_modes, "With --preset paw4d: every camera mode per animation (345 videos)");
  cmd->add_flag("--one-mode-per-animation", *one_mode,
                "One camera mode per animation, dealt round-robin over animations ordered by species and selection "
                "hash (balanced across modes and species); the default of --preset paw4d");
  cmd->add_option("--ablation-list", *ablation,
                  "Text file of animation names (<objectID>_<action>) for the ablation split; replaces --num-ablation")
      ->default_str("none");
  AddListOption(cmd, "--species", &o->species, "Species to keep, comma separated (names of the species table)")->default_str("dog,fox,puma,bear");
  AddListOption(cmd, "--camera-modes", camera_modes.get(), "Camera modes per sequence, comma separated; allowed: follow, fixed, orbit")
      ->default_str("follow,fixed,orbit");
  cmd->add_option("--modes-per-source", o->modes_per_source,
                  "0: every camera mode per source; k: the i-th source gets modes i..i+k-1 (demo-sized plans)")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Dataset seed (any string): every job parameter derives from it and the job name")
      ->capture_default_str();
  cmd->add_option("--fps", o->fps, "Frame rate (frames/s) for sources without a sidecar fps")->capture_default_str();
  cmd->add_option("--min-duration", o->min_duration_s, "Shortest kept sequence (seconds)")->capture_default_str();
  cmd->add_option("--max-frames", o->max_frames, "Keep at most this many frames per sequence (0: all)")->capture_default_str();
  cmd->add_option("--source-scale", o->source_scale, "Metres per source unit (DeformingThings4D is assumed to be metres)")
      ->capture_default_str();
  cmd->add_option("--source-up", *source_up, "Up axis of the sources: z (as is) or y (rotated to z up)")
      ->check(CLI::IsMember({"z", "y"}))->capture_default_str();
  cmd->add_option("--max-penetration", o->max_penetration,
                  "Exclude when the lowest point sinks below the median contact level by more than this fraction of "
                  "the body height")->capture_default_str();
  cmd->add_option("--max-root-step", o->max_root_step,
                  "Exclude when the root moves more than this fraction of the body length in one frame")
      ->capture_default_str();
  cmd->add_option("--max-lift", o->max_lift,
                  "Exclude when the whole body lifts above the contact level by more than this fraction of the body "
                  "height")->capture_default_str();
  cmd->add_option("--width", o->width, "Image width (pixels, 16..8192)")->capture_default_str();
  cmd->add_option("--height", o->height, "Image height (pixels, 16..8192)")->capture_default_str();
  cmd->add_option("--samples", o->samples, "Cycles samples per pixel (adaptive sampling on)")->capture_default_str();
  cmd->add_option("--num-ablation", o->num_ablation,
                  "Animations whose videos all go to the ablation split, stratified by species (hash order within a "
                  "species)")
      ->capture_default_str();
  cmd->add_option("--hdri-dir", *hdri_dir,
                  "Folder of user HDRIs (every *.exr / *.hdr, equirectangular, any resolution; each is checked) "
                  "replacing Blender's shipped ones")
      ->default_str("none");
  cmd->add_option("--appearance-dir", *appearance_dir,
                  "External appearance: DIR/<objectID>/<variant>/ with mesh.glb|mesh.gltf|mesh.obj + texture.png|jpg "
                  "(textured rest-pose mesh with UVs in the .anime's axes; a glTF/GLB may embed its texture instead) or "
                  "colors.npy ((V,3) linear RGB); one variant per source by hash")
      ->default_str("none");
  cmd->add_option("--terrain", *terrain,
                  "User terrain mesh (metres; OBJ/PLY Z up, glTF/GLB +Y up; flat at z = 0 and covering the ground under "
                  "the animals) replacing the procedural terrain")
      ->default_str("procedural");
  AddListOption(cmd, "--hdris", &o->hdris, "HDRIs to sample from (Blender's shipped studiolights/world files), comma separated")->default_str("forest.exr,courtyard.exr,sunrise.exr,sunset.exr,city.exr");
  cmd->callback([o, source, out, table, deny, print_table, preset, targets, allow, ablation, all_modes, one_mode,
                 hdri_dir, appearance_dir, terrain, source_up, camera_modes]() {
    if (*print_table) {
      std::fputs(DefaultSpeciesTable().ToJson().dump(2).append("\n").c_str(), stdout);
      return;
    }
    if (source->empty() || out->empty())
      throw UsageError("", "--source and --out are required", "paw4d-gen plan --source DIR --out plan.json");
    o->source_dir = *source;
    o->source_up = ParseSourceUp(*source_up);
    o->camera_modes = ParseNameList<CameraMode>(*camera_modes, "--camera-modes", ParseCameraMode);
    o->species_table = *table;
    o->deny_list = *deny;
    o->allow_list = *allow;
    o->hdri_dir = *hdri_dir;
    o->appearance_dir = *appearance_dir;
    o->terrain = *terrain;
    o->ablation_list = *ablation;
    if (*all_modes && *one_mode) throw UsageError("", "--all-modes and --one-mode-per-animation exclude each other", "");
    if (*all_modes && preset->empty()) throw UsageError("", "--all-modes only applies to --preset paw4d", "drop it");
    o->preset = *preset;
    if (*preset == "paw4d") {
      o->targets = PaperSpeciesTargets();
      o->mode_policy = *all_modes ? ModePolicy::kAll : ModePolicy::kOne;
    }
    if (*one_mode) o->mode_policy = ModePolicy::kOne;
    if (!targets->empty()) o->targets = ParseSpeciesTargets(*targets);
    Plan plan = MakePlan(*o);
    WritePlan(*out, plan);
    std::map<std::string, int> reasons;
    for (const auto& s : plan.sources)
      for (const auto& e : s.exclusions) ++reasons[e.code];
    LogInfo("plan: {} sources, {} included, {} excluded, {} jobs -> {}", plan.sources.size(), plan.num_included(),
            plan.sources.size() - plan.num_included(), plan.jobs.size(), *out);
    for (const auto& [code, n] : reasons) LogInfo("plan:   excluded for {}: {}", code, n);
    for (const auto& s : plan.sources)
      for (const auto& e : s.exclusions) LogDebug("plan:   {}: {}: {}", s.name, e.code, e.detail);
    if (plan.jobs.empty())
      throw ValueError(*out, "no sequence passed the filters (the plan lists every exclusion with its reason)",
                       "check --species, the species table and the thresholds");
  });
}

}  // namespace paw4d::gen
