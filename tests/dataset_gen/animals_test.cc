// The built-in procedural animals (dataset_gen/animal_rig.h, animal_motion.h, animals.h) and
// the `paw4d-gen model` / `paw4d-gen animals` commands.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <map>
#include <regex>
#include <set>

#include <fmt/format.h>

#include "core/anime.h"
#include "cli/cli.h"
#include "core/errors.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "dataset_gen/animals.h"
#include "dataset_gen/commands.h"
#include "geometry/mesh_checks.h"
#include "model/model.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

// Animals are built once per process (about a second each).
const Animal& Built(Species species) {
  static std::map<Species, Animal> cache;
  auto it = cache.find(species);
  if (it == cache.end()) it = cache.emplace(species, BuildAnimal(species, 0)).first;
  return it->second;
}

int RunGen(const std::vector<std::string>& args) {
  return RunTool({"paw4d-gen", "test"}, args, [](CLI::App& app) {
    AddModelCommand(app);
    AddAnimalsCommand(app);
  });
}

// The model template as written by `paw4d-gen model` and read back with the model loader
// (building the model takes seconds: once per process).
const model::ArticulatedModel& Template() {
  static testing::TempDir* dir = new testing::TempDir();
  static const model::ArticulatedModel m = [] {
    const fs::path out = dir->path() / "quad.npz";
    if (RunGen({"model", "--out", out.string()}) != 0) throw IoError(out.string(), "paw4d-gen model failed");
    return model::LoadModel(out);
  }();
  return m;
}

TEST(AnimalRig, SkeletonIsTheSmal35Layout) {
  const auto& parents = AnimalJointParents();
  const auto& smal = model::Smal35Parents();
  ASSERT_EQ(smal.size(), parents.size());
  for (size_t j = 0; j < parents.size(); ++j) EXPECT_EQ(parents[j], smal[j]) << "joint " << j;
  EXPECT_EQ(model::Smal35JointNames()[kAnimalLegChains[0][3]], "left_front_foot");
  EXPECT_EQ(model::Smal35JointNames()[kAnimalLegChains[3][3]], "right_hind_foot");
}

class AnimalSpecies : public ::testing::TestWithParam<Species> {};

TEST_P(AnimalSpecies, MeshIsClosedSkinnedAndOutsideTheModelSpace) {
  const Animal& a = Built(GetParam());
  Mesh mesh;
  mesh.vertices = a.rest_vertices;
  mesh.faces = a.faces;
  const MeshReport report = ValidateMesh(mesh);
  EXPECT_TRUE(report.watertight()) << report.Summary();
  EXPECT_EQ(report.degenerate_faces, 0) << report.Summary();
  const geometry::MeshCheckReport cgal = geometry::CheckMeshGeometry(a.rest_vertices, a.faces);
  EXPECT_TRUE(cgal.clean()) << cgal.Summary();  // closed manifold, outward, no self-intersection
  EXPECT_EQ(cgal.components, 1);
  EXPECT_EQ(a.num_vertices(), AnimalBuildOptions{}.target_vertices);  // CGAL simplifies to the target
  // Its own topology: neither the vertex nor the face count of the model template.
  EXPECT_NE(a.num_vertices(), Template().num_vertices());
  EXPECT_NE(a.faces.rows(), Template().num_faces());
  // Skinning weights: convex combinations of valid joints.
  ASSERT_EQ(a.skin_weights.rows(), a.num_vertices());
  for (int v = 0; v < a.num_vertices(); ++v) {
    EXPECT_NEAR(a.skin_weights.row(v).sum(), 1.0, 1e-9);
    EXPECT_GE(a.skin_weights.row(v).minCoeff(), 0.0);
    EXPECT_GE(a.skin_joints.row(v).minCoeff(), 0);
    EXPECT_LT(a.skin_joints.row(v).maxCoeff(), kAnimalNumJoints);
  }
  for (int leg = 0; leg < 4; ++leg) EXPECT_GT(a.paw_vertices[leg].size(), 20u) << kAnimalFootNames[leg];
  // Smooth weights: most vertices blend more than one joint somewhere along each leg.
  int blended = 0;
  for (int v = 0; v < a.num_vertices(); ++v) blended += a.skin_weights(v, 1) > 0.05;
  EXPECT_GT(blended, a.num_vertices() / 5);
  EXPECT_TRUE(std::regex_match(a.object_id, std::regex(std::string(SpeciesObjectWord(a.species)) + "[A-Z][0-9]")))
      << a.object_id;
}

TEST_P(AnimalSpecies, RealWorldSizeStandingOnTheGround) {
  const Animal& a = Built(GetParam());
  const SpeciesSizeRange range = SizeRange(a.species);
  const AnimalMeasurements m = MeasureAnimal(a);
  EXPECT_GE(m.withers_height, range.shoulder_min) << SpeciesName(a.species);
  EXPECT_LE(m.withers_height, range.shoulder_max) << SpeciesName(a.species);
  EXPECT_GE(m.head_body_length, range.length_min) << SpeciesName(a.species);
  EXPECT_LE(m.head_body_length, range.length_max) << SpeciesName(a.species);
  EXPECT_GE(a.sizes.tail_length, range.tail_min);
  EXPECT_LE(a.sizes.tail_length, range.tail_max);
  EXPECT_NEAR(m.min_z, 0.0, 0.003);
  // The belly is well above the ground: every torso vertex is above 30 % of the shoulder height.
  for (int v = 0; v < a.num_vertices(); ++v)
    if (a.skin_joints(v, 0) <= 6 && a.skin_weights(v, 0) > 0.9) {
      ASSERT_GT(a.rest_vertices(v, 2), 0.3 * a.sizes.shoulder_height) << "vertex " << v;
    }
}

INSTANTIATE_TEST_SUITE_P(All, AnimalSpecies,
                         ::testing::Values(Species::kDog, Species::kFox, Species::kPuma, Species::kBear, Species::kHorse),
                         [](const auto& test_info) { return std::string(SpeciesName(test_info.param)); });

// Largest distance of tail vertices from the tail chain, relative to the shoulder height.
double TailThickness(const Animal& a) {
  double r = 0;
  for (int v = 0; v < a.num_vertices(); ++v) {
    const int j = a.skin_joints(v, 0);
    if (j < 26 || j > 30) continue;
    double best = 1e9;
    for (int k = 25; k < 31; ++k) {
      const Vec3d p = a.rest_joints.row(k), q = a.rest_joints.row(k + 1), x = a.rest_vertices.row(v);
      const double t = std::clamp((x - p).dot(q - p) / (q - p).squaredNorm(), 0.0, 1.0);
      best = std::min(best, (x - p - t * (q - p)).norm());
    }
    r = std::max(r, best);
  }
  return r / a.sizes.shoulder_height;
}

TEST(AnimalRig, SpeciesDetail) {
  // Bushy fox tail vs the dog's tapered one.
  EXPECT_GT(TailThickness(Built(Species::kFox)), 1.8 * TailThickness(Built(Species::kDog)));
  // Pointed fox ears reach further from their base than the round puma ears (relative to size).
  auto ear_reach = [](const Animal& a) {
    double r = 0;
    for (int v = 0; v < a.num_vertices(); ++v)
      if (a.skin_joints(v, 0) == 33) r = std::max(r, (a.rest_vertices.row(v) - a.rest_joints.row(33)).norm());
    return r / a.sizes.shoulder_height;
  };
  EXPECT_GT(ear_reach(Built(Species::kFox)), 1.8 * ear_reach(Built(Species::kPuma)));
  // The bear's shoulder hump: the back is highest over the shoulders.
  const Animal& bear = Built(Species::kBear);
  double hump = 0, mid_back = 0;
  for (int v = 0; v < bear.num_vertices(); ++v) {
    const double x = bear.rest_vertices(v, 0), z = bear.rest_vertices(v, 2);
    if (std::abs(x - bear.rest_joints(5, 0)) < 0.05) hump = std::max(hump, z);
    if (std::abs(x - bear.rest_joints(3, 0)) < 0.05) mid_back = std::max(mid_back, z);
  }
  EXPECT_GT(hump, mid_back + 0.03);
}

TEST(AnimalMotion, TwoBoneIkReachesTargets) {
  const Vec3d a(-0.1, 0.0, -0.4), b(0.05, 0.0, -0.35), p1(0.3, 0.2, 0.9);
  const Mat3d parent = Eigen::AngleAxisd(0.4, Vec3d::UnitZ()).toRotationMatrix();
  for (const Vec3d& target : {Vec3d(0.35, 0.2, 0.2), Vec3d(0.1, 0.25, 0.25), Vec3d(0.5, 0.1, 0.3)}) {
    Mat3d w1, w2;
    TwoBoneIk(a, b, p1, parent, target, &w1, &w2);
    EXPECT_NEAR((p1 + w1 * a + w2 * b - target).norm(), 0.0, 1e-9);
    EXPECT_NEAR((w1.transpose() * w1 - Mat3d::Identity()).norm(), 0.0, 1e-9);
    EXPECT_NEAR(w1.determinant(), 1.0, 1e-9);
    EXPECT_NEAR(w2.determinant(), 1.0, 1e-9);
  }
  // Unreachable: clamped along the same direction.
  Mat3d w1, w2;
  TwoBoneIk(a, b, p1, parent, p1 + Vec3d(0, 0, -5), &w1, &w2);
  const Vec3d end = p1 + w1 * a + w2 * b;
  EXPECT_NEAR((end - p1).normalized().z(), -1.0, 1e-6);
}

struct ClipCase {
  Species species;
  Action action;
};

class AnimalClips : public ::testing::TestWithParam<ClipCase> {};

TEST_P(AnimalClips, PlausibleMotionWithPlantedFeet) {
  const Animal& a = Built(GetParam().species);
  const Action action = GetParam().action;
  const AnimalClip clip = AnimateAnimal(a, action);
  const int T = clip.num_frames();
  ASSERT_EQ(T, 60);
  EXPECT_GE((T - 1) / clip.fps, 1.5 - 1e-9);
  const double H = a.sizes.shoulder_height;
  int stance_samples = 0;
  double worst_slide = 0;
  for (int f = 0; f < T; ++f) {
    ASSERT_TRUE(clip.vertices[f].allFinite()) << "frame " << f;
    ASSERT_TRUE(clip.joints[f].allFinite()) << "frame " << f;
    ASSERT_EQ(clip.vertices[f].rows(), a.num_vertices());
    // No penetration of the ground beyond 1 cm, anywhere on the body.
    EXPECT_GE(clip.vertices[f].col(2).minCoeff(), -0.01) << "frame " << f;
    for (int leg = 0; leg < 4; ++leg) {
      if (!clip.contact[f][leg]) continue;
      ++stance_samples;
      double paw_min = 1e9;
      for (int v : a.paw_vertices[leg]) paw_min = std::min(paw_min, clip.vertices[f](v, 2));
      EXPECT_NEAR(paw_min, 0.0, 0.01) << kAnimalFootNames[leg] << " frame " << f;
      const int foot = kAnimalLegChains[leg][3];
      EXPECT_NEAR((clip.joints[f].row(foot).transpose() - clip.foot_targets[f][leg]).norm(), 0.0, 1e-3)
          << "IK missed the planted foot, " << kAnimalFootNames[leg] << " frame " << f;
      if (f > 0 && clip.contact[f - 1][leg]) {
        // Sliding of the sole: xy motion of the paw's ground-contact vertices between frames.
        for (int v : a.paw_vertices[leg]) {
          if (clip.vertices[f](v, 2) > 0.005) continue;
          const double slide = (clip.vertices[f].row(v).head<2>() - clip.vertices[f - 1].row(v).head<2>()).norm();
          worst_slide = std::max(worst_slide, slide);
        }
      }
    }
  }
  EXPECT_GT(stance_samples, T);  // at least one foot down on average... much more in practice
  EXPECT_LT(worst_slide, 0.001) << "stance soles slide (metres per frame)";
  // Root motion and gait character.
  const Vec3d start = clip.joints.front().row(0), end = clip.joints.back().row(0);
  auto heading = [&](int f) {
    const Vec3d d = clip.joints[f].row(6) - clip.joints[f].row(0);
    return std::atan2(d.y(), d.x());
  };
  int suspension = 0, all_down = 0;
  for (int f = 0; f < T; ++f) {
    int down = 0;
    for (int leg = 0; leg < 4; ++leg) down += clip.contact[f][leg];
    suspension += down == 0;
    all_down += down == 4;
  }
  switch (action) {
    case Action::kWalk:
    case Action::kTrot:
    case Action::kGallop:
      EXPECT_NEAR((end - start).x(), clip.gait.speed * (T - 1) / clip.fps, 0.05 * H);
      EXPECT_GT((end - start).x(), 0.5 * H);
      EXPECT_NEAR(std::remainder(heading(T - 1) - heading(0), 2 * M_PI), 0.0, 0.1);
      break;
    case Action::kIdle: {
      EXPECT_EQ(all_down, T);
      EXPECT_LT((end - start).norm(), 0.1 * H);
      // Head turns: the snout direction (head → mouth) swings to both sides of the body axis.
      double lo = 1e9, hi = -1e9;
      for (int f = 0; f < T; ++f) {
        const Vec3d d = clip.joints[f].row(32) - clip.joints[f].row(16);
        const double yaw = std::remainder(std::atan2(d.y(), d.x()) - heading(f), 2 * M_PI);
        lo = std::min(lo, yaw);
        hi = std::max(hi, yaw);
      }
      EXPECT_LT(lo, -0.3);
      EXPECT_GT(hi, 0.3);
      break;
    }
    case Action::kTurn: {
      EXPECT_GT(std::abs(std::remainder(heading(T - 1) - heading(0), 2 * M_PI)), 1.5);
      const Vec3d c0 = 0.5 * (clip.joints.front().row(0) + clip.joints.front().row(6));
      const Vec3d c1 = 0.5 * (clip.joints.back().row(0) + clip.joints.back().row(6));
      EXPECT_LT((c1 - c0).head<2>().norm(), 0.1 * H);  // on the spot
      break;
    }
  }
  if (action == Action::kGallop) {
    EXPECT_GT(suspension, 0) << "a gallop has a suspension phase";
    // Spine flex: the angle hip → mid-spine → shoulder changes through the stride.
    double lo = 1e9, hi = -1e9;
    for (int f = 0; f < T; ++f) {
      const Vec3d u = clip.joints[f].row(4) - clip.joints[f].row(0), w = clip.joints[f].row(6) - clip.joints[f].row(4);
      const double angle = std::acos(std::clamp(u.normalized().dot(w.normalized()), -1.0, 1.0));
      lo = std::min(lo, angle);
      hi = std::max(hi, angle);
    }
    EXPECT_GT(hi - lo, 0.02);
  }
  if (action == Action::kTrot) {
    for (int f = 0; f < T; ++f) {
      EXPECT_EQ(clip.contact[f][0], clip.contact[f][3]) << "LF and RH move together in a trot";
      EXPECT_EQ(clip.contact[f][1], clip.contact[f][2]) << "RF and LH move together in a trot";
    }
  }
  if (action == Action::kWalk) {
    // Head bob: the head goes up and down relative to the shoulders.
    double lo = 1e9, hi = -1e9;
    for (int f = 0; f < T; ++f) {
      const double rel = clip.joints[f](16, 2) - clip.joints[f](6, 2);
      lo = std::min(lo, rel);
      hi = std::max(hi, rel);
    }
    EXPECT_GT(hi - lo, 0.005 * H);
    // Lateral sequence: the duty factor keeps at least two feet down at all times.
    for (int f = 0; f < T; ++f) EXPECT_GE(clip.contact[f][0] + clip.contact[f][1] + clip.contact[f][2] + clip.contact[f][3], 2);
  }
}

std::vector<ClipCase> AllClipCases() {
  std::vector<ClipCase> cases;
  for (Species s : AllSpecies())
    for (Action a : AllActions()) cases.push_back({s, a});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(All, AnimalClips, ::testing::ValuesIn(AllClipCases()), [](const auto& test_info) {
  return std::string(SpeciesName(test_info.param.species)) + "_" + ActionName(test_info.param.action);
});

TEST(AnimalMotion, DeterministicAndSeedDependent) {
  const Animal& a = Built(Species::kFox);
  AnimationOptions o;
  o.seed = 5;
  const AnimalClip c1 = AnimateAnimal(a, Action::kTurn, o), c2 = AnimateAnimal(a, Action::kTurn, o);
  for (int f = 0; f < c1.num_frames(); ++f) ASSERT_EQ(c1.vertices[f], c2.vertices[f]);
  o.seed = 6;
  const AnimalClip c3 = AnimateAnimal(a, Action::kTurn, o);
  EXPECT_NE(c1.vertices[30], c3.vertices[30]);
  EXPECT_THROW(AnimateAnimal(a, Action::kWalk, AnimationOptions{1, 30.0, 0}), ValueError);
  EXPECT_THROW(ParseAction("swim"), ValueError);
  EXPECT_THROW(ParseSpecies("cat"), ValueError);
  EXPECT_EQ(ParseAction("RUN"), Action::kGallop);
}

// kAnimalsGeneratorVersion must change whenever the generated geometry does: the test pins a
// fingerprint of every species' rest mesh and walk clip (vertex positions rounded to 0.1 mm, so
// compiler-level float differences do not count as a change) to the version. When it fails after
// a change of the rig or the motion: bump kAnimalsGeneratorVersion (dataset_gen/animals.h,
// docs/formats/animals.md) and record the new fingerprint under the new version here.
std::string GeometryFingerprint() {
  std::string bytes;
  auto add = [&](const MatX3d& x) {
    for (int i = 0; i < x.rows(); ++i)
      for (int c = 0; c < 3; ++c) bytes += std::to_string(std::llround(x(i, c) * 1e4)) + ",";
  };
  for (Species species : AllSpecies()) {
    const Animal& a = Built(species);
    add(a.rest_vertices);
    for (int i = 0; i < a.faces.rows(); ++i)
      bytes += fmt::format("{} {} {};", a.faces(i, 0), a.faces(i, 1), a.faces(i, 2));
    const AnimalClip clip = AnimateAnimal(a, Action::kWalk);
    for (int f = 0; f < clip.num_frames(); f += 15) add(clip.vertices[f]);
  }
  return Sha256Bytes(bytes);
}

TEST(AnimalsGeneratorVersion, ChangesWithTheGeometry) {
  const std::map<std::string, std::string> fingerprint_of_version = {
      {"1.1.0", "4a0e055ea68f5d4f38566274d99025c5cc95fa9305c2aeae7ef7d35d52bf6650"},
      {"1.2.0", "2ede5c80883bd437adda04a841465728871e764142bf418d49db526d623fc249"},  // OpenVDB + CGAL meshing
  };
  const std::string now = GeometryFingerprint();
  ASSERT_TRUE(fingerprint_of_version.count(kAnimalsGeneratorVersion))
      << "no fingerprint recorded for generator version " << kAnimalsGeneratorVersion << "; current: " << now;
  EXPECT_EQ(now, fingerprint_of_version.at(kAnimalsGeneratorVersion))
      << "the procedural animals' geometry changed but kAnimalsGeneratorVersion is still " << kAnimalsGeneratorVersion
      << ": bump it and record fingerprint " << now << " for the new version";
}

// The whole default set, written once for the tests below.
struct DefaultSet {
  testing::TempDir dir;
  Json manifest;
  double seconds = 0;
};

class AnimalsOutput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    set_ = new DefaultSet();
    AnimalsOptions options;
    options.out = set_->dir.path() / "animals";
    const auto t0 = std::chrono::steady_clock::now();
    set_->manifest = GenerateAnimals(options);
    set_->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  static void TearDownTestSuite() {
    delete set_;
    set_ = nullptr;
  }
  static DefaultSet* set_;
};
DefaultSet* AnimalsOutput::set_ = nullptr;

TEST_F(AnimalsOutput, FullDefaultSetInSeconds) {
  std::printf("full default set (25 sequences) generated in %.2f s\n", set_->seconds);
  EXPECT_LT(set_->seconds, 120.0);  // seconds on a laptop; a generous bound for loaded CI machines
  const fs::path root = set_->dir.path() / "animals";
  const Json m = ReadManifest(root / "manifest.json", kAnimalsFormat, kAnimalsFormatVersion);
  ASSERT_EQ(m["sequences"].size(), 25u);
  EXPECT_EQ(m["identities"].size(), 5u);
  std::set<std::string> species;
  for (const auto& s : m["sequences"]) {
    const std::string name = s["name"];
    EXPECT_TRUE(fs::exists(root / name / (name + ".anime"))) << name;
    EXPECT_TRUE(fs::exists(root / name / (name + "_joints.npy"))) << name;
    EXPECT_TRUE(fs::exists(root / name / (name + ".json"))) << name;
    EXPECT_EQ(Sha256File(root / s["anime"].get<std::string>()), s["anime_sha256"].get<std::string>());
    species.insert(s["species"].get<std::string>());
  }
  EXPECT_EQ(species.size(), 5u);
}

TEST_F(AnimalsOutput, AnimeAndJointsRoundTrip) {
  const fs::path root = set_->dir.path() / "animals";
  const Animal& dog = Built(Species::kDog);
  const std::string name = AnimalSequenceName(dog, Action::kGallop);
  const AnimalClip clip = AnimateAnimal(dog, Action::kGallop);
  const Anime anime = ReadAnime(root / name / (name + ".anime"));
  ASSERT_EQ(anime.frames.size(), 60u);
  EXPECT_EQ(anime.faces, dog.faces);
  // Frame 0 is stored as is, frame i as an offset from frame 0: check 0, 1 and the last.
  for (int f : {0, 1, 2, 59}) {
    ASSERT_EQ(anime.frames[f].rows(), dog.num_vertices());
    EXPECT_LT((anime.frames[f] - clip.vertices[f]).cwiseAbs().maxCoeff(), 1e-5) << "frame " << f;
  }
  const NpyArray joints = ReadNpy(root / name / (name + "_joints.npy"));
  EXPECT_EQ(joints.dtype, DType::kFloat32);
  ASSERT_EQ(joints.shape, (std::vector<int64_t>{60, 35, 3}));
  const std::vector<double> values = joints.ToDoubles();
  for (int f = 0; f < 60; ++f)
    for (int j = 0; j < 35; ++j)
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(values[(f * 35 + j) * 3 + c], clip.joints[f](j, c), 1e-5);
  const Json meta = ReadJson(root / name / (name + ".json"));
  EXPECT_EQ(meta["species"], "dog");
  EXPECT_EQ(meta["units"], "metres");
  EXPECT_EQ(meta["up_axis"], "z");
  EXPECT_EQ(meta["fps"], 30.0);
  EXPECT_EQ(meta["joint_names"].size(), 35u);
  EXPECT_EQ(meta["joint_names"][16], "head");
  EXPECT_EQ(meta["contacts"].size(), 60u);
  EXPECT_EQ(meta["generator"]["version"], kAnimalsGeneratorVersion);
}

// The joints depend on the skeleton and the motion only, not on how the body is meshed: their
// bytes are pinned to the values written before the meshing moved to OpenVDB + CGAL (the
// SHA-256 of the 25 files' SHA-256 lines "<hex>\n", in file-name order).
TEST_F(AnimalsOutput, JointsDoNotDependOnTheMeshing) {
  const fs::path root = set_->dir.path() / "animals";
  std::map<std::string, std::string> hashes;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 11 && name.substr(name.size() - 11) == "_joints.npy") hashes[name] = Sha256File(e.path());
  }
  ASSERT_EQ(hashes.size(), 25u);
  std::string lines;
  for (const auto& [name, hash] : hashes) lines += hash + "\n";
  EXPECT_EQ(Sha256Bytes(lines), "7ce4740614419a41fd3912170244269db7ed4d311c22b537f53b361c67726b56");
}

TEST_F(AnimalsOutput, SameSeedSameBytes) {
  const fs::path root = set_->dir.path() / "animals";
  testing::TempDir other;
  AnimalsOptions options;
  options.out = other.path() / "again";
  options.species = {Species::kFox};
  options.actions = {Action::kTrot, Action::kIdle};
  const Json m = GenerateAnimals(options);
  ASSERT_EQ(m["sequences"].size(), 2u);
  for (const auto& s : m["sequences"]) {
    const std::string name = s["name"];
    for (const std::string suffix : {".anime", "_joints.npy", ".json"})
      EXPECT_EQ(Sha256File(options.out / name / (name + suffix)), Sha256File(root / name / (name + suffix))) << name << suffix;
  }
  // Another seed: other identities and bytes.
  options.out = other.path() / "seed7";
  options.seed = 7;
  options.actions = {Action::kTrot};
  const Json m7 = GenerateAnimals(options);
  const std::string name7 = m7["sequences"][0]["name"];
  const std::string name0 = m["sequences"][0]["name"];
  EXPECT_NE(Sha256File(options.out / name7 / (name7 + ".anime")), Sha256File(root / name0 / (name0 + ".anime")));
}

TEST(AnimalsCommand, WritesTheLayoutAndRejectsBadInput) {
  testing::TempDir dir;
  const fs::path out = dir.path() / "a";
  ASSERT_EQ(RunGen({"animals", "--out", out.string(), "--species", "bear", "--actions", "walk,run", "--frames", "45",
                    "--vertices", "5000", "--seed", "3", "--preview"}),
            0);
  const Json m = ReadManifest(out / "manifest.json", kAnimalsFormat, kAnimalsFormatVersion);
  ASSERT_EQ(m["sequences"].size(), 2u);
  const std::string name = m["sequences"][1]["name"];
  EXPECT_TRUE(std::regex_match(name, std::regex("bear[A-Z][0-9]_gallop"))) << name;
  AnimeReader reader(out / name / (name + ".anime"));
  EXPECT_EQ(reader.num_frames(), 45);
  EXPECT_EQ(reader.num_vertices(), 5000);  // --vertices: exact
  EXPECT_TRUE(fs::exists(out / "previews" / (name + ".png")));
  EXPECT_EQ(RunGen({"animals", "--out", out.string(), "--species", "cat"}), 2);  // parsed once: a usage error
  EXPECT_EQ(RunGen({"animals", "--out", out.string(), "--fps", "-1"}), 2);       // nested checks: usage errors
  EXPECT_EQ(RunGen({"animals", "--out", out.string(), "--vertices", "10"}), 2);
  EXPECT_EQ(RunGen({"animals"}), 2);  // --out missing
}

TEST(ModelCommand, WritesALoadableModel) {
  // Template() ran `paw4d-gen model --out quad.npz` and loaded the file with model::LoadModel.
  const model::ArticulatedModel& m = Template();
  EXPECT_EQ(m.num_joints(), 35);
  EXPECT_EQ(m.joint_names, model::Smal35JointNames());
  EXPECT_GT(m.num_vertices(), 1000);
  EXPECT_GE(m.num_betas(), 8);
  for (const char* preset : {"dog", "fox", "puma", "bear", "horse"}) EXPECT_EQ(m.Preset(preset).size(), m.num_betas());
  EXPECT_EQ(RunGen({"model"}), 2);  // --out missing
}

}  // namespace
}  // namespace paw4d::gen
