#pragma once
// Which joints paw4d-recon writes into a prediction (`run` and `oracle-fit`; docs/reconstruction.md,
// "Joints"): by default the built-in animals' rig joints regressed from the model's mesh by the
// learned joint regressor (model/joint_regressor.h), in the dataset's joint layout (SMAL-35 names
// and order: `joint_layout: "smal35"`, no map needed); `--joints map`: the model's own joints,
// paired with the rigs' by name (model/joint_map.h, `joint_layout: "custom"`), the comparison.
// The trajectory (trajectory.npy) is the model's own root joint in both cases (TrajectoryPoint).
#include <string>

#include "core/fs.h"
#include "core/json_io.h"
#include "core/types.h"
#include "formats/prediction.h"
#include "model/joint_regressor.h"
#include "model/model.h"

namespace paw4d::recon {

enum class JointSource { kRegressor, kMap };
JointSource ParseJointSource(const std::string& name);  // "regressor" | "map"; UsageError otherwise
const char* JointSourceName(JointSource source);

struct JointOutputOptions {
  JointSource source = JointSource::kRegressor;
  fs::path regressor;  // --joint-regressor: a paw4d.joint_regressor file; empty = the shipped one
                       // of the built-in quadruped
  void Check() const;  // UsageError naming the option
};

// The joints of one run, resolved once for its model. With kRegressor: the regressor of
// --joint-regressor (refused unless learned for this model's mesh), else the shipped one when the
// model is the built-in quadruped (refused when its mesh changed: a test pins that it matches),
// else, for another --model without a regressor, the model's own joints with the map and a
// warning (recorded in the manifest's joint_source).
// The trajectory point paw4d-recon writes per frame (trajectory.npy, which paw4d-eval compares
// with the GT rig's joint 0, `trajectory_point: "root_joint"`): the model's own root joint (joint 0
// of its LBS skeleton, row 0 of `model_joints`, world), whatever `--joints` writes into joints.npy.
// It moves rigidly with the fitted global placement (R_g, t). The regressed root is a convex
// combination of hip, belly and thigh vertices whose positions follow the fitted leg pose, which
// the silhouette fit gets wrong; on the issue-17 dev set it scored 0.0117 m against 0.0101 m for
// the model's root joint, same fits (docs/reconstruction.md, "Trajectory point").
Vec3d TrajectoryPoint(const MatX3d& model_joints);
inline constexpr const char* kTrajectorySourceText =
    "the model's own root joint (joint 0 of its LBS skeleton), whatever joint_source says";

class JointWriter {
 public:
  JointWriter(const model::ArticulatedModel& model, bool builtin_model, const JointOutputOptions& options);

  // The joints to write for one posed body: `vertices` (V×3) and the model's joints (J×3) in
  // the same frame (world); the result is in that frame.
  MatX3d Joints(const MatX3d& vertices, const MatX3d& model_joints) const;
  // joint_layout, joint_names, joint_map and extra["joint_source"] of the prediction manifest.
  void SetManifestFields(const model::ArticulatedModel& model, formats::PredictionManifestFields* fields) const;
  // What the run used ({"joints": "regressor"|"map", "regressor": file, ...}) for options / logs.
  Json Describe() const;
  bool uses_regressor() const { return source_ == JointSource::kRegressor; }

 private:
  JointSource source_ = JointSource::kMap;
  model::JointRegressor regressor_;
  std::string regressor_name_;  // file or the shipped name
  std::string note_;            // why the map was used although the regressor was asked for
};

}  // namespace paw4d::recon
