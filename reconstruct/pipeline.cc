// The `paw4d-recon run` pipeline (see pipeline.h).
#include "reconstruct/pipeline.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "core/format_versions.h"
#include "core/image.h"
#include "core/log.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/option_checks.h"
#include "core/progress.h"
#include "core/staged_dir.h"
#include "formats/dataset.h"
#include "formats/dataset_layout.h"
#include "formats/prediction.h"
#include "reconstruct/fused_shape.h"
#include "reconstruct/initialisation.h"
#include "reconstruct/prior_world.h"
#include "reconstruct/shape_stage.h"
#include "reconstruct/soft_raster.h"

namespace paw4d::recon {
namespace {

// The motion stage, in one or two passes. Two when, between them, the first pass's motion is
// needed: (a) RSC features baked from the reference frame (the depth path) are re-baked at the
// first pass's pose of that frame (the shape stage's placement is only as good as one partial
// depth view; mis-assigned features pull the wrong vertices), the first pass runs without L_RSC;
// (b) the multi-frame reference shape (fused_shape.h) fuses the depth of several frames with the
// first pass's motion and replaces the single-frame shape. The second pass starts from the
// first's result: no rigid stage, σ at its final value, learning rates × 0.3, temporal terms on
// from the start, its pose prior target the first pass's result. config.iterations is the TOTAL
// number of epochs of both passes (SplitEpochs).
struct BetweenPasses {
  bool rebake_rsc = false;
  bool fuse_shape = false;
  ShapeFusionOptions fusion;
};

SequenceFitResult FitMotion(SequenceFitInput fit, const FitConfig& config, const ReferenceStageResult& ref,
                            int rsc_vertices, int refine_iterations, const BetweenPasses& plan, const std::string& name,
                            SequenceReconstruction* rec) {
  auto log_row = [](const std::string& row) { LogInfo("{}", row); };
  auto header = [](const FitConfig& c) { LogInfo("{}", FormatLogHeader(LogTermNames(c))); };
  const EpochSplit epochs = SplitEpochs(config.iterations, refine_iterations);
  if (!(plan.rebake_rsc || plan.fuse_shape) || epochs.second <= 0) {  // iterations 0: write the init
    header(config);
    return FitSequence(fit, config, log_row);
  }
  FitConfig first = config;
  first.iterations = epochs.first;
  if (plan.rebake_rsc) first.weights["rsc"] = 0;
  LogInfo("{}: pass 1 of 2{}{}", name, plan.rebake_rsc ? ", without RSC (its pose of the reference frame re-bakes the RSC features)" : "",
          plan.fuse_shape ? ", its motion fuses the depth of several frames into the reference shape" : "");
  header(first);
  const SequenceFitResult r1 = FitSequence(fit, first, log_row);
  if (r1.diverged) return r1;
  fit.init = r1.params;
  fit.betas = r1.betas;
  fit.offsets = r1.offsets;  // the fitted ones with fit_offsets (else the input's)
  if (plan.fuse_shape) {
    const FusedShape fused = FuseReferenceShape(fit, r1.params, ref.frame, plan.fusion);
    fit.betas = fused.shape.betas;
    fit.offsets = fused.shape.offsets;
    fit.init[ref.frame].pose = fused.shape.params.pose;
    fit.init[ref.frame].translation = fused.shape.params.translation;
    rec->offsets = fused.shape.offsets;
    rec->fused_shape = fused.report;
  }
  if (plan.rebake_rsc) fit.rsc = RebakeRscOnFrame(*fit.rsc, fit, ref.frame, fit.init[ref.frame], rsc_vertices);
  FitConfig second = config;
  second.iterations = epochs.second;
  second.rigid_iterations = 0;
  second.sigma_start_px2 = second.sigma_end_px2;
  second.sigma_iterations = 0;
  second.temporal_ramp_iterations = 0;
  second.lr_translation *= 0.3, second.lr_rotation *= 0.3, second.lr_pose *= 0.3, second.lr_betas *= 0.3;
  second.lr_offsets *= 0.3;
  second.offsets_start_iteration = std::max(0, config.offsets_start_iteration - epochs.first);
  LogInfo("{}: pass 2 of 2{}{}, {} epochs", name,
          fit.rsc && second.Weight("rsc") > 0 ? fmt::format(", with RSC ({} baked vertices)", fit.rsc->vertices.size()) : "",
          plan.fuse_shape ? ", with the fused reference shape" : "", epochs.second);
  header(second);
  SequenceFitResult r = FitSequence(fit, second, log_row);
  // One log for both passes: the second pass's rows continue the first's epoch numbers.
  std::vector<IterationLog> rows = r1.log;
  for (IterationLog row : r.log) row.iteration += r1.iterations, rows.push_back(row);
  r.log = std::move(rows);
  r.final.iteration += r1.iterations;
  r.initial = r1.initial;
  r.iterations += r1.iterations;
  r.seconds += r1.seconds;
  r.times.lbs_forward += r1.times.lbs_forward, r.times.render_forward += r1.times.render_forward;
  r.times.losses += r1.times.losses, r.times.render_backward += r1.times.render_backward;
  r.times.lbs_backward += r1.times.lbs_backward;
  return r;
}

// --both-ends: fits again from the initial placement turned end to end (TurnedEndToEnd) and keeps
// whichever fit ends at the lower total loss (same terms and weights, so the totals compare). Why:
// the mask/depth placement starts some animals head-to-tail, and the fit cannot turn a body
// through 180° (docs/reconstruction.md "Both ends"). A diverged fit never wins.
// `fit` is the first fit's input: its offsets are the shape's before any fused-shape pass replaced them.
void FitFromTheOtherEnd(SequenceFitInput fit, const FitConfig& config, const ReferenceStageOptions& ref_options,
                        const RunOptions& o, const BetweenPasses& plan, SequenceReconstruction* rec) {
  SequenceReconstruction turned;
  turned.offsets = fit.offsets;
  fit.init = TurnedEndToEnd(*fit.model, fit.betas, fit.scale, fit.init);
  LogInfo("{}: --both-ends: the fit from the initial placement ended at loss {:.6g}; fitting from its end-to-end turn",
          rec->in.name, rec->fit.final.total);
  turned.fit = FitMotion(fit, config, rec->ref, ref_options.rsc_vertices, o.rsc_refine_iterations, plan, rec->in.name, &turned);
  turned.offsets = turned.fit.offsets;
  const TravelDirection travel_initial = TravelAlongHeading(rec->fit.params);
  const TravelDirection travel_turned = TravelAlongHeading(turned.fit.params);
  Vec3d half;
  ModelCentre(*fit.model, fit.betas, fit.scale, &half, nullptr);
  const double body_length = 2 * half.x();  // the rest model's extent along its forward axis
  const EndChoice choice = ChooseEnd(rec->fit.final.total, rec->fit.diverged, travel_initial, turned.fit.final.total,
                                     turned.fit.diverged, travel_turned, body_length, !o.ends_by_loss);
  const bool keep_turned = choice.keep_turned;
  rec->both_ends = {{"loss_initial", rec->fit.final.total}, {"loss_turned", turned.fit.final.total},
                    {"diverged_initial", rec->fit.diverged}, {"diverged_turned", turned.fit.diverged},
                    {"travel_initial", {{"path_length", travel_initial.path_length}, {"agreement", travel_initial.agreement}}},
                    {"travel_turned", {{"path_length", travel_turned.path_length}, {"agreement", travel_turned.agreement}}},
                    {"body_length", body_length},
                    {"initial_seconds", rec->fit.seconds}, {"turned_seconds", turned.fit.seconds},
                    {"kept", keep_turned ? "turned" : "initial"}, {"decided_by", choice.decided_by}};
  LogInfo("{}: --both-ends: turned start ended at loss {:.6g}; kept the {} start (by {}; heading agreement with the "
          "travel {:+.2f} initial, {:+.2f} turned, path {:.2f} body lengths)",
          rec->in.name, turned.fit.final.total, keep_turned ? "turned" : "initial", choice.decided_by,
          travel_initial.agreement, travel_turned.agreement, travel_initial.path_length / body_length);
  if (!keep_turned) return;
  rec->fit = std::move(turned.fit);
  rec->offsets = std::move(turned.offsets);
  rec->fused_shape = std::move(turned.fused_shape);
}

// The terms that are on (the shape terms only with the parameters they regularise).
std::string WeightsSummary(const FitConfig& c) {
  std::string s;
  const std::vector<std::string> on = LogTermNames(c);
  for (const auto& t : BuiltinTerms())
    if (std::find(on.begin(), on.end(), t.name) != on.end())
      s += fmt::format("{}{}={:g}", s.empty() ? "" : " ", t.name, c.Weight(t.name));
  if (c.fit_offsets) s += fmt::format(" (offsets fitted from epoch {}, lr {:g})", c.offsets_start_iteration, c.lr_offsets);
  return s;
}

// Where the reference stage's shape came from (the depth of a frame or an imported mesh).
std::string ReferenceShapeSource(const ReferenceStageResult& ref) {
  const Json& reference = ref.report.contains("shape") ? ref.report["shape"].value("reference", Json::object()) : Json();
  if (reference.is_object() && reference.value("kind", std::string()) == "reference_mesh")
    return fmt::format("shape stage on the reference mesh {}", reference.value("file", std::string()));
  return fmt::format("shape stage on reference frame {}", ref.frame);
}

// Whether the reference stage's shape came from a frame's depth (not from a reference mesh).
bool RefinedFromDepth(const ReferenceStageResult& ref) {
  const Json& reference = ref.report.contains("shape") ? ref.report["shape"].value("reference", Json::object()) : Json();
  return reference.is_object() && reference.value("kind", std::string()) == "depth";
}

// What described the frames for L_RSC ("off" when RSC is not used).
Json RscSource(const ReferenceStageResult& ref) {
  if (!ref.rsc) return Json{{"source", "off"}};
  const Json& features = ref.report.contains("rsc") ? ref.report["rsc"].value("features", Json::object()) : Json();
  const std::string name = features.is_object() ? features.value("source", std::string("built-in descriptor"))
                                                : std::string("built-in descriptor");
  const bool imported = name != "built-in descriptor";
  return Json{{"source", imported ? "imported features" : "built-in descriptor"},
              {"features", name},
              {"vertices", ref.rsc->vertices.size()}};
}

int ReferenceFrameOf(const SequenceInputs& in, int requested) {
  const int t_count = static_cast<int>(in.frames.size());
  if (requested >= t_count)
    throw UsageError("--reference-frame", fmt::format("frame {} is outside [0, {})", requested, t_count),
                     "pick an existing frame");
  if (requested >= 0) return requested;
  std::vector<cv::Mat> masks(t_count);
  for (int t = 0; t < t_count; ++t) masks[t] = ObservedMask(in.frames[t]);
  return ChooseReferenceFrame(masks);
}

// ---- Output ----------------------------------------------------------------------------------

// Vertex colours: each vertex visible in a frame (its projection lands on a pixel whose rendered
// depth matches) takes that pixel's colour; averaged over frames; unseen vertices the mean.
// `bodies` and the frames' cameras are in the fit world.
MatX3d BakeColours(const model::ArticulatedModel& model, const SequenceInputs& in,
                   const std::vector<model::ModelOutput>& bodies) {
  const int nv = model.num_vertices();
  MatX3d sum = MatX3d::Zero(nv, 3);
  std::vector<int> count(nv, 0);
  const int step = std::max<int>(1, static_cast<int>(bodies.size()) / 16);  // at most ~16 frames
  for (size_t t = 0; t < bodies.size(); t += step) {
    const cv::Mat rgb = ReadImage(in.rgb_files[t]);
    if (rgb.cols != in.width || rgb.rows != in.height)
      throw FormatError(in.rgb_files[t].string(),
                        fmt::format("frame is {}x{}, expected {}x{}", rgb.cols, rgb.rows, in.width, in.height),
                        "frames and cameras must agree in size");
    const FrameObservation& o = in.frames[t];
    SoftRenderer r(o.camera.intrinsics, model.faces);
    RenderBuffers b;
    const Isometry3d cw = o.camera.camera_from_world();
    const MatX3d vc = (bodies[t].vertices * cw.linear().transpose()).rowwise() + cw.translation().transpose();
    r.Render(vc, &b);
    const Intrinsics& kf = o.camera.intrinsics;
    const Intrinsics& k = in.cameras[t].intrinsics;
    for (int i = 0; i < nv; ++i) {
      const double z = vc(i, 2);
      if (z <= 0) continue;
      const int uf = static_cast<int>(std::lround(kf.fx * vc(i, 0) / z + kf.cx));
      const int vf = static_cast<int>(std::lround(kf.fy * vc(i, 1) / z + kf.cy));
      if (uf < 0 || vf < 0 || uf >= kf.width || vf >= kf.height) continue;
      const double zr = b.depth[static_cast<size_t>(vf) * kf.width + uf];
      if (zr <= 0 || z > zr + 0.02 * zr) continue;  // hidden
      const int u = static_cast<int>(std::lround(k.fx * vc(i, 0) / z + k.cx));
      const int v = static_cast<int>(std::lround(k.fy * vc(i, 1) / z + k.cy));
      if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
      Vec3d c;
      if (rgb.channels() == 1) {
        const double g = rgb.depth() == CV_16U ? rgb.at<uint16_t>(v, u) / 65535.0 : rgb.at<uint8_t>(v, u) / 255.0;
        c = Vec3d(g, g, g);
      } else if (rgb.depth() == CV_16U) {
        const uint16_t* p = rgb.ptr<uint16_t>(v) + u * rgb.channels();
        c = Vec3d(p[2], p[1], p[0]) / 65535.0;
      } else {
        const uint8_t* p = rgb.ptr<uint8_t>(v) + u * rgb.channels();
        c = Vec3d(p[2], p[1], p[0]) / 255.0;  // BGR on disk → RGB
      }
      sum.row(i) += c.transpose();
      ++count[i];
    }
  }
  Vec3d mean = Vec3d::Zero();
  int seen = 0;
  for (int i = 0; i < nv; ++i)
    if (count[i]) mean += sum.row(i).transpose() / count[i], ++seen;
  mean = seen ? Vec3d(mean / seen) : Vec3d(0.5, 0.5, 0.5);
  MatX3d colours(nv, 3);
  for (int i = 0; i < nv; ++i) colours.row(i) = count[i] ? Vec3d(sum.row(i).transpose() / count[i]).transpose() : mean.transpose();
  return colours;
}

Json LogToJson(const SequenceFitResult& r) {
  Json rows = Json::array();
  for (const auto& row : r.log) {
    Json terms = Json::object();
    for (size_t k = 0; k < row.terms.size() && k < r.term_names.size(); ++k) terms[r.term_names[k]] = row.terms[k];
    rows.push_back({{"iteration", row.iteration}, {"total", row.total}, {"terms", terms}, {"mean_iou", row.mean_iou},
                    {"sigma_px2", row.sigma_px2}, {"seconds", row.seconds}});
  }
  return rows;
}

std::vector<double> Flatten(const MatX3d& m) { return std::vector<double>(m.data(), m.data() + m.size()); }

// Writes one sequence's prediction files into `partial`. Bodies and parameters are mapped from
// the fit world into the input world (x_input = s·R·x_fit), the world of the cameras.json written
// next to them.
void WriteSequenceFiles(const fs::path& partial, const model::ArticulatedModel& model, const JointWriter& joint_writer,
                        const SequenceReconstruction& rec, const Json& log) {
  const SequenceInputs& in = rec.in;
  const SequenceFitResult& r = rec.fit;
  fs::create_directories(partial / "mesh");
  const int t_count = static_cast<int>(r.params.size()), nj = model.num_joints();
  int nj_out = 0;  // joints written (the regressor's layout or the model's: joint_output.h)
  std::vector<model::ModelOutput> bodies(t_count);
  for (int t = 0; t < t_count; ++t) bodies[t] = PoseModel(model, r.betas, rec.scale, r.params[t], rec.offsets);
  const MatX3d colours = BakeColours(model, in, bodies);
  const double s = in.world.scale;
  const Mat3d& R = in.world.rotation;
  std::vector<double> pose, transl, traj, joints, gorient;
  for (int t = 0; t < t_count; ++t) {
    model::ModelParams placed;
    placed.betas = r.betas, placed.pose = r.params[t].pose, placed.translation = r.params[t].translation;
    placed.scale = rec.scale, placed.offsets = rec.offsets;
    if (!in.world.IsIdentity()) placed = ApplySimilarityToParams(model, placed, s, R, Vec3d::Zero());
    Mesh mesh;
    mesh.vertices = (s * (bodies[t].vertices * R.transpose())).eval();
    mesh.faces = model.faces;
    mesh.colors = colours;
    WritePly(partial / "mesh" / FrameFileName(t, ".ply"), mesh);
    const MatX3d model_joints = (s * (bodies[t].joints * R.transpose())).eval();
    const MatX3d j = joint_writer.Joints(mesh.vertices, model_joints);
    const Vec3d root = TrajectoryPoint(model_joints);
    nj_out = static_cast<int>(j.rows());
    for (int k = 0; k < nj; ++k)
      for (int c = 0; c < 3; ++c) pose.push_back(placed.pose(k, c));
    for (int k = 0; k < nj_out; ++k)
      for (int c = 0; c < 3; ++c) joints.push_back(j(k, c));
    for (int c = 0; c < 3; ++c) {
      transl.push_back(placed.translation[c]);
      traj.push_back(root[c]);
      gorient.push_back(placed.pose(0, c));
    }
  }
  NpzArchive params;
  params["betas"] = NpyArray::FromDoubles(std::vector<double>(r.betas.data(), r.betas.data() + r.betas.size()),
                                          {r.betas.size()});
  params["pose"] = NpyArray::FromDoubles(pose, {t_count, nj, 3});
  params["global_orient"] = NpyArray::FromDoubles(gorient, {t_count, 3});
  params["transl"] = NpyArray::FromDoubles(transl, {t_count, 3});
  params["scale"] = NpyArray::FromDoubles({s * rec.scale}, {1});
  if (rec.offsets.rows() > 0) params["offsets"] = NpyArray::FromDoubles(Flatten(rec.offsets), {rec.offsets.rows(), 3});
  WriteNpz(partial / "params.npz", params);
  WriteNpy(partial / "trajectory.npy", NpyArray::FromDoubles(traj, {t_count, 3}));
  WriteNpy(partial / "joints.npy", NpyArray::FromDoubles(joints, {t_count, nj_out, 3}));
  WriteCameras(partial / "cameras.json", CameraSequence{in.cameras});
  WriteJson(partial / "fit_log.json", log);
}

// Writes one sequence's prediction OUT/<name> as a whole (core/staged_dir.h: built in a hidden
// staging folder, swapped in by one rename): a killed run leaves the previous folder or none,
// never a half-written one.
void WriteSequencePrediction(const fs::path& out, const model::ArticulatedModel& model, const JointWriter& joint_writer,
                             const SequenceReconstruction& rec, const Json& log) {
  WriteDirectoryAtomic(out / rec.in.name, false,
                       [&](const fs::path& partial) { WriteSequenceFiles(partial, model, joint_writer, rec, log); });
}

// fit_log.json "offsets": whether the motion stage fitted them, and their size (model units of the
// fit world, rest frame; the posed offset is scale·A_i·δ_i).
Json OffsetsReport(const SequenceReconstruction& rec) {
  const bool fitted = rec.in.sources.contains("shape") && rec.in.sources["shape"].value("fit_offsets", false);
  Json report = {{"fitted", fitted}, {"vertices", rec.offsets.rows()}};
  if (rec.offsets.rows() > 0) {
    report["rms"] = std::sqrt(rec.offsets.rowwise().squaredNorm().mean());
    report["max"] = rec.offsets.rowwise().norm().maxCoeff();
  }
  return report;
}

// fit_log.json "depth_frame_scales": e^a_t per frame, L_pts's fitted depth scales
// (depth_points_frame_scale), or null when they were not fitted.
Json DepthFrameScales(const SequenceFitResult& r) {
  bool fitted = false;
  Json scales = Json::array();
  for (const FrameParams& p : r.params) {
    fitted = fitted || p.depth_log_scale != 0;
    scales.push_back(std::exp(p.depth_log_scale));
  }
  return fitted ? scales : Json();
}

Json FitLog(const SequenceReconstruction& rec, const std::string& config_hash) {
  const SequenceFitResult& r = rec.fit;
  return {{"sequence", rec.in.name},
          {"config_sha256", config_hash},
          {"iterations", r.iterations},
          {"stop_reason", r.stop_reason},
          {"seconds", r.seconds},
          {"initial", {{"total", r.initial.total}, {"mean_iou", r.initial.mean_iou}}},
          {"final", {{"total", r.final.total}, {"mean_iou", r.final.mean_iou}}},
          {"stage_seconds",
           {{"lbs_forward", r.times.lbs_forward}, {"render_forward", r.times.render_forward},
            {"losses", r.times.losses}, {"render_backward", r.times.render_backward},
            {"lbs_backward", r.times.lbs_backward}}},
          {"inputs", rec.in.sources},
          {"prior_world", rec.prior_world},
          {"reference_stage", rec.ref.report},
          {"fused_shape", rec.fused_shape},
          {"offsets", OffsetsReport(rec)},
          {"depth_frame_scales", DepthFrameScales(r)},
          {"both_ends", rec.both_ends},
          {"passes", rec.passes},
          {"log", LogToJson(r)}};
}

std::vector<fs::path> SequenceDirectories(const RunOptions& o) {
  std::vector<fs::path> dirs;
  if (!o.seq.empty()) {
    dirs.push_back(o.seq.lexically_normal().has_filename() ? o.seq : o.seq.parent_path());
    return dirs;
  }
  const formats::DatasetManifest dm = formats::ReadDatasetManifest(o.all);
  for (const formats::DatasetSequence& s : dm.sequences)  // in manifest order
    if (formats::InSplit(s, o.split)) dirs.push_back(ResolveInside(o.all, s.name));
  if (dirs.empty())
    throw ValueError((o.all / formats::layout::kManifestFile).string(),
                     fmt::format("no sequence in split '{}'", formats::SplitName(o.split)), "choose another --split");
  return dirs;
}

// The dataset the prediction was made for: --all, or the folder holding --seq.
fs::path DatasetDirectory(const RunOptions& o) {
  return !o.all.empty() ? o.all : o.seq.lexically_normal().parent_path();
}

// Everything of the run that changes a sequence's output (the fit configuration holds the weights,
// --no-rsc, --no-depth, ...): a rerun skips a sequence only when this hash is unchanged.
std::string ConfigHash(const RunOptions& o, const FitConfig& config) {
  return Sha256Bytes(config.ToJson().dump() + o.priors.string() + o.preset.ToString() + o.model.string() +
                     std::to_string(o.fit_size) +
                     fmt::format("|shape={}|noref={}|reff={}|rscref={}|world=3|metricworld={}|fused={}|animal={}|yaws={}|joints={}:{}{}", o.shape.string(),
                                 !(o.reference_shape && !o.no_reference_shape), o.reference_frame, o.rsc_refine_iterations, o.metric_fit_world,
                                 o.shape_frames, o.animal_size, o.init_yaws, JointSourceName(o.joints.source),
                                 o.joints.regressor.string(),
                                 o.both_ends ? (o.ends_by_loss ? "|both_ends:loss" : "|both_ends:travel") : ""));
}

// The stages of one sequence's reconstruction, named in failed_sequences.
constexpr const char* kStageInputs = "inputs";
constexpr const char* kStagePriorWorld = "prior world";
constexpr const char* kStageReference = "reference stage";
constexpr const char* kStageInitialisation = "initialisation";
constexpr const char* kStageMotion = "motion stage";

// failed_sequences entry: the stage, the error on one line, and what helps. The reference stage
// needs enough depth points on the reference frame (tiny images, small or border-cut masks give
// too few, with --reference-shape or L_RSC on): the defaults (preset shape, no L_RSC) or another
// frame avoid it.
Json FailureRecord(const std::string& stage, const std::string& error, const std::string& hint) {
  std::string help = hint;
  auto add = [&help](const std::string& more) { help += (help.empty() ? "" : "; ") + more; };
  if (stage == kStageReference)
    add("or run without the depth-based reference stage, as the defaults do: without --reference-shape, with --no-rsc "
        "(the species preset shape; RSC also bakes on the shape stage's placement), or choose another --reference-frame N");
  else if (stage == kStageMotion)
    add("the fit diverged: try smaller learning rates (--config, lr_*) or check the inputs");
  else if (stage == kStageInputs)
    add("check the sequence's files (docs/formats/dataset.md, docs/formats/priors.md)");
  return Json{{"stage", stage}, {"error", error}, {"hint", help}};
}

// uses_gt_* of the manifest: true when any sequence used that ground truth.
bool AnySequenceUsesGt(const Json& records, const char* input) {
  if (records.empty()) return true;  // nothing recorded: do not claim independence
  for (const auto& [name, r] : records.items())
    if (!r.contains("uses_gt") || r["uses_gt"].value(input, true)) return true;
  return false;
}

}  // namespace

// ---- Options ---------------------------------------------------------------------------------
EpochSplit SplitEpochs(int total, int refine_iterations) {
  EpochSplit split;
  split.second = std::clamp(std::min(refine_iterations, total / 2), 0, std::max(0, total));
  split.first = std::max(0, total) - split.second;
  return split;
}

void RunOptions::Check() const {
  if (seq.empty() == all.empty()) throw UsageError("", "give exactly one of --seq DATASET/SEQ or --all DATASET", "");
  if (out.empty()) throw UsageError("", "--out PRED is required", "");
  // The stages the command fills from its flags (--fit-size, --reference-frame), checked before any work.
  RethrowAsUsage([&] { SequenceInputOptions{priors, fit_size, FitConfig{}.edge_eps}.Check(); });
  RethrowAsUsage([&] {
    ReferenceStageOptions reference;
    reference.frame = reference_frame;
    reference.Check();
  });
  if (init_yaws < 1) throw UsageError("--init-yaws", "needs at least one heading candidate", "");
  joints.Check();
  if (!(animal_size >= 0.2 && animal_size <= 5))
    throw UsageError("--animal-size", fmt::format("{} is outside [0.2, 5]", animal_size), "1 = the species preset's size");
  if (rsc_refine_iterations < 0) throw UsageError("--rsc-refine-iterations", "must be >= 0", "");
  if (fit_shape && no_fit_shape) throw UsageError("", "--fit-shape and --no-fit-shape contradict each other", "give one");
  if (fit_offsets && no_fit_offsets) throw UsageError("", "--fit-offsets and --no-fit-offsets contradict each other", "give one");
  if (offsets_start < -1) throw UsageError("--offsets-start", "must be >= 0 (or -1 = the configuration's)", "");
  if (!(lr_offsets >= 0 || lr_offsets == -1)) throw UsageError("--lr-offsets", "must be >= 0 (or -1 = the configuration's)", "");
  if (reference_shape && no_reference_shape)
    throw UsageError("", "--reference-shape and --no-reference-shape contradict each other", "give one");
  if (shape_frames < 1) throw UsageError("--shape-frames", "must be >= 1 (1 = the reference frame only)", "");
  if (shape_frames > 1 && !(reference_shape && !no_reference_shape))
    throw UsageError("--shape-frames", "the multi-frame reference shape replaces the reference stage's shape",
                     "add --reference-shape");
  if (iterations < -1) throw UsageError("--iterations", "must be >= 0 (or -1 = the configuration's)", "");
}

FitConfig EffectiveConfig(const RunOptions& o) {
  FitConfig c = FitConfig::Default();
  if (!o.config.empty()) c.MergeJson(ReadJson(o.config), o.config.string());
  auto known = [](const std::string& name) {
    return std::any_of(BuiltinTerms().begin(), BuiltinTerms().end(), [&](const TermInfo& t) { return t.name == name; });
  };
  for (const auto& w : o.weights) {
    const auto eq = w.find('=');
    if (eq == std::string::npos) throw UsageError("", fmt::format("--weight '{}' is not TERM=VALUE", w), "e.g. --weight dice=2");
    const std::string name = w.substr(0, eq);
    if (!known(name)) throw UsageError("", fmt::format("--weight: unknown term '{}'", name), "see paw4d-recon run --help");
    double value;
    try {
      value = std::stod(w.substr(eq + 1));
    } catch (...) {
      throw UsageError("", fmt::format("--weight '{}': the value is not a number", w), "");
    }
    if (!(value >= 0) || !std::isfinite(value)) throw UsageError("", fmt::format("--weight '{}' must be >= 0", w), "");
    c.weights[name] = value;
  }
  for (const auto& d : o.disable) {
    if (!known(d)) throw UsageError("", fmt::format("--disable: unknown term '{}'", d), "see paw4d-recon run --help");
    c.weights[d] = 0;
  }
  if (o.no_depth) c.weights["surface_depth"] = c.weights["root_depth"] = c.weights["depth_points"] = 0;
  if (o.no_rsc) c.weights["rsc"] = 0;
  if (o.no_temporal) c.weights["temporal_translation"] = c.weights["temporal_rotation"] = c.weights["temporal_joints"] = 0;
  if (o.iterations >= 0) c.iterations = o.iterations;
  if (o.fit_shape) c.fit_shape = true;
  if (o.no_fit_shape) c.fit_shape = false;
  if (o.fit_offsets) c.fit_offsets = true;
  if (o.no_fit_offsets) c.fit_offsets = false;
  if (o.offsets_start >= 0) c.offsets_start_iteration = o.offsets_start;
  if (o.lr_offsets >= 0) c.lr_offsets = o.lr_offsets;
  return c;
}

// ---- One sequence ----------------------------------------------------------------------------
SequenceReconstruction ReconstructSequence(const fs::path& seq_dir, const RunOptions& o, const FitConfig& config,
                                           const model::ArticulatedModel& model, std::string* stage) {
  auto enter = [stage](const char* name) {
    if (stage) *stage = name;
  };
  SequenceReconstruction rec;
  SequenceInputs& in = rec.in;
  enter(kStageInputs);
  in = LoadSequenceInputs(seq_dir, SequenceInputOptions{o.priors, o.fit_size, config.edge_eps}, model);
  Eigen::VectorXd betas = InitialBetas(model, o.preset, in.species, in.has_pose_init ? in.pose_init_betas : Eigen::VectorXd(), &rec.shape_source);
  const int reference_frame = ReferenceFrameOf(in, o.reference_frame);
  enter(kStagePriorWorld);
  // A shape file of `paw4d-recon shape` carries a metric scale: metric cameras then keep metres.
  rec.prior_world = PrepareFitWorld(&in, model, betas, reference_frame, o.animal_size, !o.metric_fit_world && o.shape.empty());
  in.sources["uses_gt"] = {{"cameras", in.uses_gt_cameras}, {"masks", in.uses_gt_masks}, {"depth", in.uses_gt_depth}};
  in.sources["world"] = rec.prior_world["input_world"];

  // Reference stage: instance shape (betas + offsets + scale) and the L_RSC inputs.
  ReferenceStageOptions ref_options;
  ref_options.use_shape = o.reference_shape && !o.no_reference_shape && o.shape.empty();
  ref_options.use_rsc = config.Weight("rsc") > 0;
  ref_options.frame = reference_frame;
  enter(kStageReference);
  rec.ref = RunReferenceStage(model, betas, in, ref_options);
  if (rec.ref.has_shape) {
    betas = rec.ref.betas, rec.offsets = rec.ref.offsets, rec.scale = rec.ref.scale;
    rec.shape_source = ReferenceShapeSource(rec.ref);
  }
  if (!o.shape.empty()) {  // a shape fitted beforehand by `paw4d-recon shape`
    const ShapeFile file = ReadShapeFile(o.shape, model);
    betas = file.betas, rec.offsets = file.offsets, rec.scale = file.scale;
    rec.shape_source = "shape stage " + o.shape.string();
  }
  FitConfig seq_config = config;
  if (!rec.ref.rsc) seq_config.weights["rsc"] = 0;
  in.sources["shape"] = {{"source", rec.shape_source}, {"fit_shape", config.fit_shape},
                         {"offsets", rec.offsets.rows() > 0}, {"fit_offsets", config.fit_offsets},
                         {"scale", rec.scale * in.world.scale}};
  in.sources["rsc"] = RscSource(rec.ref);

  SequenceFitInput fit;
  fit.model = &model;
  fit.betas = betas;
  fit.scale = rec.scale;
  fit.offsets = rec.offsets;
  fit.rsc = rec.ref.rsc;
  fit.frames = in.frames;
  enter(kStageInitialisation);
  fit.init = in.has_pose_init ? in.pose_init : InitialiseFromMasks(model, betas, in.frames, o.init_yaws, rec.scale);
  LogInfo("{}: {} frames at {}x{} (fit {}x{}), shape: {}, terms: {}", in.name, in.frames.size(), in.width, in.height,
          in.frames[0].camera.intrinsics.width, in.frames[0].camera.intrinsics.height, rec.shape_source,
          WeightsSummary(seq_config));
  BetweenPasses plan;
  plan.rebake_rsc = fit.rsc && rec.ref.rsc_baked_on_frame && seq_config.Weight("rsc") > 0;
  // The multi-frame shape replaces a shape the reference stage fitted to one frame's depth.
  plan.fuse_shape = o.shape_frames > 1 && rec.ref.has_shape && RefinedFromDepth(rec.ref) && in.has_depth();
  plan.fusion.frames = o.shape_frames;
  rec.passes = (plan.rebake_rsc || plan.fuse_shape) && SplitEpochs(seq_config.iterations, o.rsc_refine_iterations).second > 0 ? 2 : 1;
  enter(kStageMotion);
  rec.fit = FitMotion(fit, seq_config, rec.ref, ref_options.rsc_vertices, o.rsc_refine_iterations, plan, in.name, &rec);
  rec.offsets = rec.fit.offsets;  // the shape's, the fused shape's, or the fitted ones (fit_offsets)
  if (o.both_ends && seq_config.iterations > 0) FitFromTheOtherEnd(fit, seq_config, ref_options, o, plan, &rec);
  if (!rec.fused_shape.empty()) {
    rec.shape_source = fmt::format("shape stage on the depth of {} frames fused with the first pass's motion",
                                   rec.fused_shape["frames"].size());
    in.sources["shape"]["source"] = rec.shape_source;
  }
  LogInfo("{}: {} iterations, IoU {:.4f} -> {:.4f}, loss {:.5g} -> {:.5g}, {}, {:.1f} s", in.name, rec.fit.iterations,
          rec.fit.initial.mean_iou, rec.fit.final.mean_iou, rec.fit.initial.total, rec.fit.final.total,
          rec.fit.stop_reason, rec.fit.seconds);
  return rec;
}

formats::PredictionManifestFields ReconManifestFields(const model::ArticulatedModel& model, const JointWriter& joints) {
  formats::PredictionManifestFields fields;
  const std::string version = VersionText("paw4d-recon");
  fields.method_version = version.substr(0, version.find('\n'));
  fields.mesh_frame = "world";
  fields.places_in_world = true;
  fields.scale_free = false;
  joints.SetManifestFields(model, &fields);  // PA-MPJPE: regressed rig joints, or the model's with the map
  fields.trajectory_point = "root_joint";
  fields.extra["trajectory_source"] = kTrajectorySourceText;
  return fields;
}

// ---- The command -----------------------------------------------------------------------------
int RunRecon(const RunOptions& o) {
  o.Check();
  const FitConfig config = EffectiveConfig(o);
  const model::ArticulatedModel model = o.model.empty() ? model::BuildQuadrupedModel() : model::LoadModel(o.model);
  const JointWriter joint_writer(model, o.model.empty(), o.joints);
  const std::vector<fs::path> seq_dirs = SequenceDirectories(o);

  fs::create_directories(o.out);
  Json seq_records = Json::object();
  const fs::path manifest_path = o.out / "manifest.json";
  // While a run changes sequence folders the previous manifest is set aside under a hidden name
  // (read back by the next run), so a killed run leaves no manifest.json that does not describe
  // the folder: the prediction looks finished only once every selected sequence is.
  const fs::path previous_manifest = o.out / ".manifest.previous.json";
  const fs::path old_manifest = fs::exists(manifest_path) ? manifest_path : previous_manifest;
  Json written = Json::array();
  if (fs::exists(old_manifest)) {
    const Json old = formats::ReadPredictionManifest(o.out, old_manifest.filename().string()).json;
    written = old.value("sequences", Json::array());
    if (old.contains("options") && old["options"].contains("inputs")) seq_records = old["options"]["inputs"];
  }
  auto set_manifest_aside = [&] {
    if (fs::exists(manifest_path)) fs::rename(manifest_path, previous_manifest);
  };
  auto list_written = [&](const std::string& name, const Json& inputs) {
    seq_records[name] = inputs;
    if (std::find(written.begin(), written.end(), name) == written.end()) written.push_back(name);
  };
  const std::string config_hash = ConfigHash(o, config);
  int failed = 0;
  Json failures = Json::object();
  Progress progress("recon", seq_dirs.size(), "seq");
  for (const fs::path& seq_dir : seq_dirs) {
    const std::string name = seq_dir.filename().string();
    const fs::path final_dir = o.out / name;
    if (!o.force && fs::exists(final_dir / "fit_log.json")) {
      const Json log = ReadJson(final_dir / "fit_log.json");
      if (log.value("config_sha256", std::string()) == config_hash) {
        LogInfo("{}: already reconstructed with the same configuration, skipped (--force redoes it)", name);
        list_written(name, log.value("inputs", Json::object()));  // also when a killed run wrote no manifest
        progress.Advance();
        continue;
      }
    }
    set_manifest_aside();
    auto fail = [&](const Json& record) {
      LogError("{}: {} failed: {}; the sequence is NOT written ({})", name, record["stage"].get<std::string>(),
               record["error"].get<std::string>(), record["hint"].get<std::string>());
      failures[name] = record;
      ++failed;
      if (fs::exists(final_dir)) fs::remove_all(final_dir);  // an earlier run's result is stale now
      written.erase(std::remove(written.begin(), written.end(), Json(name)), written.end());
      seq_records.erase(name);
      progress.Advance();
    };
    std::string stage;
    SequenceReconstruction rec;
    try {
      rec = ReconstructSequence(seq_dir, o, config, model, &stage);
    } catch (const UsageError&) {
      throw;  // the command line is wrong for every sequence
    } catch (const Error& e) {
      if (!o.seq.empty()) throw;  // one sequence: its error is the command's error
      fail(FailureRecord(stage, e.file().empty() ? e.problem() : e.file() + ": " + e.problem(), e.hint()));
      continue;
    } catch (const std::exception& e) {
      if (!o.seq.empty()) throw;
      fail(FailureRecord(stage, e.what(), ""));
      continue;
    }
    if (rec.fit.diverged) {
      fail(FailureRecord(kStageMotion, rec.fit.stop_reason, ""));
      continue;
    }
    WriteSequencePrediction(o.out, model, joint_writer, rec, FitLog(rec, config_hash));
    list_written(name, rec.in.sources);
    progress.Advance();
  }
  progress.Finish();

  Json options{{"config", config.ToJson()},
               {"fit_size", o.fit_size},
               {"model", o.model.empty() ? std::string("built-in quadruped") : o.model.string()},
               {"model_source", model.source},
               {"preset", o.preset.ToString()},
               {"priors", o.priors.string()},
               {"joints", joint_writer.Describe()},
               {"inputs", seq_records}};
  formats::PredictionManifestFields fields = ReconManifestFields(model, joint_writer);
  fields.method = o.method_name;
  fields.uses_gt_cameras = AnySequenceUsesGt(seq_records, "cameras");
  fields.uses_gt_masks = AnySequenceUsesGt(seq_records, "masks");
  fields.uses_gt_depth = AnySequenceUsesGt(seq_records, "depth");
  formats::RecordDataset(DatasetDirectory(o), &fields);
  fields.appearance = "vertex_colors";
  fields.sequences = written.get<std::vector<std::string>>();
  if (!failures.empty()) fields.extra["failed_sequences"] = failures;
  formats::WritePredictionManifest(o.out, "paw4d-recon", options, fields);
  fs::remove(previous_manifest);
  if (failed)
    LogError("{} of {} sequences failed and were not written (failed_sequences in {})", failed, seq_dirs.size(),
             manifest_path.string());
  return failed;
}

}  // namespace paw4d::recon
