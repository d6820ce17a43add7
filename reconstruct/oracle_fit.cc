// The model ceiling: the built-in model fitted to the GT world meshes (see oracle_fit.h).
// DIAGNOSTIC: reads ground truth that no method sees.
#include "reconstruct/oracle_fit.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "core/log.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/progress.h"
#include "core/random.h"
#include "core/staged_dir.h"
#include "formats/dataset_layout.h"
#include "formats/prediction.h"
#include "geometry/kdtree.h"
#include "geometry/sampling.h"
#include "model/joint_map.h"
#include "reconstruct/pipeline.h"

namespace paw4d::recon {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// ---- The joint fit: parameter layout -----------------------------------------------------
// x = [β (B) | frame 0: pose (3J, row-major), translation (3) | frame 1: … | scale (1)].
// The scale is shared by all frames; it is fixed (step 0) for a metric model, whose β carry the
// size (as in the shape stage on metric depth).
struct JointLayout {
  int B = 0, J = 0, T = 0;
  int FrameSize() const { return 3 * J + 3; }
  int Pose(int t) const { return B + t * FrameSize(); }
  int Translation(int t) const { return Pose(t) + 3 * J; }
  int Scale() const { return B + T * FrameSize(); }
  int Size() const { return Scale() + 1; }
};

Eigen::VectorXd PackJoint(const JointLayout& L, const Eigen::VectorXd& betas, const std::vector<model::ModelParams>& frames) {
  Eigen::VectorXd x(L.Size());
  x.head(L.B) = betas;
  for (int t = 0; t < L.T; ++t) {
    for (int k = 0; k < L.J; ++k) x.segment(L.Pose(t) + 3 * k, 3) = frames[t].pose.row(k).transpose();
    x.segment(L.Translation(t), 3) = frames[t].translation;
  }
  x(L.Scale()) = frames.empty() ? 1.0 : frames[0].scale;
  return x;
}

model::ModelParams FrameFromJoint(const JointLayout& L, const Eigen::VectorXd& x, int t, const MatX3d& offsets) {
  model::ModelParams p;
  p.betas = x.head(L.B);
  p.pose.resize(L.J, 3);
  for (int k = 0; k < L.J; ++k) p.pose.row(k) = x.segment(L.Pose(t) + 3 * k, 3).transpose();
  p.translation = x.segment(L.Translation(t), 3);
  p.scale = x(L.Scale());
  p.offsets = offsets;
  return p;
}

// Mean over frames of the ChamferTarget loss and its gradient with respect to x (frames in
// parallel, reduced in frame order: identical for any thread count).
double JointLossAndGradient(const model::ArticulatedModel& model, const std::vector<ChamferTarget>& targets,
                            const JointLayout& L, const Eigen::VectorXd& x, const MatX3d& offsets,
                            const ShapeFitOptions& chamfer, Eigen::VectorXd* grad) {
  std::vector<double> losses(L.T);
  std::vector<model::ModelGradient> grads(L.T);
  tbb::parallel_for(0, L.T, [&](int t) {
    const model::ModelOutput f = model::Forward(model, FrameFromJoint(L, x, t, offsets));
    MatX3d dV = MatX3d::Zero(f.vertices.rows(), 3);
    losses[t] = targets[t].LossAndGradient(f.vertices, model.faces, chamfer, &dV);
    grads[t] = model::Backward(model, f, dV, MatX3d());
  });
  grad->setZero(L.Size());
  double loss = 0;
  for (int t = 0; t < L.T; ++t) {
    loss += losses[t] / L.T;
    grad->head(L.B) += grads[t].betas / L.T;
    for (int k = 0; k < L.J; ++k) grad->segment(L.Pose(t) + 3 * k, 3) += grads[t].pose.row(k).transpose() / L.T;
    grad->segment(L.Translation(t), 3) += grads[t].translation / L.T;
    (*grad)(L.Scale()) += grads[t].scale / L.T;
  }
  return loss;
}

// Stage 3: Adam on x with the step sizes decayed geometrically to 0.1× over the iterations.
Eigen::VectorXd JointAdam(const model::ArticulatedModel& model, const std::vector<ChamferTarget>& targets,
                          const JointLayout& L, Eigen::VectorXd x, const MatX3d& offsets, const OracleFitSettings& s,
                          bool fit_scale) {
  Eigen::VectorXd lr = Eigen::VectorXd::Constant(L.Size(), s.learning_rate);
  for (int t = 0; t < L.T; ++t) lr.segment(L.Translation(t), 3).setConstant(s.translation_rate);
  lr(L.Scale()) = fit_scale ? 0.002 : 0.0;
  ShapeFitOptions chamfer;
  chamfer.keep = s.keep;
  Eigen::VectorXd m = Eigen::VectorXd::Zero(L.Size()), v = m, g;
  const double b1 = 0.9, b2 = 0.999, eps = 1e-12;
  for (int it = 0; it < s.joint_iterations; ++it) {
    JointLossAndGradient(model, targets, L, x, offsets, chamfer, &g);
    if (!g.allFinite())
      throw ValueError("oracle fit", fmt::format("non-finite gradient at joint iteration {}", it),
                       "check the GT meshes (finite, metres)");
    m = b1 * m + (1 - b1) * g;
    v = b2 * v + (1 - b2) * g.cwiseProduct(g);
    const double c1 = 1 - std::pow(b1, it + 1), c2 = 1 - std::pow(b2, it + 1);
    const double decay = s.joint_iterations > 1 ? std::pow(0.1, static_cast<double>(it) / (s.joint_iterations - 1)) : 1.0;
    x -= (decay * lr.array() * (m.array() / c1) / ((v.array() / c2).sqrt() + eps)).matrix();
    x(L.Scale()) = std::max(x(L.Scale()), 1e-3);
  }
  return x;
}

// Mean over frames of the symmetric mean vertex ↔ GT-sample distance (metres).
double MeanChamfer(const model::ArticulatedModel& model, const std::vector<model::ModelParams>& frames,
                   const std::vector<MatX3d>& targets) {
  std::vector<double> c(frames.size());
  tbb::parallel_for(0, static_cast<int>(frames.size()),
                    [&](int t) { c[t] = TrimmedChamfer(model::Forward(model, frames[t]).vertices, targets[t], 1.0); });
  double sum = 0;
  for (double v : c) sum += v;
  return frames.empty() ? 0.0 : sum / frames.size();
}

// Stage 4: per frame, ARAP of the posed model towards its targets; the rest-frame offsets o_i
// that move every frame's posed vertex i onto its refined position, pooled by least squares over
// the frames: o_i = (Σ_t A_tiᵀ A_ti)⁻¹ Σ_t A_tiᵀ (r_ti − v_ti), A_ti = VertexLinearPart (the
// posed offset is A_ti·o_i, exact for LBS without posedirs).
MatX3d PooledRestOffsets(const model::ArticulatedModel& model, const std::vector<model::ModelParams>& frames,
                         const std::vector<MatX3d>& targets, const ArapOptions& arap) {
  const int T = static_cast<int>(frames.size()), V = model.num_vertices();
  std::vector<std::vector<Mat3d>> normal(T, std::vector<Mat3d>(V));
  std::vector<MatX3d> rhs(T, MatX3d(V, 3));
  tbb::parallel_for(0, T, [&](int t) {
    const model::ModelOutput f = model::Forward(model, frames[t]);
    const MatX3d refined = ArapRefine(f.vertices, model.faces, targets[t], arap);
    for (int i = 0; i < V; ++i) {
      const Mat3d A = VertexLinearPart(model, f, i);
      normal[t][i] = A.transpose() * A;
      rhs[t].row(i) = (A.transpose() * (refined.row(i) - f.vertices.row(i)).transpose()).transpose();
    }
  });
  MatX3d offsets(V, 3);
  for (int i = 0; i < V; ++i) {
    Mat3d N = Mat3d::Zero();
    Vec3d b = Vec3d::Zero();
    for (int t = 0; t < T; ++t) N += normal[t][i], b += rhs[t].row(i).transpose();
    offsets.row(i) = N.fullPivLu().solve(b).transpose();
  }
  return offsets;
}

// ---- Body parts of the SMAL-35 layout ------------------------------------------------------
constexpr std::array<const char*, 5> kPartNames = {"torso", "head", "front_legs", "hind_legs", "tail"};

// Part index (kPartNames) of SMAL-35 joint k; the torso for a model with another layout.
int PartOfJoint(const model::ArticulatedModel& model, int k) {
  if (model.num_joints() != 35) return 0;
  if (k >= model::smal::kLeftFrontLeg1 && k <= model::smal::kRightFrontFoot) return 2;
  if (k >= model::smal::kLeftHindLeg1 && k <= model::smal::kRightHindFoot) return 3;
  if (k >= model::smal::kTail1 && k <= model::smal::kTail7) return 4;
  if (k == model::smal::kNeck || k == model::smal::kHead || k >= model::smal::kMouth) return 1;
  return 0;
}

std::vector<int> VertexParts(const model::ArticulatedModel& model) {
  std::vector<int> part(model.num_vertices(), 0);
  for (int i = 0; i < model.num_vertices(); ++i) {
    double best = -1;
    for (model::SparseRowMat::InnerIterator it(model.weights, i); it; ++it)
      if (it.value() > best) best = it.value(), part[i] = PartOfJoint(model, static_cast<int>(it.col()));
  }
  return part;
}

struct PartSums {
  std::array<double, kPartNames.size()> sum{}, count{};
  void Add(int part, double value) { sum[part] += value, count[part] += 1; }
  Json ToJson() const {
    Json j = Json::object();
    for (size_t p = 0; p < kPartNames.size(); ++p) j[kPartNames[p]] = count[p] > 0 ? Json(sum[p] / count[p]) : Json();
    return j;
  }
};

// ---- Reading the ground truth -------------------------------------------------------------
const char* kMeshHint = "the oracle fit needs the dataset's GT world meshes (docs/formats/dataset.md, mesh/000000.ply)";

// Area-weighted samples of every frame's GT world mesh; seeds from the sequence name and frame.
std::vector<MatX3d> ReadGtSurfaceSamples(const formats::SequenceLayout& seq, const std::string& name, int frames,
                                         int samples) {
  std::vector<MatX3d> out(frames);
  for (int t = 0; t < frames; ++t) {
    const fs::path file = seq.Mesh(t);
    if (!fs::exists(file)) throw ValueError(file.string(), "GT mesh missing", kMeshHint);
    const Mesh mesh = ReadMesh(file);  // FormatError naming the file for NaN vertices or bad faces
    uint64_t seed = SplitMix64Hash(static_cast<uint64_t>(t));
    for (char c : name) seed = SplitMix64Hash(seed ^ static_cast<unsigned char>(c));
    out[t] = geometry::SampleSurface(mesh.vertices, mesh.faces, samples, seed);
    CheckReferenceGeometry(out[t], file.string() + " (GT mesh samples)");
  }
  return out;
}

// The dataset's GT joints (T×J×3 world) as T matrices, or empty when the sequence has none.

std::vector<formats::DatasetSequence> SelectSequences(const OracleFitOptions& o, const formats::DatasetManifest& dm) {
  if (o.sequences.empty()) {
    std::vector<formats::DatasetSequence> seqs = dm.InSplit(o.split);
    if (seqs.empty())
      throw ValueError((o.dataset / "manifest.json").string(), fmt::format("no sequence in split '{}'", formats::SplitName(o.split)),
                       "choose another --split");
    return seqs;
  }
  std::vector<formats::DatasetSequence> seqs;
  for (const std::string& name : o.sequences) {
    auto it = std::find_if(dm.sequences.begin(), dm.sequences.end(), [&](const auto& s) { return s.name == name; });
    if (it == dm.sequences.end())
      throw UsageError("--sequence", fmt::format("'{}' is not a sequence of {}", name, (o.dataset / "manifest.json").string()),
                       "give a name listed in the dataset manifest");
    seqs.push_back(*it);
  }
  return seqs;
}

// ---- Writing one sequence ------------------------------------------------------------------
std::vector<double> Flatten(const MatX3d& m) {
  std::vector<double> out;
  out.reserve(m.size());
  for (int r = 0; r < m.rows(); ++r)
    for (int c = 0; c < 3; ++c) out.push_back(m(r, c));
  return out;
}

void WriteOracleSequence(const fs::path& dir, const model::ArticulatedModel& model, const JointWriter& joint_writer,
                         const OracleSequenceFit& fit, const Json& report) {
  fs::create_directories(dir / formats::layout::kMeshDir);
  const int T = static_cast<int>(fit.frames.size()), J = model.num_joints();
  int J_out = 0;  // joints written (joint_output.h)
  std::vector<double> joints, traj, pose, transl;
  for (int t = 0; t < T; ++t) {
    const model::ModelOutput f = model::Forward(model, fit.frames[t]);
    Mesh mesh;
    mesh.vertices = f.vertices;
    mesh.faces = model.faces;
    WritePly(formats::SequenceLayout{dir}.Mesh(t), mesh);
    const MatX3d written = joint_writer.Joints(f.vertices, f.joints);
    J_out = static_cast<int>(written.rows());
    const std::vector<double> j = Flatten(written), p = Flatten(fit.frames[t].pose);
    joints.insert(joints.end(), j.begin(), j.end());
    pose.insert(pose.end(), p.begin(), p.end());
    const Vec3d root = TrajectoryPoint(f.joints);
    for (int c = 0; c < 3; ++c) traj.push_back(root[c]), transl.push_back(fit.frames[t].translation[c]);
  }
  WriteNpy(dir / formats::layout::kJointsFile, NpyArray::FromDoubles(joints, {T, J_out, 3}));
  WriteNpy(dir / formats::layout::kTrajectoryFile, NpyArray::FromDoubles(traj, {T, 3}));
  NpzArchive params;
  params["betas"] = NpyArray::FromDoubles(std::vector<double>(fit.betas.data(), fit.betas.data() + fit.betas.size()),
                                          {fit.betas.size()});
  params["pose"] = NpyArray::FromDoubles(pose, {T, J, 3});
  params["transl"] = NpyArray::FromDoubles(transl, {T, 3});
  params["scale"] = NpyArray::FromDoubles({T ? fit.frames[0].scale : 1.0}, {1});
  params["offsets"] = NpyArray::FromDoubles(Flatten(fit.offsets), {fit.offsets.rows(), 3});
  WriteNpz(dir / "params.npz", params);
  WriteJson(dir / "oracle_report.json", report);
}

// Stage 1's starting placements of frame 0: the shape stage's multi-start rigid alignment of the
// preset at the GT centroid, and the upright rest pose (the datasets' world is z up, the animals
// stand on z = 0: docs/conventions.md) at the GT centroid with its body axis (+x) along the GT's
// principal horizontal axis, either way, and across it, either way. A rigid alignment alone can
// pick a flipped or upside-down placement of a compact body (seen on the demo bear: feet up,
// 0.6 m joint errors); the articulated fit from each start decides.
std::vector<model::ModelParams> FirstFrameStarts(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                                 const MatX3d& target, bool with_scale) {
  model::ModelParams p = model::ModelParams::Zero(model);
  p.betas = betas;
  const Vec3d target_centre = target.colwise().mean().transpose();
  const Vec3d rest_centre = model::Forward(model, p).vertices.colwise().mean().transpose();
  p.translation = target_centre - rest_centre;
  const RigidAlignment align = AlignMultiStart(model::Forward(model, p).vertices, target, with_scale);
  std::vector<model::ModelParams> starts = {
      ApplySimilarityToParams(model, p, align.scale, align.rotation, align.translation)};
  const MatX3d centred = target.rowwise() - target_centre.transpose();
  const Eigen::Matrix2d cov = centred.leftCols(2).transpose() * centred.leftCols(2);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  const Eigen::Vector2d axis = eig.eigenvectors().col(1);  // largest eigenvalue
  const double heading = std::atan2(axis.y(), axis.x());
  for (int quarter = 0; quarter < 4; ++quarter) {
    const Mat3d Rz = Eigen::AngleAxisd(heading + quarter * M_PI / 2, Vec3d::UnitZ()).toRotationMatrix();
    starts.push_back(ApplySimilarityToParams(model, p, 1.0, Rz, target_centre - Rz * target_centre));
  }
  return starts;
}

Json StartNames(size_t count) {
  Json names = Json::array({"multi-start rigid alignment"});
  for (size_t k = 1; k < count; ++k)
    names.push_back(fmt::format("upright, heading = GT principal horizontal axis + {} deg", 90 * (k - 1)));
  return names;
}

}  // namespace

std::vector<MatX3d> ReadGtJoints(const formats::SequenceLayout& seq, int frames) {
  if (!fs::exists(seq.Joints())) return {};
  const NpyArray a = ReadNpy(seq.Joints());
  if (a.ndim() != 3 || a.shape[0] != frames || a.shape[2] != 3)
    throw FormatError(seq.Joints().string(), fmt::format("expected shape ({}, J, 3)", frames), "regenerate the sequence");
  const std::vector<double> v = a.ToDoubles();
  const int J = static_cast<int>(a.shape[1]);
  std::vector<MatX3d> out(frames, MatX3d(J, 3));
  for (int t = 0; t < frames; ++t)
    for (int k = 0; k < J; ++k)
      for (int c = 0; c < 3; ++c) out[t](k, c) = v[(static_cast<size_t>(t) * J + k) * 3 + c];
  return out;
}

// ---- The fit -----------------------------------------------------------------------------
OracleSequenceFit FitModelToPointSequence(const model::ArticulatedModel& model, const std::vector<MatX3d>& targets,
                                          const Eigen::VectorXd& init_betas, const OracleFitSettings& s) {
  const int T = static_cast<int>(targets.size());
  if (T == 0) throw ValueError("oracle fit", "the sequence has no frames", "give at least one GT mesh");
  std::vector<ChamferTarget> trees;
  trees.reserve(T);
  for (int t = 0; t < T; ++t) trees.emplace_back(targets[t]);  // CheckReferenceGeometry
  const bool fit_scale = model.units != "metres";
  OracleSequenceFit out;
  Json& rep = out.report;
  const auto t0 = std::chrono::steady_clock::now();

  // Stage 1: frame 0 from the preset at the GT centroid, multi-start rigid alignment, then β,
  // pose and translation. No priors: the ceiling is what the parameterisation can reach.
  ShapeFitOptions warm;
  warm.keep = s.warmup_keep;
  warm.beta_prior = warm.pose_prior = 0;
  warm.learning_rate = s.learning_rate;
  warm.translation_rate = s.translation_rate;
  warm.fit_scale = fit_scale;
  const std::vector<model::ModelParams> starts = FirstFrameStarts(model, init_betas, targets[0], fit_scale);
  warm.iterations = std::min(s.start_iterations, s.first_frame_iterations);
  int best = 0;
  std::vector<ShapeFitResult> tried;
  Json start_chamfers = Json::array();
  for (size_t k = 0; k < starts.size(); ++k) {
    tried.push_back(FitModelToPoints(model, starts[k], targets[0], warm));
    start_chamfers.push_back(tried.back().chamfer_after);
    if (tried.back().chamfer_after < tried[best].chamfer_after) best = static_cast<int>(k);
  }
  warm.iterations = s.first_frame_iterations - warm.iterations;
  const ShapeFitResult first = warm.iterations > 0 ? FitModelToPoints(model, tried[best].params, targets[0], warm) : tried[best];
  rep["first_frame"] = {{"starts", StartNames(starts.size())},
                        {"chamfer_after_start_iterations_m", start_chamfers},
                        {"chosen_start", best},
                        {"chamfer_fitted_m", first.chamfer_after}};

  // Stage 2: every later frame from the previous one, β fixed.
  out.frames.assign(T, first.params);
  warm.fit_betas = false;
  warm.iterations = s.frame_iterations;
  for (int t = 1; t < T; ++t) out.frames[t] = FitModelToPoints(model, out.frames[t - 1], targets[t], warm).params;
  rep["chamfer_per_frame_fit_m"] = MeanChamfer(model, out.frames, targets);

  // Stage 3: shared β and all frames jointly.
  JointLayout L{model.num_betas(), model.num_joints(), T};
  MatX3d offsets = MatX3d::Zero(model.num_vertices(), 3);
  Eigen::VectorXd x = JointAdam(model, trees, L, PackJoint(L, first.params.betas, out.frames), offsets, s, fit_scale);
  auto unpack = [&] {
    for (int t = 0; t < T; ++t) out.frames[t] = FrameFromJoint(L, x, t, offsets);
  };
  unpack();
  rep["chamfer_joint_fit_m"] = MeanChamfer(model, out.frames, targets);

  // Stage 4: shared rest-frame offsets, then the joint fit again with them fixed.
  if (s.offsets) {
    ArapOptions arap = s.arap;
    arap.use_view = false;
    offsets = PooledRestOffsets(model, out.frames, targets, arap);
    unpack();
    rep["chamfer_offsets_m"] = MeanChamfer(model, out.frames, targets);
    x = JointAdam(model, trees, L, x, offsets, s, fit_scale);
    unpack();
    rep["chamfer_offsets_refit_m"] = MeanChamfer(model, out.frames, targets);
    rep["max_offset_m"] = offsets.rowwise().norm().maxCoeff() * x(L.Scale());
  }
  out.betas = x.head(L.B);
  out.offsets = offsets;
  rep["iterations"] = {{"first_frame", s.first_frame_iterations}, {"per_frame", s.frame_iterations},
                       {"joint", s.joint_iterations}, {"joint_passes", s.offsets ? 2 : 1}};
  rep["seconds"] = Seconds(t0);
  return out;
}

Json CeilingResidualsByPart(const model::ArticulatedModel& model, const OracleSequenceFit& fit,
                            const std::vector<MatX3d>& targets, const std::vector<MatX3d>& gt_joints) {
  const std::vector<int> part = VertexParts(model);
  PartSums accuracy, completeness, joints;
  const auto pairs = model::AnimalJointMap(model.joint_names);
  for (size_t t = 0; t < fit.frames.size(); ++t) {
    const model::ModelOutput f = model::Forward(model, fit.frames[t]);
    const geometry::KdTree3 gt_tree(targets[t]), model_tree(f.vertices);
    for (int i = 0; i < f.vertices.rows(); ++i) {
      double d2 = 0;
      const Vec3d q = f.vertices.row(i).transpose();
      gt_tree.Nearest(q.data(), &d2);
      accuracy.Add(part[i], std::sqrt(d2));
    }
    for (int i = 0; i < targets[t].rows(); ++i) {
      double d2 = 0;
      const Vec3d q = targets[t].row(i).transpose();
      const int nearest = model_tree.Nearest(q.data(), &d2);
      completeness.Add(part[nearest], std::sqrt(d2));
    }
    if (t < gt_joints.size())
      for (auto [pred, gt] : pairs)
        if (gt < gt_joints[t].rows()) joints.Add(PartOfJoint(model, pred), (f.joints.row(pred) - gt_joints[t].row(gt)).norm());
  }
  Json j{{"model_to_gt_m", accuracy.ToJson()}, {"gt_to_model_m", completeness.ToJson()}};
  j["joint_error_world_m"] = gt_joints.empty() ? Json() : joints.ToJson();
  return j;
}

namespace {

// Mean world-frame distance (metres) of the regressed joints to the GT rig joints, by part and
// overall (the regressor's joints are in the GT's layout when their names are; else by name).
Json RegressedJointErrors(const model::ArticulatedModel& model, const OracleSequenceFit& fit, const JointWriter& writer,
                          const std::vector<MatX3d>& gt_joints) {
  PartSums parts;
  double sum = 0;
  int count = 0;
  for (size_t t = 0; t < fit.frames.size() && t < gt_joints.size(); ++t) {
    const model::ModelOutput f = model::Forward(model, fit.frames[t]);
    const MatX3d joints = writer.Joints(f.vertices, f.joints);
    for (int k = 0; k < joints.rows() && k < gt_joints[t].rows(); ++k) {
      const double d = (joints.row(k) - gt_joints[t].row(k)).norm();
      parts.Add(PartOfJoint(model, k), d);
      sum += d, ++count;
    }
  }
  Json j = parts.ToJson();
  j["all"] = count ? Json(sum / count) : Json();
  return j;
}

}  // namespace

// ---- The command ---------------------------------------------------------------------------
void OracleFitOptions::Check() const {
  if (dataset.empty() || !fs::is_directory(dataset))
    throw UsageError(dataset.string(), "DATASET must be an existing dataset folder", "see docs/formats/dataset.md");
  if (out.empty()) throw UsageError("", "--out PRED is required", "");
  if (split != formats::Split::kEval && split != formats::Split::kAblation && split != formats::Split::kAll)
    throw UsageError("--split", "must be eval, ablation or all (formats::ParseSplit)", "");
  if (samples < 100) throw UsageError("--samples", "must be >= 100", "");
  if (fit.first_frame_iterations < 0 || fit.start_iterations < 0 || fit.frame_iterations < 0 || fit.joint_iterations < 0)
    throw UsageError("--iterations", "iteration counts must be >= 0", "");
  if (fit.offsets && fit.arap.iterations < 1) throw UsageError("--arap-iterations", "must be >= 1 with --offsets", "");
  joints.Check();
}

std::string DefaultOracleMethodName(bool offsets) {
  return offsets ? "Model ceiling (oracle: fit to GT meshes, beta + pose + offsets)"
                 : "Model ceiling (oracle: fit to GT meshes, beta + pose)";
}

void RunOracleFit(const OracleFitOptions& o) {
  o.Check();
  const formats::DatasetManifest dm = formats::ReadDatasetManifest(o.dataset);
  const std::vector<formats::DatasetSequence> seqs = SelectSequences(o, dm);
  // Every GT mesh is read (and sampled) before anything is fitted or written: a missing or bad
  // mesh anywhere stops the run with one error naming the file and leaves PRED untouched.
  std::vector<std::vector<MatX3d>> targets, gt_joints;
  for (const auto& s : seqs) {
    const formats::SequenceLayout seq = formats::SequenceAt(o.dataset, s.name);
    targets.push_back(ReadGtSurfaceSamples(seq, s.name, s.num_frames, o.samples));
    gt_joints.push_back(ReadGtJoints(seq, s.num_frames));
  }
  const model::ArticulatedModel model = o.model.empty() ? model::BuildQuadrupedModel() : model::LoadModel(o.model);
  const JointWriter joint_writer(model, o.model.empty(), o.joints);
  fs::create_directories(o.out);
  // A stale manifest would make a failed run look finished: it is written again last.
  fs::remove(o.out / formats::layout::kManifestFile);
  LogInfo("oracle-fit: DIAGNOSTIC ceiling, reads the GT meshes of {} ({} sequences)", o.dataset.string(), seqs.size());
  Progress progress("oracle-fit", seqs.size(), "seq");
  std::vector<std::string> written;
  for (size_t k = 0; k < seqs.size(); ++k) {
    const formats::DatasetSequence& s = seqs[k];
    std::string shape_source;
    const Eigen::VectorXd betas = InitialBetas(model, o.preset, s.species, Eigen::VectorXd(), &shape_source);
    const OracleSequenceFit fit = FitModelToPointSequence(model, targets[k], betas, o.fit);
    Json report = fit.report;
    report["sequence"] = s.name;
    report["initial_shape"] = shape_source;
    report["gt_samples_per_frame"] = o.samples;
    report["residuals_by_part"] = CeilingResidualsByPart(model, fit, targets[k], gt_joints[k]);
    if (joint_writer.uses_regressor() && !gt_joints[k].empty())
      report["regressed_joint_error_world_m"] = RegressedJointErrors(model, fit, joint_writer, gt_joints[k]);
    LogInfo("{}: Chamfer (vertices ↔ GT samples) per-frame fit {:.4f} → joint {:.4f}{} m", s.name,
            report["chamfer_per_frame_fit_m"].get<double>(), report["chamfer_joint_fit_m"].get<double>(),
            o.fit.offsets ? fmt::format(" → offsets {:.4f}", report["chamfer_offsets_refit_m"].get<double>()) : "");
    WriteDirectoryAtomic(o.out / s.name, false, [&](const fs::path& dir) { WriteOracleSequence(dir, model, joint_writer, fit, report); });
    written.push_back(s.name);
    progress.Advance();
  }
  progress.Finish();

  const Json options{{"oracle", true},
                     {"reads", "the dataset's GT world meshes (DATASET/<seq>/mesh/*.ply) and GT joints (report only)"},
                     {"dataset", o.dataset.string()},
                     {"offsets", o.fit.offsets},
                     {"samples", o.samples},
                     {"first_frame_iterations", o.fit.first_frame_iterations},
                     {"start_iterations", o.fit.start_iterations},
                     {"frame_iterations", o.fit.frame_iterations},
                     {"joint_iterations", o.fit.joint_iterations},
                     {"arap_iterations", o.fit.offsets ? o.fit.arap.iterations : 0},
                     {"model", o.model.empty() ? std::string("built-in quadruped") : o.model.string()},
                     {"model_source", model.source},
                     {"preset", o.preset.ToString()},
                     {"joints", joint_writer.Describe()}};
  formats::PredictionManifestFields fields = ReconManifestFields(model, joint_writer);
  fields.method = o.method_name.empty() ? DefaultOracleMethodName(o.fit.offsets) : o.method_name;
  // It saw the GT meshes, which carry everything the GT masks, depth and placement do.
  fields.uses_gt_cameras = true;
  fields.uses_gt_masks = true;
  fields.uses_gt_depth = true;
  formats::RecordDataset(o.dataset, &fields);
  fields.appearance = "none";
  fields.sequences = written;
  fields.extra["uses_gt_meshes"] = true;
  fields.extra["diagnostic"] =
      "ORACLE, not a method: the model fitted directly to the ground-truth world meshes (the model ceiling, "
      "paw4d-recon oracle-fit); its scores bound what a fit of this model can reach";
  formats::WritePredictionManifest(o.out, "paw4d-recon", options, fields);
  LogInfo("wrote {} (oracle ceiling, {} sequences)", (o.out / formats::layout::kManifestFile).string(), written.size());
}

}  // namespace paw4d::recon
