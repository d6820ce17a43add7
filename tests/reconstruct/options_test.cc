// Check() of the reconstruction's stage option structs and of the fit configuration: the
// defaults pass, a bad value throws one ValueError naming the field (or the flag / configuration
// key that sets it), the stage functions call it first, and `paw4d-recon run` rejects a bad value
// of a nested stage option with one usage-error line before it reads or writes anything.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/errors.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "reconstruct/fitter.h"
#include "reconstruct/fused_shape.h"
#include "reconstruct/imported_features.h"
#include "reconstruct/pipeline.h"
#include "reconstruct/reference_stage.h"
#include "reconstruct/rsc.h"
#include "reconstruct/sequence_inputs.h"
#include "reconstruct/shape_stage.h"
#include "reconstruct/soft_raster.h"
#include "tests/test_util.h"

namespace paw4d::recon {
namespace {

using paw4d::testing::ExpectError;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(StageOptionChecks, DefaultsPass) {
  EXPECT_NO_THROW(ShapeFitOptions{}.Check());
  EXPECT_NO_THROW(ArapOptions{}.Check());
  EXPECT_NO_THROW(ShapeStageOptions{}.Check());
  EXPECT_NO_THROW(RscOptions{}.Check());
  EXPECT_NO_THROW(SoftRasterOptions{}.Check());
  EXPECT_NO_THROW(ReferenceStageOptions{}.Check());
  EXPECT_NO_THROW(SequenceInputOptions{}.Check());
  EXPECT_NO_THROW(ShapeFusionOptions{}.Check());
  EXPECT_NO_THROW(ImportedFeatureOptions{}.Check());
  EXPECT_NO_THROW(FitConfig{}.Check());
  EXPECT_NO_THROW(FitConfig::Default().Check());
  // The values the tests, the docs' example configuration and the sweeps use.
  RscOptions rsc;
  rsc.radius = 10, rsc.tau = 0.005, rsc.max_spread = 0, rsc.eta = 0.5;
  EXPECT_NO_THROW(rsc.Check());
  ShapeFitOptions fit;
  fit.keep = 1.0;
  EXPECT_NO_THROW(fit.Check());
  ShapeFusionOptions fusion;
  fusion.frames = 1;  // off
  EXPECT_NO_THROW(fusion.Check());
}

TEST(StageOptionChecks, ShapeStageFamily) {
  ShapeFitOptions fit;
  fit.keep = 0;
  ExpectError<ValueError>([&] { fit.Check(); }, "ShapeFitOptions.keep must be in (0, 1] (got 0)");
  fit = {};
  fit.iterations = -1;
  ExpectError<ValueError>([&] { fit.Check(); }, "ShapeFitOptions.iterations must be >= 0 (got -1)");
  fit = {};
  fit.beta_prior = kNaN;
  ExpectError<ValueError>([&] { fit.Check(); }, "ShapeFitOptions.beta_prior");
  fit = {};
  fit.use_view = true;
  fit.view_center = Vec3d(kNaN, 0, 0);
  ExpectError<ValueError>([&] { fit.Check(); }, "ShapeFitOptions.view_center");

  ArapOptions arap;
  arap.data_weight_levels = 31;  // the first level's λ would shift 1 by 30 bits and more
  ExpectError<ValueError>([&] { arap.Check(); }, "ArapOptions.data_weight_levels must be in [1, 30] (got 31)");
  arap = {};
  arap.max_distance = 0;
  ExpectError<ValueError>([&] { arap.Check(); }, "ArapOptions.max_distance");

  // The stage checks its nested structs; ARAP's only when it runs.
  ShapeStageOptions stage;
  stage.arap.iterations = -3;
  ExpectError<ValueError>([&] { stage.Check(); }, "ArapOptions.iterations must be >= 0 (got -3)");
  stage.refine = false;
  EXPECT_NO_THROW(stage.Check());
  stage.fit.learning_rate = -0.1;
  ExpectError<ValueError>([&] { stage.Check(); }, "ShapeFitOptions.learning_rate");
  stage = {};
  stage.max_points = 2;
  ExpectError<ValueError>([&] { stage.Check(); }, "ShapeStageOptions.max_points must be >= 3 (got 2)");

  // The stage functions check before they use the options.
  ArapOptions bad;
  bad.data_weight = -1;
  MatX3d v(3, 3);
  v << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  MatX3i f(1, 3);
  f << 0, 1, 2;
  ExpectError<ValueError>([&] { ArapRefine(v, f, v, bad); }, "ArapOptions.data_weight must be finite and > 0 (got -1)");
}

TEST(StageOptionChecks, RscAndSoftRasterFamily) {
  RscOptions rsc;
  rsc.tau = 0;
  ExpectError<ValueError>([&] { rsc.Check(); }, "RscOptions.tau must be finite and > 0 (got 0)");
  rsc = {};
  rsc.eta = 1.5;
  ExpectError<ValueError>([&] { rsc.Check(); }, "RscOptions.eta (cosine similarity) must be in [-1, 1] (got 1.5)");
  rsc = {};
  rsc.radius = -1;
  ExpectError<ValueError>([&] { rsc.Check(); }, "RscOptions.radius");
  rsc = {};
  rsc.max_spread = kNaN;
  ExpectError<ValueError>([&] { rsc.Check(); }, "RscOptions.max_spread");
  // FindMatches checks first, whatever the inputs.
  rsc = {};
  rsc.tau = -1;
  ExpectError<ValueError>([&] { FindMatches(MatchablePixels{}, MatXd(0, 2), MatXd(0, 0), {}, rsc); }, "RscOptions.tau");

  SoftRasterOptions soft;
  soft.prob_eps = 0.5;  // log(1/ε − 1) = 0: no influence radius
  ExpectError<ValueError>([&] { soft.Check(); }, "SoftRasterOptions.prob_eps must be in (0, 0.5) (got 0.5)");
  soft = {};
  soft.sigma_px2 = 0;
  ExpectError<ValueError>([&] { soft.Check(); }, "SoftRasterOptions.sigma_px2");
  soft = {};
  soft.tile_size = 3;
  ExpectError<ValueError>([&] { soft.Check(); }, "SoftRasterOptions.tile_size (pixels) must be >= 4 (got 3)");
  soft = {};
  soft.near = -1e-3;
  ExpectError<ValueError>([&] { soft.Check(); }, "SoftRasterOptions.near");
}

TEST(StageOptionChecks, ReferenceStageInputsAndFusionFamily) {
  ReferenceStageOptions ref;
  ref.frame = -2;
  ExpectError<ValueError>([&] { ref.Check(); }, "--reference-frame must be >= -1 (got -2)");
  ref = {};
  ref.bake_views = 0;
  ExpectError<ValueError>([&] { ref.Check(); }, "ReferenceStageOptions.bake_views must be >= 1 (got 0)");
  ref = {};
  ref.rsc.eta = -2;  // nested
  ExpectError<ValueError>([&] { ref.Check(); }, "RscOptions.eta");
  ref = {};
  ref.shape.fit.keep = 2;  // nested twice
  ExpectError<ValueError>([&] { ref.Check(); }, "ShapeFitOptions.keep");

  SequenceInputOptions in;
  in.fit_size = 8;
  ExpectError<ValueError>([&] { in.Check(); }, "--fit-size (pixels) must be >= 16 (got 8)");
  in = {};
  in.edge_eps = 0;
  ExpectError<ValueError>([&] { in.Check(); }, "edge_eps must be finite and > 0 (got 0)");
  // LoadSequenceInputs checks before it looks at the folder.
  in = {};
  in.fit_size = 0;
  ExpectError<ValueError>([&] { LoadSequenceInputs("/nonexistent/seq", in, model::ArticulatedModel{}); }, "--fit-size");

  ShapeFusionOptions fusion;
  fusion.stride = 0;
  ExpectError<ValueError>([&] { fusion.Check(); }, "ShapeFusionOptions.stride (pixels) must be >= 1 (got 0)");
  fusion = {};
  fusion.max_distance = kNaN;
  ExpectError<ValueError>([&] { fusion.Check(); }, "ShapeFusionOptions.max_distance");

  ImportedFeatureOptions features;
  features.max_channels = 0;
  ExpectError<ValueError>([&] { features.Check(); }, "ImportedFeatureOptions.max_channels must be >= 1 (got 0)");
  features = {};
  features.max_pca_cells = 16;  // fewer cells than the 32 PCA components
  ExpectError<ValueError>([&] { features.Check(); }, "ImportedFeatureOptions.max_pca_cells must be >= 32 (got 16)");
}

TEST(StageOptionChecks, FitConfigNamesTheKey) {
  FitConfig c = FitConfig::Default();
  c.lr_final_fraction = 1.5;
  ExpectError<ValueError>([&] { c.Check(); }, "lr_final_fraction must be in [0, 1] (got 1.5)");
  c = FitConfig::Default();
  c.weights["dice"] = -1;
  ExpectError<ValueError>([&] { c.Check(); }, "weights.dice must be >= 0 (got -1)");
  c = FitConfig::Default();
  c.adam_eps = 0;
  ExpectError<ValueError>([&] { c.Check(); }, "adam_eps must be finite and > 0 (got 0)");
  c = FitConfig::Default();
  c.log_every = -1;
  ExpectError<ValueError>([&] { c.Check(); }, "log_every must be >= 0 (got -1)");
  c = FitConfig::Default();
  c.depth_points_margin_px = -1;
  ExpectError<ValueError>([&] { c.Check(); }, "depth_points_margin_px must be in [0, 64] pixels (got -1)");
  c = FitConfig::Default();
  c.MergeJson(Json{{"depth_points_margin_px", 3}}, "fit.json");
  EXPECT_EQ(c.depth_points_margin_px, 3);
  EXPECT_EQ(c.ToJson()["depth_points_margin_px"], 3);
  c = FitConfig::Default();
  c.temporal_ramp_iterations = -5;
  ExpectError<ValueError>([&] { c.Check(); }, "temporal_ramp_iterations");
  c = FitConfig::Default();
  c.lr_offsets = -0.1;
  ExpectError<ValueError>([&] { c.Check(); }, "lr_offsets must be >= 0 (got -0.1)");
  c = FitConfig::Default();
  c.offsets_start_iteration = -1;
  ExpectError<ValueError>([&] { c.Check(); }, "offsets_start_iteration must be >= 0 (got -1)");
  // A --config file: a FormatError naming the file and the key.
  c = FitConfig::Default();
  ExpectError<FormatError>([&] { c.MergeJson(Json{{"patience", 0}}, "fit.json"); }, "fit.json: patience must be >= 1 (got 0)");
  c = FitConfig::Default();
  ExpectError<FormatError>([&] { c.MergeJson(Json{{"lr_betas", -0.5}}, "fit.json"); }, "lr_betas must be >= 0 (got -0.5)");
  // FitSequence checks first (here before it looks at the empty input).
  c = FitConfig::Default();
  c.sigma_end_px2 = -1;
  ExpectError<ValueError>([&] { FitSequence(SequenceFitInput{}, c); }, "sigma_end_px2");
}

// The offsets' flags of `paw4d-recon run`: contradictions and bad values are usage errors naming
// the flag; valid ones override the configuration.
TEST(StageOptionChecks, FitOffsetsFlags) {
  RunOptions o;
  o.seq = "data/seq";
  o.out = "pred";
  o.fit_offsets = o.no_fit_offsets = true;
  ExpectError<UsageError>([&] { o.Check(); }, "--fit-offsets and --no-fit-offsets contradict each other");
  o.no_fit_offsets = false;
  o.offsets_start = -3;
  ExpectError<UsageError>([&] { o.Check(); }, "--offsets-start");
  o.offsets_start = 20;
  o.lr_offsets = -0.5;
  ExpectError<UsageError>([&] { o.Check(); }, "--lr-offsets");
  o.lr_offsets = 0.01;
  EXPECT_NO_THROW(o.Check());
  const FitConfig c = EffectiveConfig(o);
  EXPECT_TRUE(c.fit_offsets);
  EXPECT_EQ(c.offsets_start_iteration, 20);
  EXPECT_EQ(c.lr_offsets, 0.01);
  RunOptions defaults;
  EXPECT_TRUE(EffectiveConfig(defaults).fit_offsets);  // on by default since the dev sweep
  defaults.no_fit_offsets = true;
  EXPECT_FALSE(EffectiveConfig(defaults).fit_offsets);
}

// `paw4d-recon run` with a bad value of a nested stage option (--reference-frame feeds
// ReferenceStageOptions::frame): exit code 2, one line on stderr naming the flag, nothing written.
TEST(StageOptionChecks, ReconCommandRejectsANestedValueBeforeAnyWork) {
  paw4d::testing::TempDir dir;
  const fs::path out = dir / "pred";
  const fs::path err = dir / "stderr.txt";
  const std::string command = paw4d::testing::ToolPath("paw4d-recon") + " run --seq " + (dir / "nonexistent_seq").string() +
                              " --out " + out.string() + " --reference-frame -2 2> " + err.string();
  EXPECT_EQ(paw4d::testing::RunCommand(command), 2) << command;
  const std::string s = ReadFileBytes(err);
  EXPECT_NE(s.find("--reference-frame must be >= -1 (got -2)"), std::string::npos) << s;
  EXPECT_EQ(std::count(s.begin(), s.end(), '\n'), 1) << s;
  EXPECT_FALSE(fs::exists(out)) << "the command wrote before checking its options";

  // --fit-size feeds SequenceInputOptions.
  const std::string small = paw4d::testing::ToolPath("paw4d-recon") + " run --seq " + (dir / "nonexistent_seq").string() +
                            " --out " + out.string() + " --fit-size 8 2> " + err.string();
  EXPECT_EQ(paw4d::testing::RunCommand(small), 2);
  const std::string s2 = ReadFileBytes(err);
  EXPECT_NE(s2.find("--fit-size (pixels) must be >= 16 (got 8)"), std::string::npos) << s2;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace paw4d::recon
