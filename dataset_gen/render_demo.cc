#include "dataset_gen/render_demo.h"

#include <chrono>

#include "core/errors.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/option_checks.h"
#include "dataset_gen/animals.h"
#include "dataset_gen/plan.h"
#include "dataset_gen/render.h"
#include "dataset_gen/stats.h"

namespace paw4d::gen {

void DemoOptions::Check() const {
  if (out.empty()) throw UsageError("", "--out is required", "paw4d-gen demo --out DIR");
  if (frames < 2) throw UsageError("", "--frames must be >= 2", "");
  if (!(fps > 0)) throw UsageError("", "--fps must be positive", "");
  if (frames / fps < 1.0)
    throw UsageError("", "--frames / --fps must be at least 1 s (sequences shorter than 1 s are filtered out)", "");
  if (width < 16 || height < 16 || samples < 1 || workers < 1) throw UsageError("", "bad size, samples or workers", "");
  if (species.empty()) throw UsageError("", "--species is empty", "e.g. --species dog,fox,puma,bear");
  if (actions.empty()) throw UsageError("", "--actions is empty", "e.g. --actions walk");
  if (camera_modes.empty()) throw UsageError("", "--camera-modes is empty", "e.g. --camera-modes follow,fixed,orbit");
  // The stages the demo fills: the procedural animals' motion (--frames, --fps) and meshes (--vertices).
  RethrowAsUsage([&] { AnimationOptions{frames, fps, 0}.Check(); });
  RethrowAsUsage([&] { AnimalBuildOptions{vertices}.Check(); });
}

DemoResult RunDemo(const DemoOptions& o) {
  o.Check();
  using Clock = std::chrono::steady_clock;
  auto t0 = Clock::now();
  fs::create_directories(o.out);
  DemoResult result;

  LogInfo("demo: 1/5 procedural animals -> {}", (o.out / "animals").string());
  AnimalsOptions animals;
  animals.out = o.out / "animals";
  animals.seed = SeedFromKey(o.seed + "/animals");
  animals.species = o.species;
  animals.actions = o.actions;
  animals.identities = 1;
  animals.num_frames = o.frames;
  animals.fps = o.fps;
  animals.target_vertices = o.vertices;
  GenerateAnimals(animals);

  LogInfo("demo: 2/5 plan -> {}", (o.out / "plan.json").string());
  PlanOptions po;
  po.source_dir = animals.out;
  po.species.clear();
  for (const Species s : o.species) po.species.push_back(SpeciesName(s));
  po.camera_modes = o.camera_modes;
  po.modes_per_source = o.modes_per_source;
  po.seed = o.seed;
  po.fps = o.fps;
  po.width = o.width;
  po.height = o.height;
  po.samples = o.samples;
  po.num_ablation = o.num_ablation;
  Plan plan = MakePlan(po);
  if (plan.jobs.empty()) throw ValueError((o.out / "plan.json").string(), "the demo plan has no jobs", "see the exclusions in plan.json");
  WritePlan(o.out / "plan.json", plan);

  LogInfo("demo: 3/5 render {} jobs at {}x{}, {} spp -> {}", plan.jobs.size(), o.width, o.height, o.samples,
          (o.out / "dataset").string());
  RenderOptions ro;
  ro.plan = o.out / "plan.json";
  ro.out = o.out / "dataset";
  ro.workers = o.workers;
  ro.timing_json = o.out / "render_timing.json";  // per-job timings, outside the dataset
  auto tr = Clock::now();
  RenderSummary rs = RenderDataset(ro);
  result.render_seconds = std::chrono::duration<double>(Clock::now() - tr).count();
  result.sequences = static_cast<int>(plan.jobs.size());
  for (const auto& j : plan.jobs) result.frames += j.num_frames;

  LogInfo("demo: 4/5 validate");
  ValidateOptions vo;
  vo.dataset = ro.out;
  result.validation = ValidateDataset(vo);
  WriteJson(o.out / "validate.json", result.validation.ToJson());
  fmt::print("{}", result.validation.Text());

  LogInfo("demo: 5/5 stats -> {}, {}", (o.out / "stats.md").string(), (o.out / "stats.tex").string());
  DatasetStats stats = ComputeStats(ro.out);
  std::string md = StatsMarkdown(stats);
  WriteFileAtomic(o.out / "stats.md", md);
  WriteFileAtomic(o.out / "stats.tex", StatsLatex(stats));
  fmt::print("\n{}\n", md);
  result.total_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  LogInfo("demo: {} sequences, {} frames; render {:.1f} s ({} jobs rendered now, {} skipped), total {:.1f} s",
          result.sequences, result.frames, result.render_seconds, rs.rendered, rs.skipped, result.total_seconds);
  if (!result.validation.ok())
    throw ValueError((o.out / "validate.json").string(),
                     fmt::format("validation failed: {} bad frames, {} problems", result.validation.bad_frames.size(),
                                 result.validation.problems.size()),
                     "see the report");
  return result;
}

}  // namespace paw4d::gen
