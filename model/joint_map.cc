#include "model/joint_map.h"

#include <algorithm>

#include "model/model.h"

namespace paw4d::model {

const std::vector<std::string>& JointsNotInTheAnimalMap() {
  static const std::vector<std::string> kNames = {"left_front_leg1", "right_front_leg1", "mouth"};
  return kNames;
}

std::vector<std::pair<int, int>> AnimalJointMap(const std::vector<std::string>& model_joint_names) {
  const std::vector<std::string>& animal = Smal35JointNames();  // the animals' rig (animal_rig.h)
  const auto& excluded = JointsNotInTheAnimalMap();
  std::vector<std::pair<int, int>> pairs;
  for (int p = 0; p < static_cast<int>(model_joint_names.size()); ++p) {
    const std::string& name = model_joint_names[p];
    if (std::find(excluded.begin(), excluded.end(), name) != excluded.end()) continue;
    const auto it = std::find(animal.begin(), animal.end(), name);
    if (it != animal.end()) pairs.emplace_back(p, static_cast<int>(it - animal.begin()));
  }
  return pairs;
}

}  // namespace paw4d::model
