#include "eval/evaluate.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <set>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/errors.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/version.h"
#include "eval/image_metrics.h"
#include "eval/loading.h"
#include "eval/scoring.h"
#include "eval/voxel_export.h"
#include "geometry/icp.h"

namespace paw4d::eval {

FrameAlign ParseFrameAlign(const std::string& text) {
  if (text == "auto") return FrameAlign::kAuto;
  if (text == "none") return FrameAlign::kNone;
  if (text == "icp") return FrameAlign::kIcp;
  if (text == "se3") return FrameAlign::kSe3;
  if (text == "sim3") return FrameAlign::kSim3;
  throw UsageError("", fmt::format("--align {} is not one of auto, none, icp, se3, sim3", text), "see --help");
}

const char* FrameAlignName(FrameAlign align) {
  switch (align) {
    case FrameAlign::kAuto: return "auto";
    case FrameAlign::kNone: return "none";
    case FrameAlign::kIcp: return "icp";
    case FrameAlign::kSe3: return "se3";
    case FrameAlign::kSim3: return "sim3";
  }
  return "?";
}

void EvalOptions::Check() const {
  if (pred_dir.empty()) throw UsageError("", "--pred is required", "paw4d-eval --pred DIR [--gt DATASET] [--out results.json]");
  if (samples < 100 || samples > 10000000)
    throw UsageError("", fmt::format("--samples {} is outside [100, 10000000]", samples), "the protocol uses 10000");
  if (!(voxel_rel > 0 && voxel_rel <= 0.5))
    throw UsageError("", fmt::format("--voxel-rel {} is outside (0, 0.5]", voxel_rel), "the protocol uses 1/128");
  if (voxel_size < 0 || !std::isfinite(voxel_size))
    throw UsageError("", fmt::format("--voxel-size {} must be positive (metres) or 0 for relative", voxel_size), "");
  if (threads < 0) throw UsageError("", "--threads must be >= 0", "0 uses every core");
  if (align_frames < 1 || align_frames > 100000)
    throw UsageError("", fmt::format("--align-frames {} is outside [1, 100000]", align_frames), "the protocol uses 10");
  if (!voxels_out.empty() && fs::exists(voxels_out) && !fs::is_directory(voxels_out))
    throw UsageError(voxels_out.string(), "--voxels-out names a file, not a directory", "give a directory (created if missing)");
}

const std::vector<double>& FscoreThresholds() {
  static const std::vector<double> t = {0.01, 0.02, 0.05};
  return t;
}

namespace {

Json Number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

struct SequenceResult {
  const SequenceContext* ctx;
  std::vector<FrameScore> frames;
  std::vector<double> values;  // NumMetrics()
  std::vector<int> counts;     // frames entering each frame-level value
  // World trajectory used for the trajectory metrics (GT, and prediction after the trajectory
  // alignment), for plots in paw4d-board; empty when no trajectory was formed.
  MatX3d trajectory_gt, trajectory_pred_aligned;
  std::vector<std::string> motion_notes;
};

FrameAlign ResolveAlign(const EvalOptions& o, const PredictionManifest& pm) {
  if (o.align == FrameAlign::kAuto)
    return pm.mesh_frame == "world" && !pm.scale_free ? FrameAlign::kNone : FrameAlign::kIcp;
  if ((o.align == FrameAlign::kSe3 || o.align == FrameAlign::kSim3) && pm.vertex_correspondence != "gt")
    throw UsageError((pm.root / "manifest.json").string(),
                     fmt::format("--align {} needs vertex correspondence, the manifest says vertex_correspondence = {}",
                                 FrameAlignName(o.align), pm.vertex_correspondence),
                     "use --align icp (no correspondences needed) or none");
  return o.align;
}

std::vector<DatasetSequence> ChooseSequences(const EvalOptions& o, const DatasetManifest& dm) {
  for (const auto& name : o.sequences)
    if (std::none_of(dm.sequences.begin(), dm.sequences.end(), [&](const auto& s) { return s.name == name; }))
      throw UsageError((dm.root / "manifest.json").string(), fmt::format("--sequence {} is not in the dataset", name), "");
  std::vector<DatasetSequence> chosen;
  for (const auto& s : dm.InSplit(o.split))
    if (o.sequences.empty() || std::find(o.sequences.begin(), o.sequences.end(), s.name) != o.sequences.end())
      chosen.push_back(s);
  if (chosen.empty())
    throw ValueError((dm.root / "manifest.json").string(), fmt::format("no sequence in split '{}'", SplitName(o.split)),
                     "use --split all or another split");
  return chosen;
}

void RequireCoverage(const EvalOptions& o, const std::vector<std::unique_ptr<SequenceContext>>& contexts) {
  int total_missing = 0;
  std::string first_missing;
  for (const auto& c : contexts) {
    if (!c->missing.empty() && first_missing.empty())
      first_missing = (o.pred_dir / c->seq.name / "mesh" / FrameFileName(c->missing.front(), ".ply")).string();
    total_missing += static_cast<int>(c->missing.size());
  }
  if (total_missing > 0 && !o.allow_missing)
    throw IoError(first_missing,
                  fmt::format("{} of the split's frames have no predicted mesh (first missing shown)", total_missing),
                  "predict every frame, or pass --allow-missing to score what exists and report coverage");
}

// Frame-level means, then the sequence-level motion metrics.
void Aggregate(SequenceResult* s, const MotionScoring& motion_options) {
  const int n_metrics = NumMetrics();
  s->values.assign(n_metrics, kNaN);
  s->counts.assign(n_metrics, 0);
  for (int m = 0; m < n_metrics; ++m) {
    if (!Metrics()[m].frame_level) continue;
    double sum = 0;
    int n = 0;
    for (const auto& f : s->frames)
      if (std::isfinite(f.values[m])) sum += f.values[m], ++n;
    s->counts[m] = n;
    if (n > 0) s->values[m] = sum / n;
  }
  const SequenceContext& ctx = *s->ctx;
  if (!ctx.world_placement) return;
  const MotionScore ms = ScoreMotion(ctx.motion, ctx.world, ctx.seq.fps, motion_options);
  for (auto [m, v] : ms.values) s->values[m] = v;
  for (auto [m, n] : ms.counts) s->counts[m] = n;
  s->trajectory_gt = ms.trajectory_gt;
  s->trajectory_pred_aligned = ms.trajectory_pred_aligned;
  s->motion_notes = ms.notes;
}

// --voxels-out: the occupancy IoU3D counted, on the prediction as it was scored (after the
// frame alignment) and on the frame's voxel size.
void ExportFrameVoxels(const fs::path& dir, const std::string& sequence, const FrameInputs& in, const FrameScore& score) {
  WriteFrameVoxels(dir, sequence, in.frame, score.frame_alignment.Apply(in.pred_in_gt_world), in.pred_mesh.faces,
                   in.gt_mesh.vertices, in.gt_mesh.faces, score.voxel_size);
}

// Scores every context; frames in parallel, results stored by index and reduced in a fixed order.
std::vector<SequenceResult> ScoreAll(const EvalOptions& o, std::vector<std::unique_ptr<SequenceContext>>& contexts) {
  std::vector<SequenceResult> results(contexts.size());
  size_t total_frames = 0;
  for (const auto& c : contexts) total_frames += c->frames.size();
  Progress progress("eval", total_frames, "frame");
  FrameScoring scoring;
  scoring.samples = o.samples;
  scoring.voxel_rel = o.voxel_rel;
  scoring.voxel_size = o.voxel_size;
  MotionScoring motion_options;
  motion_options.traj_align = o.traj_align;
  tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    for (size_t i = 0; i < contexts.size(); ++i) {
      SequenceContext& ctx = *contexts[i];
      results[i].ctx = &ctx;
      if (ctx.frames.empty()) continue;
      LoadMotionAndAlignWorld(&ctx);
      if (ctx.pred->appearance == "none") BakeColors(&ctx);
      scoring.align = ctx.align;
      results[i].frames.resize(ctx.frames.size());
      std::vector<std::exception_ptr> errors(ctx.frames.size());
      tbb::parallel_for(size_t{0}, ctx.frames.size(), [&](size_t k) {
        try {
          const FrameInputs in = LoadFrame(ctx, ctx.frames[k], &ctx.motion[k]);
          results[i].frames[k] = ScoreFrame(in, scoring);
          if (!o.voxels_out.empty()) ExportFrameVoxels(o.voxels_out, ctx.seq.name, in, results[i].frames[k]);
        } catch (...) {
          errors[k] = std::current_exception();
        }
        progress.Advance();
      });
      for (const auto& e : errors)
        if (e) std::rethrow_exception(e);
      Aggregate(&results[i], motion_options);
    }
  });
  progress.Finish();
  return results;
}

Json MeansOver(const std::vector<const SequenceResult*>& seqs, bool frame_weighted) {
  Json out = Json::object();
  for (int m = 0; m < NumMetrics(); ++m) {
    double sum = 0, weight = 0;
    for (const SequenceResult* s : seqs) {
      if (!std::isfinite(s->values[m])) continue;
      const double w = frame_weighted ? s->counts[m] : 1.0;
      sum += w * s->values[m];
      weight += w;
    }
    out[Metrics()[m].name] = weight > 0 ? Number(sum / weight) : Json(nullptr);
  }
  return out;
}

Json GroupSummary(const std::vector<const SequenceResult*>& seqs) {
  Json g = Json::object();
  int frames = 0;
  for (auto* s : seqs) frames += static_cast<int>(s->frames.size());
  g["sequences"] = seqs.size();
  g["frames"] = frames;
  g["sequence_mean"] = MeansOver(seqs, false);
  g["frame_mean"] = MeansOver(seqs, true);
  return g;
}

std::string FormatCsvNumber(double v) { return std::isfinite(v) ? fmt::format("{:.17g}", v) : std::string(); }

Json OptionsJson(const EvalOptions& o, FrameAlign align, const DatasetChoice& dataset) {
  Json options = Json::object();
  options["split"] = SplitName(o.split);
  options["sequences"] = o.sequences;
  options["align"] = FrameAlignName(align);
  options["align_requested"] = FrameAlignName(o.align);
  options["world_align"] = WorldAlignName(o.world_align);
  options["world_align_frames"] = o.align_frames;
  options["world_align_conditioning"] = {{"min_spread_m", kMinSpreadM}, {"min_planarity", kMinPlanarity}};
  options["traj_align"] = AlignModeName(o.traj_align);
  options["samples"] = o.samples;
  options["seed"] = o.seed;
  options["voxel_rel"] = o.voxel_rel;
  options["voxel_size"] = o.voxel_size > 0 ? Json(o.voxel_size) : Json(nullptr);
  options["fscore_thresholds_m"] = FscoreThresholds();
  options["allow_missing"] = o.allow_missing;
  options["perceptual_proxy"] = "gmsd";
  options["uncovered_fill_bgr"] = {kUncoveredFill[0], kUncoveredFill[1], kUncoveredFill[2]};
  const MotionScoring motion;
  options["world_motion"] = {{"segment_frames", motion.segment_length},
                             {"w_mpjpe_align_frames", motion.first_align_frames},
                             {"paw_planted_height_m", motion.planted_height_m},
                             {"paw_planted_speed_mps", motion.planted_speed_mps}};
  options["icp"] = {{"starts", 24}, {"coarse_points", geometry::IcpOptions{}.coarse_points},
                    {"coarse_iterations", geometry::IcpOptions{}.coarse_iterations}, {"fine_iterations", geometry::IcpOptions{}.fine_iterations}};
  options["winding_number"] = {{"beta_coarse", 2.0}, {"beta_precise", 10.0}, {"refine_band", 0.15}, {"inside", "|w| >= 0.5"},
                              {"closed_oriented_meshes", "exact ray crossings"}};
  options["psnr_cap_db"] = kPsnrCap;
  options["pa_mpvpe_transform"] = "fitted on vertices (own Procrustes per frame)";
  options["dataset_source"] = dataset.source;
  return options;
}

Json WorldAlignmentJson(const WorldAlignment& w) {
  Json rotation = Json::array();
  for (int r = 0; r < 3; ++r)
    rotation.push_back({w.transform.rotation(r, 0), w.transform.rotation(r, 1), w.transform.rotation(r, 2)});
  return {{"requested", w.requested},
          {"used", w.used},
          {"reason", w.reason},
          {"scale", w.transform.scale},
          {"rotation", rotation},
          {"translation", {w.transform.translation.x(), w.transform.translation.y(), w.transform.translation.z()}},
          {"residual_m", Number(w.residual_m)},
          {"conditioning", Number(w.conditioning)},
          {"points", w.points}};
}

Json SequenceJson(const SequenceResult& r, const PredictionManifest& pm) {
  const SequenceContext& c = *r.ctx;
  Json s = Json::object();
  s["name"] = c.seq.name;
  s["species"] = c.seq.species;
  s["camera_mode"] = c.seq.camera_mode;
  s["split"] = c.seq.split;
  s["num_frames"] = c.seq.num_frames;
  s["coverage"] = {{"frames_expected", c.seq.num_frames},
                   {"frames_scored", r.frames.size()},
                   {"fraction", static_cast<double>(r.frames.size()) / c.seq.num_frames},
                   {"missing", c.missing}};
  s["appearance_source"] = pm.appearance == "none" ? "baked_first_frame" : pm.appearance;
  s["trajectory_source"] = c.trajectory_source.empty() ? Json(nullptr) : Json(c.trajectory_source);
  s["render_cameras"] = c.pred_cameras ? "prediction" : (pm.mesh_frame == "camera" ? "gt_intrinsics" : "gt");
  s["alignment"] = {{"frame", FrameAlignName(c.align)}, {"world", WorldAlignmentJson(c.world)}};
  double wt = 0, gwt = 0, amb = 0, ev = 0, vs = 0, icp = 0, pray = 0, gray = 0;
  int icp_n = 0;
  std::vector<PredictionMeshCheck> mesh_checks;
  std::set<std::string> notes = c.notes;
  for (const auto& n : r.motion_notes) notes.insert(n);
  if (c.world.used != "none" || (c.world_placement && !c.in_gt_world))
    notes.insert("world alignment: " + c.world.used + " (" + c.world.reason + ")");
  for (const auto& f : r.frames) {
    wt += f.pred_watertight, gwt += f.gt_watertight, amb += f.winding_ambiguous, ev += f.winding_evaluated, vs += f.voxel_size;
    pray += f.pred_ray_crossing, gray += f.gt_ray_crossing;
    if (std::isfinite(f.icp_residual)) icp += f.icp_residual, ++icp_n;
    mesh_checks.push_back(f.pred_mesh_check);
    for (const auto& n : f.notes) notes.insert(n);
  }
  const double nf = static_cast<double>(r.frames.size());
  s["diagnostics"] = {{"pred_watertight_fraction", nf > 0 ? Number(wt / nf) : Json(nullptr)},
                      {"gt_watertight_fraction", nf > 0 ? Number(gwt / nf) : Json(nullptr)},
                      {"pred_winding_ambiguous_fraction", ev > 0 ? Number(amb / ev) : Json(nullptr)},
                      {"pred_ray_crossing_fraction", nf > 0 ? Number(pray / nf) : Json(nullptr)},
                      {"gt_ray_crossing_fraction", nf > 0 ? Number(gray / nf) : Json(nullptr)},
                      {"voxel_size_m_mean", nf > 0 ? Number(vs / nf) : Json(nullptr)},
                      {"icp_mean_residual_m", icp_n > 0 ? Number(icp / icp_n) : Json(nullptr)}};
  AddPredictionMeshDiagnostics(mesh_checks, &s["diagnostics"]);
  Json mv = Json::object();
  for (int m = 0; m < NumMetrics(); ++m) mv[Metrics()[m].name] = r.values.empty() ? Json(nullptr) : Number(r.values[m]);
  s["metrics"] = mv;
  s["notes"] = std::vector<std::string>(notes.begin(), notes.end());
  if (r.trajectory_gt.rows() > 0) {
    // Positions in metres, GT world frame; "pred" is after the world and trajectory alignments.
    auto rows = [](const MatX3d& m) {
      Json a = Json::array();
      for (Eigen::Index i = 0; i < m.rows(); ++i) a.push_back({Number(m(i, 0)), Number(m(i, 1)), Number(m(i, 2))});
      return a;
    };
    s["trajectory"] = {{"gt", rows(r.trajectory_gt)}, {"pred", rows(r.trajectory_pred_aligned)}};
  }
  return s;
}

Json SummaryJson(const std::vector<SequenceResult>& results, const std::vector<const SequenceResult*>& all) {
  Json summary = Json::object();
  summary["sequence_mean"] = MeansOver(all, false);
  summary["frame_mean"] = MeansOver(all, true);
  Json count = Json::object();
  for (int m = 0; m < NumMetrics(); ++m) {
    int ns = 0, nfr = 0;
    for (auto* s : all)
      if (std::isfinite(s->values[m])) ++ns, nfr += s->counts[m];
    count[Metrics()[m].name] = {{"sequences", ns}, {"frames", nfr}};
  }
  summary["count"] = count;
  int frames_expected = 0, frames_scored = 0;
  for (const auto& r : results) frames_expected += r.ctx->seq.num_frames, frames_scored += static_cast<int>(r.frames.size());
  summary["coverage"] = {{"frames_expected", frames_expected},
                         {"frames_scored", frames_scored},
                         {"fraction", frames_expected > 0 ? static_cast<double>(frames_scored) / frames_expected : 0.0},
                         {"sequences_expected", results.size()},
                         {"sequences_scored", all.size()}};
  // Which alignments the rows of a leaderboard got (docs/formats/results.md, "alignment").
  std::map<std::string, int> frame_align, world_align;
  for (auto* s : all) ++frame_align[FrameAlignName(s->ctx->align)], ++world_align[s->ctx->world.used];
  summary["alignment"] = {{"frame", frame_align}, {"world", world_align}};
  std::map<std::string, std::vector<const SequenceResult*>> by_species, by_mode;
  for (auto* s : all) by_species[s->ctx->seq.species].push_back(s), by_mode[s->ctx->seq.camera_mode].push_back(s);
  Json species = Json::object(), modes = Json::object();
  for (const auto& [k, v] : by_species) species[k] = GroupSummary(v);
  for (const auto& [k, v] : by_mode) modes[k] = GroupSummary(v);
  summary["per_species"] = species;
  summary["per_camera_mode"] = modes;
  return summary;
}

Json WorstJson(const std::vector<const SequenceResult*>& all) {
  Json worst = Json::array();
  for (int m = 0; m < NumMetrics(); ++m) {
    if (!Metrics()[m].column) continue;
    std::vector<std::pair<double, std::string>> v;
    const bool higher = std::string(Metrics()[m].direction) == "higher";
    for (auto* s : all)
      if (std::isfinite(s->values[m])) v.emplace_back(higher ? s->values[m] : -s->values[m], s->ctx->seq.name);
    if (v.empty()) continue;
    std::sort(v.begin(), v.end());
    Json list = Json::array();
    for (size_t i = 0; i < std::min<size_t>(5, v.size()); ++i)
      list.push_back({{"name", v[i].second}, {"value", higher ? v[i].first : -v[i].first}});
    worst.push_back({{"metric", Metrics()[m].name}, {"sequences", list}});
  }
  return worst;
}

std::string PerFrameCsv(const std::vector<SequenceResult>& results) {
  std::string text = "sequence,frame";
  for (const auto& m : Metrics())
    if (m.frame_level) text += std::string(",") + m.name;
  text += ",voxel_size_m,pred_watertight\n";
  for (const auto& r : results)
    for (const auto& f : r.frames) {
      text += r.ctx->seq.name + "," + std::to_string(f.frame);
      for (int m = 0; m < NumMetrics(); ++m)
        if (Metrics()[m].frame_level) text += "," + FormatCsvNumber(f.values[m]);
      text += "," + FormatCsvNumber(f.voxel_size) + "," + std::to_string(f.pred_watertight) + "\n";
    }
  return text;
}

Json PredictionJson(const EvalOptions& o, const PredictionManifest& pm) {
  auto optional = [](const std::optional<bool>& b) { return b ? Json(*b) : Json(nullptr); };
  return {{"path", fs::absolute(o.pred_dir).lexically_normal().string()},
          {"manifest_sha256", pm.sha256},
          {"format_version", pm.format_version},
          {"mesh_frame", pm.mesh_frame},
          {"uses_gt_cameras", pm.uses_gt_cameras},
          {"uses_gt_masks", optional(pm.uses_gt_masks)},
          {"uses_gt_depth", optional(pm.uses_gt_depth)},
          {"places_in_world", optional(pm.places_in_world)},
          {"appearance", pm.appearance},
          {"scale_free", pm.scale_free},
          {"vertex_correspondence", pm.vertex_correspondence}};
}

}  // namespace

Json Evaluate(const EvalOptions& o, std::string* csv) {
  o.Check();
  const PredictionManifest pm = formats::ReadPredictionManifest(o.pred_dir);
  const DatasetChoice dataset = ResolveDataset(o.gt_dir, pm);
  const DatasetManifest dm = formats::ReadDatasetManifest(dataset.path);
  const FrameAlign align = ResolveAlign(o, pm);

  std::vector<std::unique_ptr<SequenceContext>> contexts;
  for (const auto& s : ChooseSequences(o, dm))
    contexts.push_back(std::make_unique<SequenceContext>(PrepareSequence(o, pm, dm, s, align)));
  RequireCoverage(o, contexts);
  const std::vector<SequenceResult> results = ScoreAll(o, contexts);

  Json out = MakeManifest(kResultsFormat, kResultsFormatVersion, "paw4d-eval", OptionsJson(o, align, dataset));
  Json results_json = Json::object();
  results_json["format"] = out["format"];
  results_json["format_version"] = out["format_version"];
  results_json["protocol_version"] = kProtocolVersion;
  results_json["tool"] = out["tool"];
  results_json["method"] = pm.method;
  results_json["method_version"] = pm.method_version;
  results_json["dataset"] = {{"path", fs::absolute(dataset.path).lexically_normal().string()},
                             {"manifest_sha256", dm.sha256},
                             {"format_version", dm.format_version},
                             {"source", dataset.source},
                             {"matches_prediction", pm.dataset_sha256.empty() ? Json(nullptr) : Json(dm.sha256 == pm.dataset_sha256)},
                             {"note", dataset.note.empty() ? Json(nullptr) : Json(dataset.note)}};
  results_json["prediction"] = PredictionJson(o, pm);
  results_json["options"] = out["options"];
  Json metrics = Json::array();
  for (const auto& m : Metrics())
    metrics.push_back({{"name", m.name}, {"direction", m.direction}, {"unit", m.unit}, {"group", m.group},
                       {"column", m.column ? Json(m.column) : Json(nullptr)}, {"level", m.frame_level ? "frame" : "sequence"}});
  results_json["metrics"] = metrics;

  Json sequences = Json::array();
  std::vector<const SequenceResult*> all;
  for (const auto& r : results) {
    sequences.push_back(SequenceJson(r, pm));
    if (!r.frames.empty()) all.push_back(&r);
  }
  results_json["sequences"] = sequences;
  results_json["summary"] = SummaryJson(results, all);
  results_json["worst_sequences"] = WorstJson(all);
  if (csv) *csv = PerFrameCsv(results);
  return results_json;
}

}  // namespace paw4d::eval
