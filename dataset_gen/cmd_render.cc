// paw4d-gen render: render the jobs of a plan with Blender into a PAW4D dataset
// (docs/formats/dataset.md). Resumable; --jobs I/N shards; --workers K parallel Blender processes.
#include <memory>

#include "dataset_gen/commands.h"
#include "dataset_gen/render.h"

namespace paw4d::gen {

void AddRenderCommand(CLI::App& app) {
  auto o = std::make_shared<RenderOptions>();
  auto plan = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto shard = std::make_shared<std::string>("0/1");
  auto scripts = std::make_shared<std::string>();
  auto timing = std::make_shared<std::string>();
  auto source = std::make_shared<std::string>();
  auto device = std::make_shared<std::string>(RenderDeviceName(o->device));
  CLI::App* cmd = app.add_subcommand(
      "render", "Render a plan into a PAW4D dataset: C++ geometry (meshes, cameras) + one Blender process per job "
                "(RGB, mask, depth); finished jobs are skipped");
  cmd->add_option("--plan", *plan, "plan.json written by paw4d-gen plan")->required();
  cmd->add_option("--out", *out, "Dataset folder (created)")->required();
  cmd->add_option("--source", *source,
                  "Source folder replacing the plan's source_dir (sources moved since planning, or a dataset's "
                  "plan.json copy, which holds no machine path)")
      ->default_str("the plan's");
  cmd->add_option("--jobs", *shard, "Shard I/N: render jobs i with i % N == I (plan order), e.g. $SLURM_ARRAY_TASK_ID/64")
      ->capture_default_str();
  cmd->add_option("--workers", o->workers, "Parallel local Blender processes, 1..256")->capture_default_str();
  cmd->add_option("--threads", o->threads, "Cycles threads per Blender process (0: all cores / workers)")
      ->capture_default_str();
  cmd->add_option("--device", *device,
                  "Cycles device: CPU, or a GPU through CUDA, OPTIX or HIP (needs a Blender built with it; Debian's is "
                  "CPU-only); recorded in meta.json")
      ->check(CLI::IsMember({"CPU", "CUDA", "OPTIX", "HIP"}))->capture_default_str();
  cmd->add_option("--blender", o->blender, "Blender executable (default: $PAW4D_BLENDER, the build's, then 'blender')")
      ->default_str("auto");
  cmd->add_option("--blender-scripts", *scripts, "Folder with render_job.py (default: $PAW4D_BLENDER_SCRIPTS or the source tree's)")
      ->default_str("auto");
  cmd->add_option("--max-jobs", o->max_jobs, "Stop after rendering this many jobs (0: no limit)")->capture_default_str();
  cmd->add_flag("--finalize", o->finalize_only, "Render nothing; write manifest.json if every job is finished, else exit 1 listing the unfinished jobs");
  cmd->add_flag("--keep-work", o->keep_work, "Keep DATASET/.work/<seq>/ (Blender inputs and log) after success");
  cmd->add_flag("--transforms-json", o->transforms_json, "Also write a nerfstudio-style transforms.json per sequence");
  cmd->add_option("--timing-json", *timing, "Write per-job timings (seconds) to this file (not part of the dataset)")
      ->default_str("none");
  cmd->callback([o, plan, out, shard, scripts, timing, source, device]() {
    o->device = ParseRenderDevice(*device);
    o->plan = *plan;
    o->source_dir = *source;
    o->out = *out;
    auto [i, n] = ParseShard(*shard);
    o->shard_index = i;
    o->shard_count = n;
    o->scripts_dir = *scripts;
    o->timing_json = *timing;
    RenderDataset(*o);
  });
}

}  // namespace paw4d::gen
