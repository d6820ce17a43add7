#pragma once
// The joint map between a SMAL-35 layout model (the built-in quadruped, SMAL itself) and the
// built-in procedural animals' rigs (docs/animals.md), for PA-MPJPE on the built-in data
// (docs/metrics.md, "PA-MPJPE"). Both use the 35 SMAL joint names and parents, and every joint
// means the same anatomical point except three: `mouth` (the model's, and SMAL's, is the jaw
// hinge, a few centimetres in front of the head joint; the animals' sits on the jaw three quarters
// of the way to the snout tip) and `left_front_leg1` / `right_front_leg1` (the animals' are the
// scapula tops on the spine line, a SMAL model's the shoulder joints). The map pairs every joint
// by name except those three (JointsNotInTheAnimalMap); it is verified against
// the rest skeletons of every species in tests/reconstruct/joint_map_test.cc. It lives in model/
// (not reconstruct/) because the generator's simulated pose prior (dataset_gen/prior_pose.h) fits
// the model to the animals' joints through it, and dataset_gen may not depend on reconstruct/.
#include <string>
#include <utility>
#include <vector>

namespace paw4d::model {

// Joint names of the SMAL-35 layout that the built-in animals do not define like SMAL.
const std::vector<std::string>& JointsNotInTheAnimalMap();

// (prediction joint index, dataset joint index) pairs for a model with `model_joint_names`
// against the built-in animals (SMAL-35 names): every joint whose name is in both, minus
// JointsNotInTheAnimalMap(). Empty when the model has none of the SMAL-35 names.
std::vector<std::pair<int, int>> AnimalJointMap(const std::vector<std::string>& model_joint_names);

}  // namespace paw4d::model
