// Plan: filtering with reasons, determinism, stability when a source is added, bad sources.
#include "dataset_gen/plan.h"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <numbers>
#include <set>

#include "core/errors.h"
#include "core/fs.h"
#include "tests/dataset_gen/gen_test_util.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

using paw4d::testing::TempDir;
using testing::BoxAnimal;
using testing::WriteSource;

std::map<std::string, std::vector<std::string>> ReasonsByName(const Plan& plan) {
  std::map<std::string, std::vector<std::string>> out;
  for (const auto& s : plan.sources) {
    out[s.name];
    for (const auto& e : s.exclusions) out[s.name].push_back(e.code);
  }
  return out;
}

bool Has(const std::vector<std::string>& v, const std::string& x) { return std::find(v.begin(), v.end(), x) != v.end(); }

TEST(GlobMatch, Wildcards) {
  EXPECT_TRUE(GlobMatch("doggie*", "doggieMN5"));
  EXPECT_TRUE(GlobMatch("DOGGIE*", "doggieMN5"));  // case-insensitive
  EXPECT_TRUE(GlobMatch("*swim*", "swimming"));
  EXPECT_TRUE(GlobMatch("f?x*", "foxXAT"));
  EXPECT_FALSE(GlobMatch("fox*", "afox"));
  EXPECT_FALSE(GlobMatch("*swim*", "walk"));
  EXPECT_TRUE(GlobMatch("*", ""));
}

TEST(SpeciesTable, DefaultMapsIssueExamplesAndRoundTrips) {
  SpeciesTable t = DefaultSpeciesTable();
  EXPECT_EQ(t.Match("doggieMN5")->name, "dog");
  EXPECT_EQ(t.Match("huskydog")->name, "dog");
  EXPECT_EQ(t.Match("canieMTT")->name, "dog");
  EXPECT_EQ(t.Match("foxXAT")->name, "fox");
  EXPECT_EQ(t.Match("pumaRW")->name, "puma");
  EXPECT_EQ(t.Match("bear3EP")->name, "bear");
  EXPECT_EQ(t.Match("grizzlyA")->name, "bear");
  EXPECT_EQ(t.Match("dragonOF")->category, "fantasy");
  EXPECT_EQ(t.Match("sharkB")->category, "aquatic");
  EXPECT_EQ(t.Match("zzzUnknown"), nullptr);
  for (const char* s : {"dog", "fox", "puma", "bear"}) EXPECT_GE(t.Find(s)->textures.size(), 3u) << s;
  SpeciesTable back = SpeciesTable::FromJson(t.ToJson(), "test");
  EXPECT_EQ(back.ToJson().dump(), t.ToJson().dump());
}

TEST(SpeciesTable, RejectsBadFile) {
  Json j = DefaultSpeciesTable().ToJson();
  j["species"][0]["category"] = "flying_pig";
  EXPECT_THROW(SpeciesTable::FromJson(j, "x.json"), FormatError);
  Json k = DefaultSpeciesTable().ToJson();
  k["format"] = "something.else";
  EXPECT_THROW(SpeciesTable::FromJson(k, "x.json"), FormatError);
}

TEST(HashRandom, RangeAndMoments) {
  double sum = 0, sum2 = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    double u = HashUniform("k" + std::to_string(i));
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    double z = HashNormal("z" + std::to_string(i));
    sum += z;
    sum2 += z * z;
  }
  EXPECT_NEAR(sum / n, 0.0, 0.06);        // 4 sigma of the mean
  EXPECT_NEAR(sum2 / n, 1.0, 0.1);
  EXPECT_EQ(SeedFromKey("abc"), SeedFromKey("abc"));
  EXPECT_NE(SeedFromKey("abc"), SeedFromKey("abd"));
  // SHA-256("abc") starts with ba7816bf8f01cfea.
  EXPECT_EQ(SeedFromKey("abc"), 0xba7816bf8f01cfeaULL);
}

class PlanFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    src_ = dir_ / "src";
    WriteSource(src_, "doggieA1_walk", BoxAnimal(45, 30));
    WriteSource(src_, "foxB2_trot", BoxAnimal(40, 30, 1.5));
    // Exclusions, one reason each (plus the fantasy one, which also has an implausible action).
    WriteSource(src_, "dragonC3_fly", BoxAnimal(40, 30));
    WriteSource(src_, "sharkD4_swim", BoxAnimal(40, 30));
    WriteSource(src_, "foxE5_short", BoxAnimal(20, 30));
    WriteSource(src_, "pumaF6_teleport", BoxAnimal(40, 30, 1.0, [](int t, MatX3d& x) {
                  if (t >= 20) x.col(0).array() += 5.0;
                }));
    WriteSource(src_, "bearG7_sink", BoxAnimal(40, 30, 1.0, [](int t, MatX3d& x) {
                  if (t % 10 == 0) x.col(2).array() -= 0.2;
                }));
    WriteSource(src_, "bearH8_hover", BoxAnimal(40, 30, 1.0, [](int t, MatX3d& x) {
                  if (t >= 20) x.col(2).array() += 0.06 * (t - 19);  // gradual: no jump, but flies
                }));
    WriteSource(src_, "zzzI9_walk", BoxAnimal(40, 30));
    WriteSource(src_, "deerJ1_walk", BoxAnimal(40, 30));
    WriteSource(src_, "foxK2_denied", BoxAnimal(40, 30));
    WriteSource(src_, "pumaL3_swimming", BoxAnimal(40, 30));
    fs::path bad = WriteSource(src_, "bearM4_corrupt", BoxAnimal(40, 30));
    fs::resize_file(bad, fs::file_size(bad) - 100);
    fs::create_directories(src_ / "canieN5_walk");  // folder without .anime
    WriteFileAtomic(dir_ / "deny.txt", "# comment\nfoxK2_*  # trailing comment\n\n");
    options_.source_dir = src_;
    options_.deny_list = dir_ / "deny.txt";
  }
  TempDir dir_;
  fs::path src_;
  PlanOptions options_;
};

TEST_F(PlanFixture, FiltersWithReasons) {
  Plan plan = MakePlan(options_);
  auto r = ReasonsByName(plan);
  EXPECT_TRUE(r["doggieA1_walk"].empty());
  EXPECT_TRUE(r["foxB2_trot"].empty());
  EXPECT_TRUE(Has(r["dragonC3_fly"], "non_terrestrial_species"));
  EXPECT_TRUE(Has(r["dragonC3_fly"], "implausible_action"));
  EXPECT_TRUE(Has(r["sharkD4_swim"], "non_terrestrial_species"));
  EXPECT_EQ(r["foxE5_short"], std::vector<std::string>{"too_short"});
  EXPECT_EQ(r["pumaF6_teleport"], std::vector<std::string>{"root_jump"});
  EXPECT_EQ(r["bearG7_sink"], std::vector<std::string>{"ground_penetration"});
  EXPECT_EQ(r["bearH8_hover"], std::vector<std::string>{"root_jump"});
  EXPECT_EQ(r["zzzI9_walk"], std::vector<std::string>{"unknown_species"});
  EXPECT_EQ(r["deerJ1_walk"], std::vector<std::string>{"species_not_selected"});
  EXPECT_EQ(r["foxK2_denied"], std::vector<std::string>{"deny_list"});
  EXPECT_EQ(r["pumaL3_swimming"], std::vector<std::string>{"implausible_action"});
  EXPECT_EQ(r["bearM4_corrupt"], std::vector<std::string>{"corrupt_source"});
  EXPECT_EQ(r["canieN5_walk"], std::vector<std::string>{"missing_anime"});
  // The corrupt file's reason names the file.
  for (const auto& s : plan.sources)
    if (s.name == "bearM4_corrupt") {
      EXPECT_NE(s.exclusions[0].detail.find("bearM4_corrupt.anime"), std::string::npos);
    }
  // Two included sources × three modes.
  ASSERT_EQ(plan.jobs.size(), 6u);
  EXPECT_EQ(plan.jobs[0].name, "doggieA1_walk_follow");
  EXPECT_EQ(plan.jobs[1].camera_mode, CameraMode::kFixed);
  // Reasons are written to plan.json.
  WritePlan(dir_ / "plan.json", plan);
  Json j = ReadJson(dir_ / "plan.json");
  EXPECT_EQ(j["summary"]["excluded"], 12);
  bool found = false;
  for (const auto& s : j["sources"])
    if (s["name"] == "bearG7_sink") found = s["exclusions"][0]["code"] == "ground_penetration";
  EXPECT_TRUE(found);
}

TEST_F(PlanFixture, PlacementPutsAnimalOnTheGround) {
  Plan plan = MakePlan(options_);
  const SourceInfo* s = plan.FindSource("foxB2_trot");
  ASSERT_NE(s, nullptr);
  Anime a = ReadAnime(src_ / s->file);
  double min_z = 1e9;
  for (const auto& f : a.frames) min_z = std::min(min_z, s->placement.Apply(f).col(2).minCoeff());
  EXPECT_NEAR(min_z, 0.0, 1e-12);
  Vec3d c0 = s->placement.Apply(a.frames[0]).colwise().mean().transpose();
  EXPECT_NEAR(c0.x(), 0.0, 1e-12);
  EXPECT_NEAR(c0.y(), 0.0, 1e-12);
  EXPECT_NEAR(s->body_height, 0.62, 1e-6);  // float32 in .anime
}

TEST(Placement, YUpBecomesZUp) {
  Placement p;
  p.up = "y";
  p.scale = 0.5;
  Vec3d x = p.Apply(Vec3d(0, 2, 0));
  EXPECT_NEAR((x - Vec3d(0, 0, 1)).norm(), 0, 1e-15);
  EXPECT_NEAR(p.Rotation().determinant(), 1.0, 1e-15);
}

TEST_F(PlanFixture, DeterministicBytesAndSplit) {
  options_.num_ablation = 1;
  WritePlan(dir_ / "a.json", MakePlan(options_));
  WritePlan(dir_ / "b.json", MakePlan(options_));
  EXPECT_EQ(ReadFileBytes(dir_ / "a.json"), ReadFileBytes(dir_ / "b.json"));
  Plan p = ReadPlan(dir_ / "a.json");
  // One ablation animation: all three of its videos are "ablation".
  std::set<std::string> ablation_sources;
  int ablation = 0;
  for (const auto& j : p.jobs)
    if (j.split == "ablation") {
      ++ablation;
      ablation_sources.insert(j.source);
    }
  EXPECT_EQ(ablation, 3);
  EXPECT_EQ(ablation_sources.size(), 1u);
  // Round trip through the file.
  EXPECT_EQ(PlanToJson(p).dump(), ReadJson(dir_ / "a.json").dump());
  // A different seed changes the parameters.
  options_.seed = "other";
  Plan q = MakePlan(options_);
  EXPECT_NE(q.jobs[0].params.azimuth_rad, p.jobs[0].params.azimuth_rad);
}

TEST_F(PlanFixture, AddingASourceKeepsOtherJobs) {
  Plan before = MakePlan(options_);
  WriteSource(src_, "bearZ9_walk", BoxAnimal(40, 30));
  WriteSource(src_, "aaaDog_walk", BoxAnimal(40, 30));  // sorts first, unknown species
  Plan after = MakePlan(options_);
  EXPECT_EQ(after.jobs.size(), before.jobs.size() + 3);
  for (const auto& job : before.jobs) {
    auto it = std::find_if(after.jobs.begin(), after.jobs.end(), [&](const PlanJob& j) { return j.name == job.name; });
    ASSERT_NE(it, after.jobs.end()) << job.name;
    EXPECT_EQ(it->seed, job.seed);
    EXPECT_EQ(it->params.ToJson().dump(), job.params.ToJson().dump()) << job.name;
  }
  // All modes of one source share the texture (it belongs to the animal).
  EXPECT_EQ(after.jobs[0].params.texture_variant, after.jobs[1].params.texture_variant);
}

TEST(Plan, EmptyFolderIsAClearError) {
  TempDir dir;
  PlanOptions o;
  o.source_dir = dir.path();
  try {
    MakePlan(o);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(e.problem().find("no sequences found"), std::string::npos);
    EXPECT_FALSE(e.hint().empty());
  }
  o.source_dir = dir / "missing";
  EXPECT_THROW(MakePlan(o), IoError);
}

TEST(Plan, UnknownSpeciesOptionIsAUsageError) {
  TempDir dir;
  WriteSource(dir.path(), "doggieA_walk", BoxAnimal(40, 30));
  PlanOptions o;
  o.source_dir = dir.path();
  o.species = {"dog", "unicorn"};
  EXPECT_THROW(MakePlan(o), UsageError);
  o.species = {"dragon"};
  EXPECT_THROW(MakePlan(o), UsageError);
}

// The enum-like plan options are parsed once (the command line) and named in plan.json with the
// words the command line takes: each name parses back to its value, a bad word is a UsageError.
TEST(Plan, ModePolicyAndSourceUpNamesRoundTrip) {
  for (ModePolicy p : {ModePolicy::kAll, ModePolicy::kOne}) EXPECT_EQ(ParseModePolicy(ModePolicyName(p)), p);
  for (SourceUp u : {SourceUp::kZ, SourceUp::kY}) EXPECT_EQ(ParseSourceUp(SourceUpName(u)), u);
  EXPECT_STREQ(ModePolicyName(ModePolicy::kOne), "one");
  EXPECT_STREQ(SourceUpName(SourceUp::kY), "y");
  paw4d::testing::ExpectError<UsageError>([] { ParseSourceUp("x"); }, "--source-up");
  EXPECT_THROW(ParseModePolicy("some"), UsageError);
  PlanOptions o;
  o.source_up = SourceUp::kY;
  o.mode_policy = ModePolicy::kOne;
  EXPECT_EQ(o.ToJson()["source_up"], "y");
  EXPECT_EQ(o.ToJson()["mode_policy"], "one");
}

TEST(Plan, SidecarFpsAndSpecies) {
  TempDir dir;
  WriteSource(dir.path(), "blobX_walk", BoxAnimal(20, 30));
  WriteJson(dir / "blobX_walk/blobX_walk.json", Json{{"fps", 15.0}, {"species", "puma"}});
  PlanOptions o;
  o.source_dir = dir.path();
  Plan plan = MakePlan(o);
  ASSERT_EQ(plan.sources.size(), 1u);
  EXPECT_EQ(plan.sources[0].species, "puma");
  EXPECT_EQ(plan.sources[0].species_from, "sidecar");
  EXPECT_EQ(plan.sources[0].fps, 15.0);
  EXPECT_TRUE(plan.sources[0].included);  // 20 frames at 15 fps = 1.33 s
}

}  // namespace
}  // namespace paw4d::gen

namespace paw4d::gen {
namespace {

TEST(Plan, ModesPerSourceRotates) {
  paw4d::testing::TempDir dir;
  for (const char* n : {"bearA_walk", "doggieB_walk", "foxC_walk", "pumaD_walk"})
    testing::WriteSource(dir.path(), n, testing::BoxAnimal(40, 30));
  PlanOptions o;
  o.source_dir = dir.path();
  o.modes_per_source = 1;
  Plan plan = MakePlan(o);
  std::vector<std::string> names;
  for (const auto& j : plan.jobs) names.push_back(j.name);
  EXPECT_EQ(names, (std::vector<std::string>{"bearA_walk_follow", "doggieB_walk_fixed", "foxC_walk_orbit",
                                             "pumaD_walk_follow"}));
  // Parameters of a job depend only on its name: same as in the all-modes plan.
  o.modes_per_source = 0;
  Plan all = MakePlan(o);
  EXPECT_EQ(all.jobs.size(), 12u);
  EXPECT_EQ(all.jobs[4].name, "doggieB_walk_fixed");
  EXPECT_EQ(all.jobs[4].params.ToJson().dump(), plan.jobs[1].params.ToJson().dump());
}

}  // namespace
}  // namespace paw4d::gen

namespace paw4d::gen {
namespace {

// A DeformingThings4D-layout tree with more candidates than the paper's targets: per species
// `counts` animations "<prefix><id>_<action>" (several actions per object ID, as in DT4D), plus
// sources that the filters remove (swimming dogs, a deer, a dragon).
class PresetFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    src_ = dir_ / "src";
    const std::vector<std::pair<std::string, int>> counts = {{"doggie", 60}, {"fox", 55}, {"puma", 16}, {"bear", 6}};
    for (const auto& [prefix, n] : counts)
      for (int i = 0; i < n; ++i) Add(fmt::format("{}{}{}_{}", prefix, char('A' + i / 3 % 26), i / 3, kActions[i % 3]));
    Add("doggieS1_swim");
    Add("deerD1_walk");
    Add("dragonF1_walk");
    options_.source_dir = src_;
    options_.targets = PaperSpeciesTargets();
    options_.mode_policy = ModePolicy::kOne;
  }
  void Add(const std::string& name) { testing::WriteSource(src_, name, anime_); }
  static std::map<std::string, std::set<std::string>> SplitsBySource(const Plan& plan) {
    std::map<std::string, std::set<std::string>> out;
    for (const auto& j : plan.jobs) out[j.source].insert(j.split);
    return out;
  }
  static constexpr const char* kActions[3] = {"walk", "run", "trot"};
  const Anime anime_ = testing::BoxAnimal(30, 30);  // 1 s at the default 30 fps
  paw4d::testing::TempDir dir_;
  fs::path src_;
  PlanOptions options_;
};

TEST_F(PresetFixture, PaperCompositionModesAndSplits) {
  Plan plan = MakePlan(options_);
  std::map<std::string, int> animations, videos_per_mode, over_target;
  for (const auto& s : plan.sources) {
    if (s.included) ++animations[s.species];
    for (const auto& e : s.exclusions)
      if (e.code == "over_target") ++over_target[s.species];
  }
  EXPECT_EQ(animations, (std::map<std::string, int>{{"bear", 4}, {"dog", 51}, {"fox", 47}, {"puma", 13}}));
  EXPECT_EQ(over_target, (std::map<std::string, int>{{"bear", 2}, {"dog", 9}, {"fox", 8}, {"puma", 3}}));
  ASSERT_EQ(plan.jobs.size(), 115u);
  // One mode per animation, balanced overall (39/38/38) and within each species (counts differ by <= 1).
  std::map<std::string, std::map<std::string, int>> modes_per_species;
  for (const auto& j : plan.jobs) {
    ++videos_per_mode[CameraModeName(j.camera_mode)];
    ++modes_per_species[j.species][CameraModeName(j.camera_mode)];
  }
  EXPECT_EQ(videos_per_mode, (std::map<std::string, int>{{"fixed", 38}, {"follow", 39}, {"orbit", 38}}));
  for (const auto& [species, m] : modes_per_species) {
    int lo = 1000, hi = 0;
    for (const char* mode : {"follow", "fixed", "orbit"}) {
      lo = std::min(lo, m.count(mode) ? m.at(mode) : 0);
      hi = std::max(hi, m.count(mode) ? m.at(mode) : 0);
    }
    EXPECT_LE(hi - lo, 1) << species;
  }
  // 109 eval + 6 ablation animations, stratified: dog 3, fox 2, puma 1, bear 0.
  std::map<std::string, int> ablation_per_species;
  int eval = 0;
  for (const auto& j : plan.jobs) {
    if (j.split == "ablation") ++ablation_per_species[j.species];
    eval += j.split == "eval";
  }
  EXPECT_EQ(eval, 109);
  EXPECT_EQ(ablation_per_species, (std::map<std::string, int>{{"dog", 3}, {"fox", 2}, {"puma", 1}}));
  for (const auto& [source, splits] : SplitsBySource(plan)) EXPECT_EQ(splits.size(), 1u) << source;
}

TEST_F(PresetFixture, AllModesKeepsAnimationsTogether) {
  options_.mode_policy = ModePolicy::kAll;
  Plan plan = MakePlan(options_);
  ASSERT_EQ(plan.jobs.size(), 345u);
  int ablation = 0;
  for (const auto& j : plan.jobs) ablation += j.split == "ablation";
  EXPECT_EQ(ablation, 18);  // 6 animations × 3 modes
  for (const auto& [source, splits] : SplitsBySource(plan)) EXPECT_EQ(splits.size(), 1u) << source;
  // The one-mode plan's jobs are a subset with identical parameters and splits.
  options_.mode_policy = ModePolicy::kOne;
  Plan one = MakePlan(options_);
  for (const auto& job : one.jobs) {
    auto it = std::find_if(plan.jobs.begin(), plan.jobs.end(), [&](const PlanJob& j) { return j.name == job.name; });
    ASSERT_NE(it, plan.jobs.end()) << job.name;
    EXPECT_EQ(it->ToJson().dump(), job.ToJson().dump());
  }
}

TEST_F(PresetFixture, UnrelatedSourcesDoNotChangeTheSelection) {
  const Plan before = MakePlan(options_);
  // Other species, excluded actions, a corrupt file, a horse: none may change the selection.
  Add("horseH1_walk");
  Add("deerD2_run");
  Add("aaaUnknown_walk");
  Add("foxZ9_swimming");
  Add("doggieZ9_fly");
  fs::path bad = testing::WriteSource(src_, "bearZ9_corrupt", anime_);
  fs::resize_file(bad, fs::file_size(bad) - 100);
  const Plan after = MakePlan(options_);
  ASSERT_EQ(after.jobs.size(), before.jobs.size());
  for (size_t i = 0; i < before.jobs.size(); ++i) EXPECT_EQ(after.jobs[i].ToJson().dump(), before.jobs[i].ToJson().dump());
}

TEST_F(PresetFixture, ShortfallNamesEverySpecies) {
  for (const char* name : {"bearA0_walk", "bearA0_run", "bearA0_trot"}) fs::remove_all(src_ / name);
  options_.targets = {{"dog", 61}, {"fox", 47}, {"puma", 13}, {"bear", 4}};
  paw4d::testing::ExpectError<ValueError>([&] { MakePlan(options_); }, "too few animations for the species targets");
  try {
    MakePlan(options_);
  } catch (const ValueError& e) {
    const std::string m = e.OneLine();
    EXPECT_NE(m.find("dog: 60 usable of 61 wanted (1 short; other dog sources excluded: 1 implausible_action)"),
              std::string::npos) << m;
    EXPECT_NE(m.find("bear: 3 usable of 4 wanted (1 short)"), std::string::npos) << m;
    EXPECT_EQ(m.find("fox:"), std::string::npos) << m;
  }
}

TEST_F(PresetFixture, AllowListAndExplicitAblationList) {
  WriteFileAtomic(dir_ / "allow.txt", "# only these\nfoxA*\npumaB*\n");
  WriteFileAtomic(dir_ / "ablation.txt", "foxA0_run\n");
  options_.allow_list = dir_ / "allow.txt";
  options_.ablation_list = dir_ / "ablation.txt";
  options_.targets = {{"fox", 3}, {"puma", 2}};
  Plan plan = MakePlan(options_);
  std::set<std::string> included;
  for (const auto& s : plan.sources)
    if (s.included) included.insert(s.name);
  ASSERT_EQ(included.size(), 5u);
  for (const auto& name : included) EXPECT_TRUE(name.rfind("foxA", 0) == 0 || name.rfind("pumaB", 0) == 0) << name;
  for (const auto& j : plan.jobs) EXPECT_EQ(j.split, j.source == "foxA0_run" ? "ablation" : "eval") << j.name;
  EXPECT_EQ(PlanToJson(plan)["options"]["allow_list"], Json::array({"foxA*", "pumaB*"}));
  // An ablation name that is not an included animation is a usage error.
  WriteFileAtomic(dir_ / "ablation.txt", "doggieA0_walk\n");
  paw4d::testing::ExpectError<UsageError>([&] { MakePlan(options_); }, "doggieA0_walk");
}

TEST(SpeciesTargets, ParseAndReject) {
  auto t = ParseSpeciesTargets("dog=51,fox=47,puma=13,bear=4");
  ASSERT_EQ(t.size(), 4u);
  EXPECT_EQ(t[2].species, "puma");
  EXPECT_EQ(t[2].animations, 13);
  int total = 0;
  for (const auto& x : PaperSpeciesTargets()) total += x.animations;
  EXPECT_EQ(total, 115);
  for (const char* bad : {"dog", "dog=", "=3", "dog=0", "dog=3x", "dog=3,,fox=2"})
    EXPECT_THROW(ParseSpeciesTargets(bad), UsageError) << bad;
}

}  // namespace
}  // namespace paw4d::gen

namespace paw4d::gen {
namespace {

// Every sampled job parameter lies in the range docs/generator.md documents (the numbers are
// written here from the docs, not read from PlanOptions, so a changed default without a changed
// page fails) and the samples spread over it: with n independent uniform draws the chance that
// none falls into the outer 15 % at one end is 0.85ⁿ (< 2e-3 for n ≥ 40; the keys are fixed, so
// the outcome is deterministic).
TEST(Plan, SampledParametersCoverTheDocumentedRanges) {
  paw4d::testing::TempDir dir;
  for (int i = 0; i < 40; ++i) testing::WriteSource(dir.path(), fmt::format("fox{:02d}_walk", i), testing::BoxAnimal(40, 30));
  PlanOptions o;
  o.source_dir = dir.path();
  const Plan plan = MakePlan(o);
  ASSERT_EQ(plan.jobs.size(), 120u);
  struct Range {
    double lo, hi;
    std::vector<double> samples;
  };
  const double deg = std::numbers::pi / 180;
  std::map<std::string, Range> ranges = {
      {"hdri_rotation", {0, 2 * std::numbers::pi, {}}}, {"hdri_strength", {0.8, 1.2, {}}},
      {"sun_strength", {2, 4, {}}},          {"terrain_relief", {0.3, 1.5, {}}},
      {"azimuth", {0, 2 * std::numbers::pi, {}}}, {"elevation", {5 * deg, 30 * deg, {}}},
      {"fov_x", {40 * deg, 65 * deg, {}}},    {"fill (follow, orbit)", {0.5, 0.75, {}}},
      {"fill (fixed)", {0.6, 0.85, {}}},       {"jitter_rotation", {0.1 * deg, 0.3 * deg, {}}},
      {"jitter_translation", {0.002, 0.005, {}}}, {"|orbit angle|", {60 * deg, 180 * deg, {}}},
      {"smoothing", {0.3, 0.8, {}}},          {"look-at offset radius", {0, 0.1, {}}}};
  int clockwise = 0;
  for (const PlanJob& job : plan.jobs) {
    const JobParams& p = job.params;
    ranges["hdri_rotation"].samples.push_back(p.hdri_rotation_rad);
    ranges["hdri_strength"].samples.push_back(p.hdri_strength);
    ranges["sun_strength"].samples.push_back(p.sun_strength);
    ranges["terrain_relief"].samples.push_back(p.terrain_relief_m);
    ranges["azimuth"].samples.push_back(p.azimuth_rad);
    ranges["elevation"].samples.push_back(p.elevation_rad);
    ranges["fov_x"].samples.push_back(p.fov_x_rad);
    ranges["smoothing"].samples.push_back(p.smoothing_s);
    ranges["look-at offset radius"].samples.push_back(p.target_offset.norm());
    if (job.camera_mode == CameraMode::kFixed) ranges["fill (fixed)"].samples.push_back(p.fill);
    else ranges["fill (follow, orbit)"].samples.push_back(p.fill);
    if (job.camera_mode == CameraMode::kOrbit) {
      ranges["|orbit angle|"].samples.push_back(std::abs(p.orbit_angle_rad));
      clockwise += p.orbit_angle_rad < 0;
      EXPECT_EQ(p.jitter_rotation_sigma_rad, 0.0);  // orbits have no jitter
      EXPECT_EQ(p.jitter_translation_sigma, 0.0);
    } else {
      ranges["jitter_rotation"].samples.push_back(p.jitter_rotation_sigma_rad);
      ranges["jitter_translation"].samples.push_back(p.jitter_translation_sigma);
      EXPECT_EQ(p.orbit_angle_rad, 0.0);
    }
  }
  for (const auto& [name, r] : ranges) {
    SCOPED_TRACE(name);
    ASSERT_GE(r.samples.size(), 40u);
    const auto [mn, mx] = std::minmax_element(r.samples.begin(), r.samples.end());
    EXPECT_GE(*mn, r.lo);
    EXPECT_LE(*mx, r.hi);
    EXPECT_LT(*mn, r.lo + 0.15 * (r.hi - r.lo));
    EXPECT_GT(*mx, r.hi - 0.15 * (r.hi - r.lo));
  }
  EXPECT_GT(clockwise, 5);  // both orbit directions occur
  EXPECT_LT(clockwise, 35);
}

}  // namespace
}  // namespace paw4d::gen
