// The joint map of the built-in quadruped against the built-in animals' rigs (model/joint_map.h).
#include "model/joint_map.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "dataset_gen/animal_rig.h"
#include "geometry/similarity.h"
#include "core/npy.h"
#include "model/model.h"
#include "reconstruct/pipeline.h"
#include "tests/reconstruct/toy_dataset.h"
#include "tests/test_util.h"

namespace paw4d::recon {
namespace {

MatX3d Rows(const MatX3d& m, const std::vector<int>& ids) {
  MatX3d out(ids.size(), 3);
  for (size_t i = 0; i < ids.size(); ++i) out.row(i) = m.row(ids[i]);
  return out;
}

TEST(JointMapTest, PairsJointsByNameExceptTheOnesDefinedElsewhere) {
  const model::ArticulatedModel m = model::BuildQuadrupedModel();
  const auto pairs = model::AnimalJointMap(m.joint_names);
  ASSERT_EQ(pairs.size(), 32u);
  for (auto [p, g] : pairs) {
    EXPECT_EQ(p, g);  // same layout
    for (const std::string& name : model::JointsNotInTheAnimalMap()) EXPECT_NE(m.joint_names[p], name);
  }
  // Names, not indices: a model with its joints in another order maps by name.
  std::vector<std::string> shuffled = m.joint_names;
  std::reverse(shuffled.begin(), shuffled.end());
  for (auto [p, g] : model::AnimalJointMap(shuffled)) EXPECT_EQ(shuffled[p], model::Smal35JointNames()[g]);
  EXPECT_TRUE(model::AnimalJointMap({"joint_0", "joint_1"}).empty());
}

// The rest skeleton of the model (species preset) aligned with a similarity onto the animal's
// rest skeleton on the mapped joints. The mapped joints differ by the proportions of the preset
// and the animal (measured 7.6–9.0 % of the animal's shoulder height H on average); each excluded joint is
// defined elsewhere on the rig and lies more than 12 % of H and 1.5× that mean away (13–30 %), on every species: so the map
// says something true of the rigs, and a new rig definition that moves a joint fails here.
TEST(JointMapTest, MappedJointsAgreeOnEverySpeciesRestSkeleton) {
  const model::ArticulatedModel m = model::BuildQuadrupedModel();
  const auto pairs = model::AnimalJointMap(m.joint_names);
  std::vector<int> pred_ids, gt_ids;
  for (auto [p, g] : pairs) pred_ids.push_back(p), gt_ids.push_back(g);
  for (gen::Species species : gen::AllSpecies()) {
    for (uint64_t seed : {1u, 7u}) {
      const gen::Animal animal = gen::BuildAnimal(species, seed, 0, gen::AnimalBuildOptions{2000});
      model::ModelParams params = model::ModelParams::Zero(m);
      params.betas = m.Preset(gen::SpeciesName(species));
      const MatX3d model_joints = model::Forward(m, params).joints;
      const geometry::Similarity s =
          geometry::Umeyama(Rows(model_joints, pred_ids), Rows(animal.rest_joints, gt_ids), geometry::AlignMode::kSim3);
      const double h = animal.sizes.shoulder_height;
      auto error = [&](int joint) {  // same index on both sides (SMAL-35 layout)
        return (s.Apply(Vec3d(model_joints.row(joint).transpose())) - animal.rest_joints.row(joint).transpose()).norm() / h;
      };
      double mean = 0;
      for (int p : pred_ids) mean += error(p) / pred_ids.size();
      std::printf("%-6s seed %d: mapped joints %.3f H on average;", gen::SpeciesName(species), static_cast<int>(seed), mean);
      EXPECT_LT(mean, 0.10) << gen::SpeciesName(species);
      for (const std::string& name : model::JointsNotInTheAnimalMap()) {
        std::printf(" %s %.3f H", name.c_str(), error(m.JointIndex(name)));
        EXPECT_GT(error(m.JointIndex(name)), std::max(0.12, 1.5 * mean)) << gen::SpeciesName(species) << " " << name;
      }
      std::printf("\n");
    }
  }
}

// paw4d-recon with the built-in quadruped and --joints map writes the map into the prediction
// manifest, in the form paw4d-eval reads (joint_layout "custom" + joint_map,
// docs/formats/prediction.md); by default it writes the regressed rig joints in the dataset's
// layout (joint_layout "smal35", 35 joints, docs/reconstruction.md "Joints").
TEST(JointMapTest, PredictionsOfTheBuiltinModelCarryTheMap) {
  paw4d::testing::TempDir dir;
  testing::WriteToyDataset(dir / "data", dir / "toy.npz", 3, 48);
  RunOptions o;
  o.all = dir / "data";
  o.out = dir / "pred";
  o.iterations = 0;
  o.fit_size = 48;
  o.no_reference_shape = o.no_rsc = true;
  ASSERT_EQ(RunRecon(o), 0);
  const Json regressed = ReadJson(dir / "pred" / "manifest.json");
  EXPECT_EQ(regressed["joint_layout"], "smal35");
  EXPECT_FALSE(regressed.contains("joint_map"));
  EXPECT_EQ(regressed["joint_source"]["joints"], "regressor");
  const std::string seq = regressed["sequences"][0].get<std::string>();
  const NpyArray regressed_joints = ReadNpy(dir / "pred" / seq / "joints.npy");
  EXPECT_EQ(regressed_joints.shape[1], 35);
  const std::vector<double> regressed_traj = ReadNpy(dir / "pred" / seq / "trajectory.npy").ToDoubles();
  o.joints.source = JointSource::kMap;  // another configuration: the sequence is redone
  ASSERT_EQ(RunRecon(o), 0);
  // The trajectory does not depend on the joint source: both runs write the model's own root
  // joint (joint 0 of the map run's joints.npy, the model's joints), not the regressed root.
  const std::vector<double> map_traj = ReadNpy(dir / "pred" / seq / "trajectory.npy").ToDoubles();
  const NpyArray map_joints = ReadNpy(dir / "pred" / seq / "joints.npy");
  const std::vector<double> mj = map_joints.ToDoubles(), rj = regressed_joints.ToDoubles();
  const int64_t frames = map_joints.shape[0], nj_map = map_joints.shape[1];
  ASSERT_EQ(map_traj.size(), static_cast<size_t>(3 * frames));
  ASSERT_EQ(regressed_traj.size(), map_traj.size());
  for (int64_t t = 0; t < frames; ++t) {
    Vec3d regressed_root, model_root;
    for (int c = 0; c < 3; ++c) {
      EXPECT_EQ(regressed_traj[3 * t + c], map_traj[3 * t + c]) << t;
      EXPECT_NEAR(map_traj[3 * t + c], mj[(t * nj_map) * 3 + c], 1e-6) << t;  // joints.npy is float32
      regressed_root[c] = rj[(t * 35) * 3 + c];
      model_root[c] = map_traj[3 * t + c];
    }
    EXPECT_GT((regressed_root - model_root).norm(), 1e-3) << "the regressed root is another point of the body";
  }
  const Json manifest = ReadJson(dir / "pred" / "manifest.json");
  EXPECT_EQ(manifest["joint_source"]["joints"], "map");
  EXPECT_EQ(manifest["joint_layout"], "custom");
  ASSERT_EQ(manifest["joint_map"].size(), 32u);
  for (const auto& pair : manifest["joint_map"]) EXPECT_EQ(pair[0], pair[1]);
  EXPECT_NE(manifest["joint_map_source"].get<std::string>().find("mouth"), std::string::npos);
}

}  // namespace
}  // namespace paw4d::recon
