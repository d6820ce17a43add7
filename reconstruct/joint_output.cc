// The joints paw4d-recon writes (see joint_output.h).
#include "reconstruct/joint_output.h"

#include <algorithm>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "core/errors.h"
#include "core/log.h"
#include "model/joint_map.h"

namespace paw4d::recon {

JointSource ParseJointSource(const std::string& name) {
  if (name == "regressor") return JointSource::kRegressor;
  if (name == "map") return JointSource::kMap;
  throw UsageError("--joints", fmt::format("'{}' is not regressor or map", name), "");
}

const char* JointSourceName(JointSource source) { return source == JointSource::kRegressor ? "regressor" : "map"; }

void JointOutputOptions::Check() const {
  if (source != JointSource::kRegressor && source != JointSource::kMap)
    throw UsageError("--joints", "must be regressor or map", "");
  if (!regressor.empty() && source != JointSource::kRegressor)
    throw UsageError("--joint-regressor", "only with --joints regressor", "drop --joint-regressor or --joints map");
  if (!regressor.empty() && !fs::is_regular_file(regressor))
    throw UsageError(regressor.string(), "--joint-regressor must be an existing paw4d.joint_regressor file",
                     "see docs/formats/joint_regressor.md");
}

JointWriter::JointWriter(const model::ArticulatedModel& model, bool builtin_model, const JointOutputOptions& o) {
  o.Check();
  source_ = o.source;
  if (source_ != JointSource::kRegressor) return;
  if (!o.regressor.empty()) {
    regressor_ = model::ReadJointRegressor(o.regressor);
    regressor_name_ = o.regressor.string();
  } else if (builtin_model) {
    regressor_ = model::BuiltinJointRegressor();
    regressor_name_ = model::kBuiltinJointRegressorName;
  } else {
    source_ = JointSource::kMap;
    note_ = "no joint regressor for this --model (the shipped one is the built-in quadruped's): its own joints with the "
            "name map; give --joint-regressor FILE (paw4d-recon fit-joint-regressor) for the rigs' joints";
    LogWarning("{}", note_);
    return;
  }
  model::RequireMatchingMesh(regressor_, model, regressor_name_);
}

Vec3d TrajectoryPoint(const MatX3d& model_joints) {
  PAW4D_CHECK(model_joints.rows() > 0, "a model without joints has no root");
  return model_joints.row(0).transpose();
}

MatX3d JointWriter::Joints(const MatX3d& vertices, const MatX3d& model_joints) const {
  return source_ == JointSource::kRegressor ? regressor_.Apply(vertices) : model_joints;
}

void JointWriter::SetManifestFields(const model::ArticulatedModel& model, formats::PredictionManifestFields* fields) const {
  const std::vector<std::string>& rig = model::Smal35JointNames();  // the built-in animals' joints.npy
  if (source_ == JointSource::kRegressor) {
    fields->joint_names = regressor_.JointNames();
    if (fields->joint_names == rig) {
      fields->joint_layout = "smal35";  // the dataset's layout: the evaluator pairs joint k with joint k
    } else {
      std::vector<std::pair<int, int>> pairs;
      for (int p = 0; p < regressor_.num_joints(); ++p) {
        const auto it = std::find(rig.begin(), rig.end(), fields->joint_names[p]);
        if (it != rig.end()) pairs.emplace_back(p, static_cast<int>(it - rig.begin()));
      }
      if (pairs.size() >= 3) fields->joint_layout = "custom", fields->joint_map = pairs;
    }
    fields->extra["joint_source"] = Describe();
    return;
  }
  // The model's own joints: the map of the SMAL-35 joints onto the built-in animals' rigs, which
  // leaves out the joints the animals define elsewhere.
  fields->joint_names = model.joint_names;
  const auto joint_pairs = model::AnimalJointMap(model.joint_names);
  if (joint_pairs.size() >= 3) {
    fields->joint_layout = "custom";
    fields->joint_map = joint_pairs;
    fields->extra["joint_map_source"] = "SMAL-35 joints onto the PAW4D built-in animals' rigs (all by name except " +
                                        fmt::format("{}", fmt::join(model::JointsNotInTheAnimalMap(), ", ")) + ")";
  }
  fields->extra["joint_source"] = Describe();
}

Json JointWriter::Describe() const {
  if (source_ == JointSource::kMap) {
    Json j{{"joints", "map"}, {"what", "the model's own joints (LBS skeleton), paired with the rig joints by name"}};
    if (!note_.empty()) j["note"] = note_;
    return j;
  }
  Json j{{"joints", "regressor"},
         {"regressor", regressor_name_},
         {"what", regressor_.target},
         {"method", "sparse convex combinations of the model's mesh vertices (model/joint_regressor.h)"}};
  for (const char* key : {"dataset_seed", "sequences", "frames", "tool_git"})
    if (regressor_.training.contains(key)) j["training_" + std::string(key)] = regressor_.training[key];
  return j;
}

}  // namespace paw4d::recon
