// Learning the joint regressor from oracle fits of a dev set (see joint_regressor_fit.h).
#include "reconstruct/joint_regressor_fit.h"

#include <algorithm>
#include <limits>
#include <map>

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "core/log.h"
#include "core/npy.h"
#include "core/version.h"
#include "formats/dataset.h"
#include "formats/dataset_layout.h"
#include "formats/prediction.h"
#include "geometry/similarity.h"
#include "model/joint_map.h"
#include "reconstruct/oracle_fit.h"

namespace paw4d::recon {
namespace {

const char* kOracleHint = "give the output of paw4d-recon oracle-fit on this dataset with this model";

const NpyArray& Member(const NpzArchive& npz, const std::string& key, const fs::path& file) {
  const auto it = npz.find(key);
  if (it == npz.end()) throw FormatError(file.string(), fmt::format("no '{}' array", key), kOracleHint);
  return it->second;
}

// The oracle fit's posed model per frame, from its params.npz (betas, pose T×J×3, transl T×3,
// scale, offsets V×3): the same bodies as its meshes, and the model's own joints.
std::vector<model::ModelOutput> OracleBodies(const fs::path& params_file, const model::ArticulatedModel& model, int frames) {
  const NpzArchive npz = ReadNpz(params_file);
  const NpyArray& pose = Member(npz, "pose", params_file);
  const NpyArray& transl = Member(npz, "transl", params_file);
  const NpyArray& offsets = Member(npz, "offsets", params_file);
  const int J = model.num_joints(), V = model.num_vertices();
  if (pose.shape != std::vector<int64_t>{frames, J, 3} || transl.shape != std::vector<int64_t>{frames, 3} ||
      offsets.shape != std::vector<int64_t>{V, 3})
    throw FormatError(params_file.string(),
                      fmt::format("pose/transl/offsets do not fit {} frames of a model with {} joints and {} vertices",
                                  frames, J, V),
                      kOracleHint);
  const std::vector<double> p = pose.ToDoubles(), tr = transl.ToDoubles(), off = offsets.ToDoubles();
  const std::vector<double> betas = Member(npz, "betas", params_file).ToDoubles();
  const std::vector<double> scale = Member(npz, "scale", params_file).ToDoubles();
  model::ModelParams params = model::ModelParams::Zero(model);
  params.betas = Eigen::Map<const Eigen::VectorXd>(betas.data(), betas.size());
  params.scale = scale.empty() ? 1.0 : scale[0];
  params.offsets.resize(V, 3);
  for (int i = 0; i < V; ++i)
    for (int c = 0; c < 3; ++c) params.offsets(i, c) = off[3 * i + c];
  std::vector<model::ModelOutput> bodies(frames);
  for (int t = 0; t < frames; ++t) {
    for (int k = 0; k < J; ++k)
      for (int c = 0; c < 3; ++c) params.pose(k, c) = p[(static_cast<size_t>(t) * J + k) * 3 + c];
    params.translation = Vec3d(tr[3 * t], tr[3 * t + 1], tr[3 * t + 2]);
    bodies[t] = model::Forward(model, params);
  }
  return bodies;
}

std::vector<model::JointTrainingFrame> Pool(const std::vector<JointTrainingSequence>& seqs, const std::vector<int>& ids) {
  std::vector<model::JointTrainingFrame> frames;
  for (int s : ids) frames.insert(frames.end(), seqs[s].frames.begin(), seqs[s].frames.end());
  return frames;
}

std::vector<std::vector<int>> Folds(int sequences, int folds) {
  std::vector<std::vector<int>> out(folds);
  for (int s = 0; s < sequences; ++s) out[s % folds].push_back(s);
  return out;
}

std::vector<int> Complement(int sequences, const std::vector<int>& ids) {
  std::vector<int> rest;
  for (int s = 0; s < sequences; ++s)
    if (std::find(ids.begin(), ids.end(), s) == ids.end()) rest.push_back(s);
  return rest;
}

// Distances (metres) regressed − GT joint of every frame and joint.
std::vector<double> JointErrors(const model::JointRegressor& r, const std::vector<model::JointTrainingFrame>& frames) {
  std::vector<double> e;
  for (const auto& f : frames) {
    const Eigen::VectorXd d = (r.Apply(f.vertices) - f.joints).rowwise().norm();
    e.insert(e.end(), d.data(), d.data() + d.size());
  }
  return e;
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

std::vector<MatX3d> GtJoints(const JointTrainingSequence& s) {
  std::vector<MatX3d> g;
  for (const auto& f : s.frames) g.push_back(f.joints);
  return g;
}

std::vector<MatX3d> Regressed(const model::JointRegressor& r, const JointTrainingSequence& s) {
  std::vector<MatX3d> j;
  for (const auto& f : s.frames) j.push_back(r.Apply(f.vertices));
  return j;
}

// Per held-out sequence (each regressed by the fold's regressor, which never saw it): PA-MPJPE
// of the regressor on all joints and on the map's joints, and of the model's joints with the
// map; per species and overall means (mm).
Json HeldOutComparison(const model::ArticulatedModel& model, const std::vector<JointTrainingSequence>& seqs,
                       const std::vector<std::string>& joint_names, const model::JointRegressorFitOptions& best,
                       int folds) {
  const auto map_pairs = model::AnimalJointMap(model.joint_names);
  std::vector<std::pair<int, int>> all_pairs, map_gt_pairs;
  for (int k = 0; k < static_cast<int>(joint_names.size()); ++k) all_pairs.emplace_back(k, k);
  for (auto [p, g] : map_pairs) map_gt_pairs.emplace_back(g, g);  // the regressor's joint g is GT joint g
  Json per_seq = Json::object();
  std::map<std::string, std::array<double, 4>> species_sum;  // reg all, reg map joints, map, count
  std::array<double, 4> total{};
  for (const std::vector<int>& held : Folds(static_cast<int>(seqs.size()), folds)) {
    const model::JointRegressor r =
        model::FitJointRegressor(model, Pool(seqs, Complement(static_cast<int>(seqs.size()), held)), joint_names, best);
    for (int s : held) {
      const std::vector<MatX3d> gt = GtJoints(seqs[s]), reg = Regressed(r, seqs[s]);
      const std::array<double, 4> row = {MeanPaMpjpeMm(reg, gt, all_pairs), MeanPaMpjpeMm(reg, gt, map_gt_pairs),
                                         MeanPaMpjpeMm(seqs[s].model_joints, gt, map_pairs), 1.0};
      per_seq[seqs[s].name] = {{"species", seqs[s].species},
                               {"regressor_pa_mpjpe_mm", row[0]},
                               {"regressor_pa_mpjpe_map_joints_mm", row[1]},
                               {"map_pa_mpjpe_mm", row[2]},
                               {"regressor_world_error_mm", 1000 * model::MeanJointError(r, seqs[s].frames)}};
      for (int k = 0; k < 4; ++k) species_sum[seqs[s].species][k] += row[k], total[k] += row[k];
    }
  }
  auto means = [](const std::array<double, 4>& v) {
    return Json{{"regressor_pa_mpjpe_mm", v[0] / v[3]},
                {"regressor_pa_mpjpe_map_joints_mm", v[1] / v[3]},
                {"map_pa_mpjpe_mm", v[2] / v[3]},
                {"sequences", static_cast<int>(v[3])}};
  };
  Json species = Json::object();
  for (const auto& [name, v] : species_sum) species[name] = means(v);
  return {{"what", "each sequence regressed by the regressor of the folds that did not contain it; PA-MPJPE per frame "
                   "(Umeyama Sim(3) of the joints), mean over frames, mm; map = the model's own joints with the name map "
                   "(model/joint_map.h, 32 joints); map_joints = the regressor on the same 32 joints"},
          {"mean", means(total)},
          {"species", species},
          {"sequences", per_seq}};
}

}  // namespace

void FitJointRegressorOptions::Check() const {
  if (dataset.empty() || !fs::is_directory(dataset))
    throw UsageError(dataset.string(), "--dataset must be an existing dataset folder", "see docs/formats/dataset.md");
  if (oracle.empty()) throw UsageError("--oracle", "give at least one oracle-fit prediction directory", "");
  for (const fs::path& p : oracle)
    if (!fs::is_directory(p)) throw UsageError(p.string(), "--oracle must be an existing prediction directory", kOracleHint);
  if (out.empty()) throw UsageError("--out", "--out FILE is required", "");
  if (supports.empty() || *std::min_element(supports.begin(), supports.end()) < 1)
    throw UsageError("--support", "give support sizes >= 1", "");
  if (ridges.empty() || *std::min_element(ridges.begin(), ridges.end()) < 0)
    throw UsageError("--ridge", "give ridge values >= 0", "");
  if (keeps.empty() || *std::min_element(keeps.begin(), keeps.end()) <= 0 || *std::max_element(keeps.begin(), keeps.end()) > 1)
    throw UsageError("--keep", "give kept fractions in (0, 1]", "");
  if (!(max_oracle_chamfer > 0)) throw UsageError("--max-oracle-chamfer", "must be > 0 (metres)", "");
  if (folds < 2) throw UsageError("--folds", "must be >= 2 (held-out sequences choose the support and ridge)", "");
}

std::vector<JointTrainingSequence> ReadJointTrainingSequences(const fs::path& dataset, const std::vector<fs::path>& oracle,
                                                              const model::ArticulatedModel& model) {
  const formats::DatasetManifest dm = formats::ReadDatasetManifest(dataset);
  std::map<std::string, JointTrainingSequence> by_name;
  for (const fs::path& pred : oracle) {
    const formats::PredictionManifest pm = formats::ReadPredictionManifest(pred);
    const Json& options = pm.json.value("options", Json::object());
    if (!options.value("oracle", false))
      throw FormatError((pred / "manifest.json").string(), "not an oracle fit (options.oracle is not true)", kOracleHint);
    for (const std::string& name : pm.json.value("sequences", std::vector<std::string>())) {
      const formats::DatasetSequence* s = dm.Find(name);
      if (!s)
        throw FormatError((pred / "manifest.json").string(),
                          fmt::format("sequence '{}' is not in {}", name, (dataset / "manifest.json").string()),
                          "give the dataset the oracle fits were made on");
      if (by_name.count(name)) continue;  // the first prediction that has it
      const std::vector<MatX3d> gt = ReadGtJoints(formats::SequenceAt(dataset, name), s->num_frames);
      if (gt.empty())
        throw FormatError(formats::SequenceAt(dataset, name).Joints().string(), "missing: no GT joints to learn from",
                          "use a dataset of the built-in animals (they write joints.npy)");
      const std::vector<model::ModelOutput> bodies = OracleBodies(pred / name / "params.npz", model, s->num_frames);
      JointTrainingSequence seq;
      seq.name = name;
      const Json report = ReadJson(pred / name / "oracle_report.json");
      seq.oracle_chamfer = report.value("chamfer_offsets_refit_m", report.value("chamfer_joint_fit_m", 0.0));
      seq.species = s->species;
      for (int t = 0; t < s->num_frames; ++t) {
        seq.frames.push_back({bodies[t].vertices, gt[t]});
        seq.model_joints.push_back(bodies[t].joints);
      }
      by_name[name] = std::move(seq);
    }
  }
  std::vector<JointTrainingSequence> seqs;
  for (auto& [name, seq] : by_name) seqs.push_back(std::move(seq));  // name order
  if (!seqs.empty()) {
    const auto J = seqs[0].frames[0].joints.rows();
    for (const auto& s : seqs)
      if (s.frames[0].joints.rows() != J)
        throw FormatError(formats::SequenceAt(dataset, s.name).Joints().string(),
                          fmt::format("{} joints, {} has {}: the species do not share one rig layout",
                                      s.frames[0].joints.rows(), seqs[0].name, J),
                          "fit one regressor per layout (--oracle with those sequences only)");
  }
  return seqs;
}

double MeanPaMpjpeMm(const std::vector<MatX3d>& pred, const std::vector<MatX3d>& gt,
                     const std::vector<std::pair<int, int>>& pairs) {
  double sum = 0;
  for (size_t t = 0; t < pred.size(); ++t) {
    MatX3d p(pairs.size(), 3), g(pairs.size(), 3);
    for (size_t k = 0; k < pairs.size(); ++k) p.row(k) = pred[t].row(pairs[k].first), g.row(k) = gt[t].row(pairs[k].second);
    const geometry::Similarity s = geometry::Umeyama(p, g, geometry::AlignMode::kSim3);
    const std::vector<double> e = geometry::PointErrors(p, g, s);
    double m = 0;
    for (double v : e) m += v / e.size();
    sum += 1000 * m;
  }
  return pred.empty() ? 0.0 : sum / pred.size();
}

Json CrossValidateJointRegressor(const model::ArticulatedModel& model, const std::vector<JointTrainingSequence>& seqs,
                                 const std::vector<std::string>& joint_names, const FitJointRegressorOptions& o,
                                 model::JointRegressorFitOptions* best) {
  const int S = static_cast<int>(seqs.size());
  const std::vector<std::vector<int>> folds = Folds(S, o.folds);
  std::vector<model::JointRegressorFitOptions> grid;
  for (int k : o.supports)
    for (double l : o.ridges)
      for (double keep : o.keeps) {
        model::JointRegressorFitOptions c;
        c.support = k, c.ridge = l, c.keep = keep;
        grid.push_back(c);
      }
  std::vector<std::array<double, 3>> errors(grid.size());  // held-out median, mean, training mean (m)
  tbb::parallel_for(0, static_cast<int>(grid.size()), [&](int g) {
    std::vector<double> held_out, training;
    for (const std::vector<int>& held : folds) {
      const std::vector<model::JointTrainingFrame> train = Pool(seqs, Complement(S, held)), test = Pool(seqs, held);
      const model::JointRegressor r = model::FitJointRegressor(model, train, joint_names, grid[g]);
      const std::vector<double> e = JointErrors(r, test), t = JointErrors(r, train);
      held_out.insert(held_out.end(), e.begin(), e.end());
      training.insert(training.end(), t.begin(), t.end());
    }
    errors[g] = {Median(held_out), Mean(held_out), Mean(training)};
  });
  Json table = Json::array();
  int chosen = 0;
  for (size_t g = 0; g < grid.size(); ++g) {
    table.push_back({{"support", grid[g].support},
                     {"ridge", grid[g].ridge},
                     {"keep", grid[g].keep},
                     {"held_out_median_mm", 1000 * errors[g][0]},
                     {"held_out_mean_mm", 1000 * errors[g][1]},
                     {"train_mean_mm", 1000 * errors[g][2]}});
    if (errors[g][0] < errors[chosen][0]) chosen = static_cast<int>(g);
  }
  *best = grid[chosen];
  return {{"what", fmt::format("{}-fold cross-validation over sequences (sequence k in fold k mod {}, name order); "
                               "world-frame distance regressed - GT joint over the frames and joints, mm; chosen: the "
                               "lowest held-out median",
                               o.folds, o.folds)},
          {"candidates", table},
          {"chosen", {{"support", best->support}, {"ridge", best->ridge}, {"keep", best->keep}}}};
}

model::JointRegressor RunFitJointRegressor(const FitJointRegressorOptions& o) {
  o.Check();
  const bool builtin = o.model.empty();
  const model::ArticulatedModel model = builtin ? model::BuildQuadrupedModel() : model::LoadModel(o.model);
  std::vector<JointTrainingSequence> seqs;
  Json left_out = Json::object();
  for (JointTrainingSequence& s : ReadJointTrainingSequences(o.dataset, o.oracle, model)) {
    if (s.oracle_chamfer > o.max_oracle_chamfer) {
      LogInfo("{}: left out (oracle Chamfer {:.4f} m > --max-oracle-chamfer {:g})", s.name, s.oracle_chamfer,
              o.max_oracle_chamfer);
      left_out[s.name] = s.oracle_chamfer;
      continue;
    }
    seqs.push_back(std::move(s));
  }
  if (static_cast<int>(seqs.size()) < o.folds)
    throw UsageError("--folds", fmt::format("{} folds need at least {} sequences, the oracle fits have {}", o.folds,
                                            o.folds, seqs.size()),
                     "fit more sequences or lower --folds");
  const int J = static_cast<int>(seqs[0].frames[0].joints.rows());
  const std::vector<std::string>& rig = model::Smal35JointNames();
  std::vector<std::string> joint_names;
  for (int k = 0; k < J; ++k) joint_names.push_back(J == static_cast<int>(rig.size()) ? rig[k] : fmt::format("joint_{}", k));

  model::JointRegressorFitOptions best;
  const Json selection = CrossValidateJointRegressor(model, seqs, joint_names, o, &best);
  LogInfo("fit-joint-regressor: {} sequences; chosen support {} ridge {:g} keep {:g}", seqs.size(), best.support,
          best.ridge, best.keep);
  for (const Json& row : selection["candidates"])
    LogInfo("  K {:4d} ridge {:8.1e} keep {:.2f}: held-out median {:.1f} mm, mean {:.1f} mm; train mean {:.1f} mm",
            row["support"].get<int>(), row["ridge"].get<double>(), row["keep"].get<double>(),
            row["held_out_median_mm"].get<double>(), row["held_out_mean_mm"].get<double>(),
            row["train_mean_mm"].get<double>());
  const Json held_out = HeldOutComparison(model, seqs, joint_names, best, o.folds);
  LogInfo("held-out PA-MPJPE: regressor {:.1f} mm (on the map's 32 joints {:.1f} mm), name map {:.1f} mm",
          held_out["mean"]["regressor_pa_mpjpe_mm"].get<double>(),
          held_out["mean"]["regressor_pa_mpjpe_map_joints_mm"].get<double>(),
          held_out["mean"]["map_pa_mpjpe_mm"].get<double>());

  std::vector<model::JointTrainingFrame> all;
  Json names = Json::array();
  for (const auto& s : seqs) all.insert(all.end(), s.frames.begin(), s.frames.end()), names.push_back(s.name);
  model::JointRegressor r = model::FitJointRegressor(model, all, joint_names, best);
  r.target = J == static_cast<int>(rig.size())
                 ? "the PAW4D built-in animals' rig joints (DATASET/<seq>/joints.npy, SMAL-35 names and order)"
                 : "the dataset's joints.npy joints";
  const formats::DatasetManifest dm = formats::ReadDatasetManifest(o.dataset);
  Json oracle = Json::array();
  for (const fs::path& p : o.oracle) {
    const formats::PredictionManifest pm = formats::ReadPredictionManifest(p);
    Json options = pm.json.value("options", Json::object());
    options.erase("dataset");  // a machine path
    oracle.push_back({{"prediction", p.filename().string()}, {"tool", pm.json.value("tool", Json())}, {"options", options}});
  }
  const Json seed = dm.json.contains("options") && dm.json["options"].contains("plan_options")
                        ? dm.json["options"]["plan_options"].value("seed", Json())
                        : Json();
  r.training = {{"dataset", o.dataset.filename().string()},
                {"dataset_manifest_sha256", dm.sha256},
                {"dataset_seed", seed},
                {"sequences", names},
                {"left_out_oracle_chamfer_m", left_out},
                {"frames", static_cast<int>(all.size())},
                {"tool_git", GitHash()},
                {"oracle_fits", oracle},
                {"train_error_mm", 1000 * model::MeanJointError(r, all)},
                {"selection", selection},
                {"held_out", held_out}};
  r.options = {{"support", best.support}, {"ridge", best.ridge}, {"keep", best.keep},
               {"trim_iterations", best.trim_iterations}, {"folds", o.folds},
               {"supports_tried", o.supports}, {"ridges_tried", o.ridges}, {"keeps_tried", o.keeps},
               {"max_oracle_chamfer_m", o.max_oracle_chamfer},
               {"model", builtin ? std::string("built-in quadruped") : o.model.filename().string()}};
  model::WriteJointRegressor(o.out, r, "paw4d-recon");
  LogInfo("wrote {} ({} joints, {} support vertices in all, {} training frames)", o.out.string(), r.num_joints(),
          [&] {
            size_t n = 0;
            for (const auto& j : r.joints) n += j.vertices.size();
            return n;
          }(),
          all.size());
  return r;
}

}  // namespace paw4d::recon
