// The simulated pose prior of paw4d-gen priors (dataset_gen/prior_pose.h, kind pose_init):
// the IK is exact on the model's own joints; level 0 reproduces a procedural animal's GT joints
// within the measured IK residual; the errors have the requested sizes; determinism; bad input.
#include "dataset_gen/prior_pose.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/errors.h"
#include "core/npy.h"
#include "core/random.h"
#include "dataset_gen/animal_motion.h"
#include "dataset_gen/animal_rig.h"
#include "dataset_gen/prior_sim.h"
#include "model/joint_map.h"
#include "tests/dataset_gen/priors_fixture.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

using paw4d::testing::TempDir;

const model::ArticulatedModel& Model() {
  static const model::ArticulatedModel m = model::BuildQuadrupedModel();
  return m;
}

// A seeded random pose: σ rad per axis on every joint, any root orientation.
MatX3d RandomPose(uint64_t seed, double sigma) {
  SplitMix64 r(seed);
  auto normal = [&] { return std::sqrt(-2 * std::log(1 - r.Uniform())) * std::cos(2 * M_PI * r.Uniform()); };
  MatX3d pose(Model().num_joints(), 3);
  for (int k = 0; k < pose.rows(); ++k)
    for (int c = 0; c < 3; ++c) pose(k, c) = (k == 0 ? 1.5 : sigma) * normal();
  return pose;
}

double MappedRms(const MatX3d& model_joints, const MatX3d& gt, const std::vector<std::pair<int, int>>& pairs) {
  double sum = 0;
  for (auto [p, g] : pairs) sum += (model_joints.row(p) - gt.row(g)).squaredNorm();
  return std::sqrt(sum / static_cast<double>(pairs.size()));
}

// The model's own joints (a preset shape, independent random poses σ = 0.1 rad per axis, any root
// orientation, and placements) are reached exactly; starting from the true shape, the shape
// rounds do not leave it. (Independent frames of σ = 0.25 rad reach local minima of 0.7–1.8 mm on
// some frames: a real sequence moves little between frames.)
TEST(PriorPoseTest, InverseKinematicsIsExactOnTheModelsOwnJoints) {
  const model::ArticulatedModel& m = Model();
  const auto pairs = model::AnimalJointMap(m.joint_names);
  std::vector<MatX3d> gt;
  for (int t = 0; t < 4; ++t) {
    model::ModelParams p = model::ModelParams::Zero(m);
    p.betas = m.Preset("fox");
    p.pose = RandomPose(40 + t, 0.1);
    p.translation = Vec3d(0.5 * t, -0.2, 0.1);
    gt.push_back(model::Forward(m, p).joints);
  }
  JointFitOptions o;
  o.shape_rounds = 0;  // the shape is known: the pose and placement alone must match
  o.pose_regulariser = 1e-6;
  const JointFit fit = FitModelToJoints(m, gt, pairs, m.Preset("fox"), o);
  EXPECT_LT(fit.MaxFrameRms(), 1e-6);  // metres (measured 2e-9)
  const JointFit defaults = FitModelToJoints(m, gt, pairs, m.Preset("fox"));
  EXPECT_LT(defaults.MaxFrameRms(), 1e-4);  // default regularisers (10^-3 m/rad, 10^-2 m) bias it little
  EXPECT_LT((defaults.betas - m.Preset("fox")).norm(), 0.05);
}

constexpr int kFrames = 10;
const std::string kSeq = "doggieP1_walk_follow";

// A dataset of one procedural dog walking (GT joints.npy and a following camera; no images:
// the pose prior reads only the joints, the cameras and meta.json).
fs::path WriteAnimalDataset(const fs::path& root) {
  const Animal dog = BuildAnimal(Species::kDog, 3, 0, AnimalBuildOptions{2000});
  AnimationOptions ao;
  ao.num_frames = kFrames;
  ao.fps = 24;
  const AnimalClip clip = AnimateAnimal(dog, Action::kWalk, ao);
  const fs::path seq = root / kSeq;
  fs::create_directories(seq);
  CameraSequence cams;
  std::vector<double> joints;
  for (int t = 0; t < kFrames; ++t) {
    const Vec3d at = clip.joints[t].row(0).transpose();
    cams.frames.push_back(LookAt(at + Vec3d(0.8, -4.0, 1.2), at, Intrinsics::FromFocal(120, 96, 72)));
    for (int k = 0; k < clip.joints[t].rows(); ++k)
      for (int c = 0; c < 3; ++c) joints.push_back(clip.joints[t](k, c));
  }
  WriteCameras(seq / "cameras.json", cams);
  WriteNpy(seq / "joints.npy", NpyArray::FromDoubles(joints, {kFrames, 35, 3}, DType::kFloat32));
  testing::WriteOneSequenceManifests(root, kSeq, kFrames, 96, 72, "dog");
  return root;
}

PriorSimOptions PoseOptions(const fs::path& data, const fs::path& out, double level, uint64_t seed = 3) {
  PriorSimOptions o = testing::SimOptions(data, out, level, seed);
  o.kinds = {PriorKind::kPoseInit};
  return o;
}

struct ReadPose {
  Eigen::VectorXd betas;
  std::vector<MatX3d> pose;
  std::vector<Vec3d> transl;
};

ReadPose ReadPoseInit(const fs::path& npz_path) {
  const NpzArchive a = ReadNpz(npz_path);
  ReadPose r;
  const auto b = a.at("betas").ToDoubles(), p = a.at("pose").ToDoubles(), t = a.at("transl").ToDoubles();
  r.betas = Eigen::Map<const Eigen::VectorXd>(b.data(), static_cast<Eigen::Index>(b.size()));
  const int nj = static_cast<int>(a.at("pose").shape[1]);
  for (int f = 0; f < static_cast<int>(a.at("pose").shape[0]); ++f) {
    MatX3d m(nj, 3);
    for (int k = 0; k < nj; ++k)
      for (int c = 0; c < 3; ++c) m(k, c) = p[(static_cast<size_t>(f) * nj + k) * 3 + c];
    r.pose.push_back(m);
    r.transl.push_back(Vec3d(t[3 * f], t[3 * f + 1], t[3 * f + 2]));
  }
  return r;
}

// Level 0: the written pose, posed in each GT camera and moved to the world by that camera,
// lands on the GT joints within the IK residual the manifest states; that residual is what the
// model's proportions allow (measured on this dog: see the assertion's comment; on the dev set's
// four animals 1.5–3.5 cm RMS).
TEST(PriorPoseTest, LevelZeroReproducesTheGtJointsWithinTheIkResidual) {
  TempDir dir;
  const fs::path data = WriteAnimalDataset(dir / "data");
  const Json m = SimulatePriors(PoseOptions(data, dir / "priors", 0.0));
  const Json& entry = m["sequences"][kSeq]["priors"]["pose_init"];
  EXPECT_EQ(entry["frame"], "camera");
  EXPECT_EQ(entry["num_joints"], 35);
  EXPECT_EQ(entry["simulated"], true);
  EXPECT_TRUE(entry["frame_events"].empty());
  const double ik_rms = entry["ik"]["rms_m"].get<double>();
  EXPECT_LT(ik_rms, 0.05);  // the bound: 5 cm RMS (measured above)
  const ReadPose pose = ReadPoseInit(dir / "priors" / kSeq / "pose_init.npz");
  const CameraSequence cams = ReadCameras(data / kSeq / "cameras.json");
  const NpyArray gt_npy = ReadNpy(data / kSeq / "joints.npy");
  const auto gt_values = gt_npy.ToDoubles();
  const auto pairs = model::AnimalJointMap(Model().joint_names);
  double sum = 0;
  for (int t = 0; t < kFrames; ++t) {
    model::ModelParams p = model::ModelParams::Zero(Model());
    p.betas = pose.betas;
    p.pose = pose.pose[t];
    p.translation = pose.transl[t];
    const MatX3d in_camera = model::Forward(Model(), p).joints;
    MatX3d in_world(in_camera.rows(), 3), gt(35, 3);
    for (int k = 0; k < in_camera.rows(); ++k)
      in_world.row(k) = (cams.frames[t].world_from_camera * Vec3d(in_camera.row(k).transpose())).transpose();
    for (int k = 0; k < 35; ++k)
      for (int c = 0; c < 3; ++c) gt(k, c) = gt_values[(static_cast<size_t>(t) * 35 + k) * 3 + c];
    const double rms = MappedRms(in_world, gt, pairs);
    sum += rms * rms;
    EXPECT_LT(rms, entry["ik"]["max_frame_rms_m"].get<double>() + 1e-4) << "frame " << t;
  }
  // float32 storage of pose and transl: 0.1 mm.
  EXPECT_NEAR(std::sqrt(sum / kFrames), ik_rms, 1e-4);
}

// The errors have the sizes asked for, measured against the exact pose of many frames.
TEST(PriorPoseTest, ErrorSizesAreWhatTheParametersSay) {
  const model::ArticulatedModel& m = Model();
  CameraPosePrior exact;
  exact.betas = m.Preset("dog");
  const int frames = 400;
  for (int t = 0; t < frames; ++t) {
    exact.pose.push_back(RandomPose(t, 0.3));
    exact.transl.push_back(Vec3d(0.1, -0.2, 5.0));
    exact.events.push_back("ok");
  }
  PriorSimParams p;
  p.pose_rotation_deg = 4.0, p.pose_root_deg = 2.0, p.pose_depth_error = 0.05;
  const CameraPosePrior noisy = SimulatePoseErrors(m, exact, p, 17);
  const Vec3d root = model::Forward(m, [&] {
                       model::ModelParams z = model::ModelParams::Zero(m);
                       z.betas = exact.betas;
                       return z;
                     }()).joints.row(0).transpose();
  double joint_sum = 0, root_sum = 0, depth_sum = 0, depth_mean = 0;
  int joint_n = 0;
  for (int t = 0; t < frames; ++t) {
    for (int k = 1; k < m.num_joints(); ++k) {
      const Vec3d w = model::MatrixToAxisAngle(model::AxisAngleToMatrix(exact.pose[t].row(k).transpose()).transpose() *
                                               model::AxisAngleToMatrix(noisy.pose[t].row(k).transpose()));
      joint_sum += w.squaredNorm(), joint_n += 3;
    }
    const Eigen::AngleAxisd d(model::AxisAngleToMatrix(noisy.pose[t].row(0).transpose()) *
                              model::AxisAngleToMatrix(exact.pose[t].row(0).transpose()).transpose());
    root_sum += d.angle() * d.angle();
    const Vec3d a = root + exact.transl[t], b = root + noisy.transl[t];
    EXPECT_LT(a.normalized().cross(b.normalized()).norm(), 1e-12);  // along the viewing ray
    const double l = std::log(b.norm() / a.norm());
    depth_sum += l * l, depth_mean += l;
    EXPECT_EQ(noisy.events[t], "ok");
  }
  const double joint_sigma_deg = std::sqrt(joint_sum / joint_n) * 180 / M_PI;
  EXPECT_NEAR(joint_sigma_deg, 4.0, 0.04 * 4.0);  // 40 800 samples: ±4 % is > 5 standard errors
  EXPECT_NEAR(std::sqrt(root_sum / frames) * 180 / M_PI, 2.0 * std::sqrt(3.0), 0.1 * 2.0 * std::sqrt(3.0));
  EXPECT_NEAR(std::sqrt(depth_sum / frames), 0.05, 0.1 * 0.05);
  EXPECT_NEAR(depth_mean / frames, 0.0, 0.01);

  // Leg swaps and flips at their rates; a swapped frame holds the mirrored other leg.
  PriorSimParams e;
  e.pose_swap_rate = 0.2, e.pose_flip_rate = 0.1;
  const CameraPosePrior events = SimulatePoseErrors(m, exact, e, 5);
  int swapped = 0, flipped = 0;
  for (int t = 0; t < frames; ++t) {
    const bool s = events.events[t].find("legs_swapped") != std::string::npos;
    const bool f = events.events[t].find("flipped") != std::string::npos;
    swapped += s, flipped += f;
    if (s) {
      for (int i = 0; i < 4; ++i)
        EXPECT_LT((events.pose[t].row(model::smal::kLegChains[0][i]).transpose() -
                   MirrorLeftRight(exact.pose[t].row(model::smal::kLegChains[1][i]).transpose()))
                      .norm(),
                  1e-9);
    }
    const Eigen::AngleAxisd d(model::AxisAngleToMatrix(exact.pose[t].row(0).transpose()).transpose() *
                              model::AxisAngleToMatrix(events.pose[t].row(0).transpose()));
    EXPECT_NEAR(d.angle(), f ? M_PI : 0.0, 1e-6) << t;
  }
  EXPECT_NEAR(swapped, 0.2 * frames, 4 * std::sqrt(0.2 * 0.8 * frames));
  EXPECT_NEAR(flipped, 0.1 * frames, 4 * std::sqrt(0.1 * 0.9 * frames));
}

TEST(PriorPoseTest, DeterministicBySeedAndLevelOneHasErrors) {
  TempDir dir;
  const fs::path data = WriteAnimalDataset(dir / "data");
  SimulatePriors(PoseOptions(data, dir / "a", 1.0, 11));
  SimulatePriors(PoseOptions(data, dir / "b", 1.0, 11));
  SimulatePriors(PoseOptions(data, dir / "c", 1.0, 12));
  SimulatePriors(PoseOptions(data, dir / "zero", 0.0, 11));
  const fs::path f = fs::path(kSeq) / "pose_init.npz";
  EXPECT_EQ(ReadFileBytes(dir / "a" / f), ReadFileBytes(dir / "b" / f));
  EXPECT_NE(ReadFileBytes(dir / "a" / f), ReadFileBytes(dir / "c" / f));
  EXPECT_NE(ReadFileBytes(dir / "a" / f), ReadFileBytes(dir / "zero" / f));
  EXPECT_EQ(ReadJson(dir / "a" / "manifest.json"), ReadJson(dir / "b" / "manifest.json"));
}

TEST(PriorPoseTest, BadInputGivesOneClearError) {
  TempDir dir;
  const fs::path data = WriteAnimalDataset(dir / "data");
  // PFERD-like joints (another layout): refused, naming the file.
  const NpyArray joints = ReadNpy(data / kSeq / "joints.npy");
  WriteNpy(data / kSeq / "joints.npy",
           NpyArray::FromDoubles(std::vector<double>(kFrames * 5 * 3, 0.0), {kFrames, 5, 3}, DType::kFloat32));
  paw4d::testing::ExpectError<FormatError>([&] { SimulatePriors(PoseOptions(data, dir / "p", 1)); },
                                           "5 joints per frame, not the SMAL-35 layout");
  // A non-finite joint names the frame.
  std::vector<double> v = joints.ToDoubles();
  v[(4 * 35 + 2) * 3] = std::nan("");
  WriteNpy(data / kSeq / "joints.npy", NpyArray::FromDoubles(v, {kFrames, 35, 3}, DType::kFloat32));
  paw4d::testing::ExpectError<FormatError>([&] { SimulatePriors(PoseOptions(data, dir / "p", 1)); },
                                           "frame 4: non-finite GT joint position");
  // No GT joints at all.
  fs::remove(data / kSeq / "joints.npy");
  paw4d::testing::ExpectError<IoError>([&] { SimulatePriors(PoseOptions(data, dir / "p", 1)); },
                                       "joints.npy: missing: the pose prior is fitted to the GT joints");
  EXPECT_FALSE(fs::exists(dir / "p"));
  // Sizes: negative noise, rates above 1, an unknown kind.
  PriorSimOptions negative = PoseOptions(data, dir / "p", 1);
  negative.params["pose_rotation_deg"] = -1;
  paw4d::testing::ExpectError<ValueError>([&] { SimulatePriors(negative); }, "pose_rotation_deg = -1 must be finite and >= 0");
  PriorSimOptions rate = PoseOptions(data, dir / "p", 1);
  rate.params["pose_flip_rate"] = 1.5;
  paw4d::testing::ExpectError<ValueError>([&] { SimulatePriors(rate); }, "must be <= 1");
  paw4d::testing::ExpectError<UsageError>([&] { ParsePriorKind("pose"); }, "pose_init");
}

}  // namespace
}  // namespace paw4d::gen
