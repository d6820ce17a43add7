// paw4d-gen priors: simulated MegaSaM/SAM-like priors from a dataset's ground truth.
#include <cmath>
#include <memory>

#include <fmt/format.h>

#include "cli/cli.h"
#include "core/errors.h"
#include "dataset_gen/commands.h"
#include "dataset_gen/prior_sim.h"

namespace paw4d::gen {
namespace {

// "NAME=VALUE" of --param into `params` (UsageError naming the bad item).
void ParseParams(const std::vector<std::string>& items, std::map<std::string, double>* params) {
  for (const auto& item : items) {
    const auto eq = item.find('=');
    if (eq == std::string::npos)
      throw UsageError("--param", fmt::format("'{}' is not NAME=VALUE", item), "e.g. --param depth_noise=0.05");
    double value = 0;
    try {
      size_t used = 0;
      value = std::stod(item.substr(eq + 1), &used);
      if (used != item.size() - eq - 1) throw std::invalid_argument("trailing characters");
    } catch (const std::exception&) {
      throw UsageError("--param", fmt::format("'{}': the value is not a number", item), "");
    }
    (*params)[item.substr(0, eq)] = value;
  }
}

}  // namespace

void AddPriorsCommand(CLI::App& app) {
  auto o = std::make_shared<PriorSimOptions>();
  auto dataset = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto kinds = std::make_shared<std::vector<std::string>>(std::vector<std::string>{"cameras", "depth", "masks"});
  auto params = std::make_shared<std::vector<std::string>>();
  CLI::App* cmd = app.add_subcommand(
      "priors",
      "Simulated priors (docs/generator.md, section \"priors\"): degrade the dataset's ground truth into a priors "
      "directory read by `paw4d-recon run --priors`: cameras and depth in a world moved by a random similarity "
      "(MegaSaM-like, one unknown scale), noisy masks (SAM-like) and, on request, per-frame poses (AniMer+-like). A seeded "
      "simulation, not MegaSaM, SAM or AniMer+ output");
  cmd->add_option("dataset", *dataset, "Dataset folder (with manifest.json)")->required();
  cmd->add_option("--out", *out, "Priors folder to write (docs/formats/priors.md)")->required();
  AddListOption(cmd, "--seq", &o->sequences, "Sequences to simulate (comma separated or repeated); default: all");
  cmd->add_option("--level", o->level, "Noise level: 0 = exact ground truth in a moved world; every noise size grows "
                                       "linearly with it (level 1 sizes in docs/generator.md)")->capture_default_str();
  cmd->add_option("--seed", o->seed, "Seed of every random draw (world similarity, noise)")->capture_default_str();
  AddListOption(cmd, "--kinds", kinds.get(), "Prior kinds to write, comma separated: cameras, depth, masks, pose_init (without "
                                     "cameras the reconstruction uses the dataset's cameras and calibrates the depth scale; "
                                     "pose_init, AniMer+-like per-frame poses of the built-in model fitted to the GT joints, "
                                     "needs the dataset's joints.npy)")->default_str("cameras,depth,masks");
  cmd->add_option("--world-scale", o->world_scale, "Fixed scale of the world similarity (> 0); 0 = random, "
                                                   "log-uniform in [0.2, 5]")->capture_default_str();
  cmd->add_option("--camera-level", o->camera_level, "Level of the camera noise only (default: --level)");
  cmd->add_option("--depth-level", o->depth_level, "Level of the depth noise only (default: --level)");
  cmd->add_option("--mask-level", o->mask_level, "Level of the mask noise only (default: --level)");
  cmd->add_option("--pose-level", o->pose_level, "Level of the pose prior's errors only (default: --level; kind pose_init)");
  auto pose_noise = std::make_shared<double>(-1);  // -1: from the levels (only shown in --help)
  CLI::Option* pose_noise_option = cmd->add_option("--pose-noise-deg", *pose_noise,
                  "Joint-angle noise of the pose prior: sigma per axis in degrees of every joint but the root "
                  "(= --param pose_rotation_deg=V; default: from the levels, 5 at level 1)");
  AddListOption(cmd, "--param", params.get(),
                  fmt::format("NAME=VALUE: set one noise parameter (repeatable), applied after the levels; names: {}",
                              fmt::join(PriorSimParams::Names(), ", ")));
  cmd->add_flag("--force", o->force, "Replace --out when it exists");
  cmd->callback([o, dataset, out, kinds, params, pose_noise, pose_noise_option]() {
    o->dataset = *dataset;
    o->out = *out;
    o->kinds.clear();
    for (const auto& k : *kinds) o->kinds.push_back(ParsePriorKind(k));
    ParseParams(*params, &o->params);
    if (pose_noise_option->count() > 0) {
      if (!std::isfinite(*pose_noise) || *pose_noise < 0)
        throw UsageError("--pose-noise-deg", fmt::format("must be a finite angle >= 0 degrees, got {}", *pose_noise), "");
      if (o->params.count("pose_rotation_deg"))
        throw UsageError("--pose-noise-deg", "given together with --param pose_rotation_deg", "pass one of them");
      o->params["pose_rotation_deg"] = *pose_noise;
    }
    SimulatePriors(*o);
  });
}

}  // namespace paw4d::gen
