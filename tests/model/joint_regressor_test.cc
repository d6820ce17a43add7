// The learned joint regressor (model/joint_regressor.h): convexity and Sim(3) equivariance, the
// NNLS solver, recovery of a planted regressor, the file format, and the shipped regressor of
// the built-in quadruped.
#include "model/joint_regressor.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <set>

#include <Eigen/Geometry>

#include "core/errors.h"
#include "core/json_io.h"
#include "tests/model/random_model.h"
#include "tests/test_util.h"

namespace paw4d::model {
namespace {

// A random convex regressor over `nv` vertices: each joint 1–6 distinct vertices, weights > 0.
JointRegressor RandomConvexRegressor(const ArticulatedModel& m, int joints, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> count(1, 6), vertex(0, m.num_vertices() - 1);
  std::uniform_real_distribution<double> weight(0.05, 1.0);
  JointRegressor r;
  r.mesh = FingerprintOf(m);
  r.model_source = "random test model";
  r.target = "planted joints";
  for (int j = 0; j < joints; ++j) {
    RegressedJoint rj;
    rj.name = "joint_" + std::to_string(j);
    std::set<int> ids;
    const int n = count(rng);
    while (static_cast<int>(ids.size()) < n) ids.insert(vertex(rng));
    double sum = 0;
    for (int v : ids) rj.vertices.push_back(v), rj.weights.push_back(weight(rng)), sum += rj.weights.back();
    for (double& w : rj.weights) w /= sum;
    r.joints.push_back(rj);
  }
  return r;
}

MatX3d RandomVertices(int nv, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  MatX3d v(nv, 3);
  for (int i = 0; i < nv; ++i) v.row(i) << u(*rng), u(*rng), u(*rng);
  return v;
}

TEST(JointRegressorTest, ConvexWeightsMoveExactlyWithAnySimilarityOfTheMesh) {
  const ArticulatedModel m = testing::RandomModel(60);
  const JointRegressor r = RandomConvexRegressor(m, 9, 3);
  ASSERT_NO_THROW(CheckJointRegressor(r, "test"));
  std::mt19937 rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const MatX3d v = RandomVertices(60, &rng);
    const Eigen::Quaterniond q = Eigen::Quaterniond::UnitRandom();
    const double s = 0.3 + trial;
    const Vec3d t(5.0 * trial, -2.0, 40.0);
    const Mat3d R = q.toRotationMatrix();
    const MatX3d moved = ((s * (v * R.transpose())).rowwise() + t.transpose()).eval();
    const MatX3d expected = ((s * (r.Apply(v) * R.transpose())).rowwise() + t.transpose()).eval();
    EXPECT_LT((r.Apply(moved) - expected).cwiseAbs().maxCoeff(), 1e-12 * (1 + t.norm()));
  }
  // Not convex (weights summing to 1.2): a translation of the mesh moves the joint by 1.2 t.
  JointRegressor scaled = r;
  for (double& w : scaled.joints[0].weights) w *= 1.2;
  EXPECT_THROW(CheckJointRegressor(scaled, "test"), ValueError);
  const MatX3d v = RandomVertices(60, &rng);
  const Vec3d t(1, 0, 0);
  const Vec3d moved_by = scaled.Apply((v.rowwise() + t.transpose()).eval()).row(0) - scaled.Apply(v).row(0);
  EXPECT_NEAR(moved_by.x(), 1.2, 1e-12);
}

// The Karush–Kuhn–Tucker conditions of argmin_{x ≥ 0} ‖Ax − b‖ on random problems: x ≥ 0, the
// gradient Aᵀ(Ax − b) zero on the support and ≥ 0 off it.
TEST(JointRegressorTest, NonNegativeLeastSquaresSatisfiesTheKktConditions) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  for (int trial = 0; trial < 20; ++trial) {
    const int rows = 10 + 7 * trial, cols = 4 + 3 * trial;
    Eigen::MatrixXd A(rows, cols);
    Eigen::VectorXd b(rows);
    for (int r = 0; r < rows; ++r) {
      b[r] = n01(rng);
      for (int c = 0; c < cols; ++c) A(r, c) = n01(rng);
    }
    const Eigen::VectorXd x = NonNegativeLeastSquares(A, b);
    const Eigen::VectorXd g = A.transpose() * (A * x - b);
    int active = 0;
    for (int c = 0; c < cols; ++c) {
      ASSERT_GE(x[c], 0.0);
      if (x[c] > 0) {
        EXPECT_NEAR(g[c], 0.0, 1e-9) << trial << " " << c;
        ++active;
      } else {
        EXPECT_GE(g[c], -1e-9) << trial << " " << c;
      }
    }
    EXPECT_GT(active, 0);
    EXPECT_LT(active, cols);  // random b: some constraints bind (a real test of the active set)
  }
}

// Training frames whose joints ARE a sparse convex combination of the vertices: the fit recovers
// the planted weights (support K = all vertices, no ridge) to 1e-6.
TEST(JointRegressorTest, FitRecoversAPlantedSparseConvexRegressor) {
  const ArticulatedModel m = testing::RandomModel(50);
  const JointRegressor planted = RandomConvexRegressor(m, 7, 21);
  std::mt19937 rng(8);
  std::vector<JointTrainingFrame> frames;
  for (int f = 0; f < 30; ++f) {
    const MatX3d v = RandomVertices(50, &rng);
    frames.push_back({v, planted.Apply(v)});
  }
  const JointRegressor fitted = FitJointRegressor(m, frames, planted.JointNames(), {50, 0.0});
  ASSERT_EQ(fitted.num_joints(), planted.num_joints());
  for (int j = 0; j < planted.num_joints(); ++j) {
    Eigen::VectorXd a = Eigen::VectorXd::Zero(50), b = a;
    for (size_t k = 0; k < planted.joints[j].vertices.size(); ++k) a[planted.joints[j].vertices[k]] = planted.joints[j].weights[k];
    for (size_t k = 0; k < fitted.joints[j].vertices.size(); ++k) b[fitted.joints[j].vertices[k]] = fitted.joints[j].weights[k];
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-6) << "joint " << j;
    EXPECT_EQ(fitted.joints[j].vertices, planted.joints[j].vertices) << "joint " << j;
  }
  EXPECT_LT(MeanJointError(fitted, frames), 1e-9);
  EXPECT_EQ(fitted.mesh, FingerprintOf(m));
}

// The candidates of a joint are the vertices nearest to it on average over the frames.
TEST(JointRegressorTest, CandidatesAreTheVerticesNearestOnAverage) {
  MatX3d v(5, 3);
  v << 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0, 4, 0, 0;
  MatX3d near_2(1, 3), near_4(1, 3);
  near_2 << 2.1, 0, 0;
  near_4 << 3.6, 0, 0;
  // Frame 1 puts the joint near vertex 2, frame 2 near vertex 4: on average (2.85) 3 then 2 then 4.
  EXPECT_EQ(CandidateVertices({{v, near_2}, {v, near_4}}, 0, 3), (std::vector<int>{2, 3, 4}));
  EXPECT_EQ(CandidateVertices({{v, near_2}, {v, near_4}}, 0, 1), (std::vector<int>{3}));
  EXPECT_EQ(CandidateVertices({{v, near_2}}, 0, 99).size(), 5u);
}

TEST(JointRegressorTest, FileRoundTripKeepsEverything) {
  paw4d::testing::TempDir dir;
  const ArticulatedModel m = testing::RandomModel(40);
  JointRegressor r = RandomConvexRegressor(m, 5, 4);
  r.training = {{"dataset_seed", "dev-seed"}, {"frames", 12}};
  r.options = {{"support", 16}};
  WriteJointRegressor(dir / "r.json", r, "test-tool");
  const JointRegressor back = ReadJointRegressor(dir / "r.json");
  EXPECT_EQ(back.mesh, r.mesh);
  EXPECT_EQ(back.model_source, r.model_source);
  EXPECT_EQ(back.target, r.target);
  EXPECT_EQ(back.training, r.training);
  EXPECT_EQ(back.options, r.options);
  ASSERT_EQ(back.num_joints(), r.num_joints());
  for (int j = 0; j < r.num_joints(); ++j) {
    EXPECT_EQ(back.joints[j].name, r.joints[j].name);
    EXPECT_EQ(back.joints[j].vertices, r.joints[j].vertices);
    EXPECT_EQ(back.joints[j].weights, r.joints[j].weights);  // full round-trip precision
  }
  const Json j = ReadJson(dir / "r.json");
  EXPECT_EQ(j["format"], "paw4d.joint_regressor");
  EXPECT_EQ(j["tool"]["name"], "test-tool");
}

// Every bad file: one FormatError line naming the file and the problem, with what to do.
TEST(JointRegressorTest, BadFilesAreOneClearError) {
  paw4d::testing::TempDir dir;
  const ArticulatedModel m = testing::RandomModel(40);
  WriteJointRegressor(dir / "good.json", RandomConvexRegressor(m, 3, 9), "test");
  const Json good = ReadJson(dir / "good.json");
  auto expect_refused = [&](const std::string& name, const std::function<void(Json*)>& edit, const std::string& needle) {
    Json bad = good;
    edit(&bad);
    const fs::path file = dir / (name + ".json");
    WriteJson(file, bad);
    try {
      ReadJointRegressor(file);
      ADD_FAILURE() << name << ": accepted";
    } catch (const FormatError& e) {
      const std::string line = e.OneLine();
      EXPECT_NE(line.find(file.string()), std::string::npos) << line;
      EXPECT_NE(line.find(needle), std::string::npos) << name << ": " << line;
      EXPECT_EQ(line.find('\n'), std::string::npos) << line;
      EXPECT_FALSE(e.hint().empty()) << line;
    }
  };
  expect_refused("format", [](Json* j) { (*j)["format"] = "paw4d.model"; }, "paw4d.joint_regressor");
  expect_refused("major", [](Json* j) { (*j)["format_version"] = "2.0.0"; }, "2.0.0");
  expect_refused("sum", [](Json* j) { (*j)["joints"][1]["weights"][0] = 5.0; }, "joints[1].weights sum");
  expect_refused("negative", [](Json* j) { (*j)["joints"][0]["weights"][0] = -0.5; }, "joints[0].weights[0]");
  expect_refused("range", [](Json* j) { (*j)["joints"][2]["vertices"][0] = 40; }, "joints[2].vertices[0] = 40");
  expect_refused("lengths", [](Json* j) { (*j)["joints"][0]["vertices"].push_back(1); }, "joints[0]");
  expect_refused("fingerprint", [](Json* j) { (*j)["model"].erase("topology_sha256"); }, "topology_sha256");
  expect_refused("joints", [](Json* j) { j->erase("joints"); }, "joints");
  expect_refused("empty", [](Json* j) { (*j)["joints"] = Json::array(); }, "no joints");
  WriteFileAtomic(dir / "syntax.json", "{\"format\": ");
  EXPECT_THROW(ReadJointRegressor(dir / "syntax.json"), FormatError);
}

// A regressor is refused for a mesh that is not the one it was learned for: another vertex
// count, other faces, or moved rest vertices; the message says to refit it.
TEST(JointRegressorTest, AnotherModelMeshIsRefused) {
  const ArticulatedModel m = testing::RandomModel(40);
  const JointRegressor r = RandomConvexRegressor(m, 3, 2);
  EXPECT_NO_THROW(RequireMatchingMesh(r, m, "r.json"));
  ArticulatedModel moved = m;
  moved.v_template(7, 1) += 1e-3;
  ArticulatedModel flipped = m;
  std::swap(flipped.faces(0, 1), flipped.faces(0, 2));
  const ArticulatedModel bigger = testing::RandomModel(41);
  for (const ArticulatedModel* other : std::vector<const ArticulatedModel*>{&moved, &flipped, &bigger}) {
    try {
      RequireMatchingMesh(r, *other, "r.json");
      ADD_FAILURE() << "accepted";
    } catch (const FormatError& e) {
      EXPECT_EQ(e.file(), "r.json");
      EXPECT_NE(e.problem().find("another model mesh"), std::string::npos) << e.OneLine();
      EXPECT_NE(e.hint().find("refit"), std::string::npos) << e.OneLine();
    }
  }
  // Last-bit noise below the fingerprint's 10 µm unit is the same mesh.
  ArticulatedModel noisy = m;
  noisy.v_template(3, 0) = std::nextafter(noisy.v_template(3, 0), 10.0);
  EXPECT_NO_THROW(RequireMatchingMesh(r, noisy, "r.json"));
  EXPECT_THROW(r.Apply(MatX3d::Zero(41, 3)), ValueError);
}

// The shipped regressor (model/data/quadruped_joint_regressor.json) is the built-in quadruped's:
// a change of the model's mesh (meshing, template, topology) fails here, not silently in the
// joints of every prediction. Refit it then (docs/reconstruction.md, "Joints").
TEST(JointRegressorTest, TheShippedRegressorMatchesTheBuiltinModel) {
  const ArticulatedModel m = BuildQuadrupedModel();
  const JointRegressor& r = BuiltinJointRegressor();
  EXPECT_NO_THROW(RequireMatchingMesh(r, m, kBuiltinJointRegressorName));
  EXPECT_EQ(r.JointNames(), Smal35JointNames());  // the built-in animals' joints.npy layout
  EXPECT_NO_THROW(CheckJointRegressor(r, kBuiltinJointRegressorName));
  EXPECT_TRUE(r.training.contains("dataset_seed"));
  EXPECT_GT(r.training.value("frames", 0), 100);
  // Regressed joints of the rest model lie near the model's own skeleton (the rigs' joints are
  // the same anatomical points up to the differences of docs/metrics.md): within 0.25 m each,
  // and the root within 0.15 m.
  const MatX3d joints = r.Apply(Forward(m, ModelParams::Zero(m)).vertices);
  const MatX3d own = Forward(m, ModelParams::Zero(m)).joints;
  EXPECT_LT((joints - own).rowwise().norm().maxCoeff(), 0.25);
  EXPECT_LT((joints.row(0) - own.row(0)).norm(), 0.15);
}

}  // namespace
}  // namespace paw4d::model
