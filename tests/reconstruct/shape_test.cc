// Shape stage (issue 8): multi-start alignment, model fit, ARAP refinement, bad input.
#include "reconstruct/shape_stage.h"

#include <gtest/gtest.h>

#include <set>

#include <cmath>
#include <random>

#include <Eigen/Geometry>

#include "core/errors.h"
#include "model/model.h"
#include "tests/reconstruct/test_model.h"
#include "tests/test_util.h"

namespace paw4d::recon {
namespace {

const model::ArticulatedModel& Toy() {
  static const model::ArticulatedModel m = testing::ToyQuadruped();
  return m;
}
const model::ArticulatedModel& Quadruped() {
  static const model::ArticulatedModel m = model::BuildQuadrupedModel();
  return m;
}

Mat3d RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

// A random similarity applied to the toy quadruped's vertices is recovered from the 24 starts.
TEST(ShapeStage, MultiStartIcpRecoversRandomSimilarities) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> us(0.5, 2.0), ut(-2, 2);
  const MatX3d src = model::Forward(Toy(), model::ModelParams::Zero(Toy())).vertices;
  const int trials = 20;
  int ok = 0;
  for (int k = 0; k < trials; ++k) {
    const Mat3d R = RandomRotation(rng);
    const double s = us(rng);
    const Vec3d t(ut(rng), ut(rng), ut(rng));
    MatX3d dst = ((s * (R * src.transpose())).colwise() + t).transpose();
    // A different sample of the surface: a strided half of the points.
    MatX3d dst_sub(dst.rows() / 2, 3);
    for (int i = 0; i < dst_sub.rows(); ++i) dst_sub.row(i) = dst.row(2 * i + 1);
    const RigidAlignment a = AlignMultiStart(src, dst_sub, true, 400, 1.0);
    const double rot_err = Eigen::AngleAxisd(a.rotation.transpose() * R).angle();
    const bool good = rot_err < 0.05 && std::abs(a.scale / s - 1) < 0.02 && (a.translation - t).norm() < 0.03 * s;
    ok += good;
  }
  const double rate = static_cast<double>(ok) / trials;
  std::printf("multi-start ICP success rate: %d / %d = %.0f%%\n", ok, trials, 100 * rate);
  EXPECT_GE(rate, 0.9);
}

TEST(ShapeStage, ApplySimilarityToParamsIsExact) {
  model::ModelParams p = model::ModelParams::Zero(Toy());
  p.pose(0, 2) = 0.4;
  p.pose(testing::kToyHead, 1) = 0.3;
  p.translation = Vec3d(0.2, -0.1, 0.05);
  p.scale = 1.3;
  std::mt19937 rng(3);
  const Mat3d R = RandomRotation(rng);
  const Vec3d t(0.5, 1.0, -0.3);
  const double s = 0.7;
  const MatX3d v = model::Forward(Toy(), p).vertices;
  const MatX3d expected = ((s * (R * v.transpose())).colwise() + t).transpose();
  const MatX3d got = model::Forward(Toy(), ApplySimilarityToParams(Toy(), p, s, R, t)).vertices;
  EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-9);
}

// Betas of the built-in quadruped are recovered from a model-generated mesh (Chamfer only).
TEST(ShapeStage, FitRecoversKnownBetas) {
  const auto& m = Quadruped();
  model::ModelParams truth = model::ModelParams::Zero(m);
  truth.betas << 0.8, -0.6, 0.5, 0.0, 0.4, -0.3, 0.0, 0.6, 0.0, -0.4;
  truth.pose(0, 2) = 0.3;
  truth.translation = Vec3d(0.3, 0.2, 0);
  const MatX3d target = model::Forward(m, truth).vertices;
  model::ModelParams init = truth;
  init.betas.setZero();
  ShapeFitOptions o;
  o.iterations = 300;
  o.learning_rate = 0.05;
  o.fit_pose = false;
  o.fit_global = false;
  o.fit_scale = false;
  o.keep = 1.0;
  o.beta_prior = 0;
  const ShapeFitResult r = FitModelToPoints(m, init, target, o);
  std::printf("betas fit: chamfer %.5f -> %.5f m, |beta error| = %.4f (|beta| = %.3f)\n", r.chamfer_before, r.chamfer_after,
              (r.params.betas - truth.betas).norm(), truth.betas.norm());
  EXPECT_LT(r.chamfer_after, 0.2 * r.chamfer_before);
  EXPECT_LT((r.params.betas - truth.betas).norm(), 0.15 * truth.betas.norm());
}

// ARAP keeps a rigidly moved target rigid. (The built-in quadruped: one connected,
// non-symmetric surface; the toy's separate ellipsoids could spin about their own symmetry axes
// at zero cost.)
// (a) A motion below the vertex spacing: closest points are the true correspondences and the
//     refined mesh equals the rigid motion of the source.
// (b) A larger motion (up to 5 cm, more than the 2–5 cm vertex spacing on the flat back): the
//     result stays rigid (a rigid motion of the source up to a small residual) and converges
//     onto the target. With a constant λ (data_weight_levels = 1) the flat back slides by one
//     vertex spacing onto the neighbours' target points and stays there (17 mm non-rigid
//     residual after 60 iterations, 14 mm after 1000): the coarse-to-fine λ avoids that.
TEST(ShapeStage, ArapFollowsRigidMotionRigidly) {
  const MatX3d src = model::Forward(Quadruped(), model::ModelParams::Zero(Quadruped())).vertices;
  auto moved = [&](double angle, const Vec3d& t) {
    const Mat3d R = Eigen::AngleAxisd(angle, Vec3d(0.3, 0.2, 1).normalized()).toRotationMatrix();
    return MatX3d(((R * src.transpose()).colwise() + t).transpose());
  };
  ArapOptions o;
  o.iterations = 60;
  o.data_weight = 0.05;  // too strong a data term (e.g. 0.2) snaps dense regions to wrong points
  o.max_distance = 0.2;
  {
    const MatX3d dst = moved(0.004, Vec3d(0.002, -0.001, 0.001));
    const MatX3d out = ArapRefine(src, Quadruped().faces, dst, o);
    const double err = (out - dst).rowwise().norm().maxCoeff(), motion = (src - dst).rowwise().norm().maxCoeff();
    std::printf("ARAP small rigid motion: max vertex error %.6f m (motion up to %.5f m)\n", err, motion);
    EXPECT_LT(err, 0.01 * motion);
  }
  {
    const MatX3d dst = moved(0.05, Vec3d(0.01, -0.008, 0.005));
    const MatX3d out = ArapRefine(src, Quadruped().faces, dst, o);
    // Best rigid motion of the source onto the result (Umeyama, no scale).
    const Eigen::Matrix4d T = Eigen::umeyama(src.transpose(), out.transpose(), false);
    const MatX3d rigid = ((T.topLeftCorner<3, 3>() * src.transpose()).colwise() + T.topRightCorner<3, 1>()).transpose();
    const double nonrigid = (out - rigid).rowwise().norm().maxCoeff();
    const double before = TrimmedChamfer(src, dst, 1.0), after = TrimmedChamfer(out, dst, 1.0);
    std::printf("ARAP larger rigid motion: non-rigid residual %.5f m, chamfer %.5f -> %.5f m\n", nonrigid, before, after);
    EXPECT_LT(nonrigid, 0.001);
    EXPECT_LT(after, 0.1 * before);
    EXPECT_LT((out - dst).rowwise().norm().maxCoeff(), 0.01 * (src - dst).rowwise().norm().maxCoeff());
  }
}

// The stiffness schedule: λ levels rise monotonically over the first half, the second half
// and the last iteration are the final level, every level is used when there are enough
// iterations, and one level means a constant λ.
TEST(ShapeStage, ArapDataLevelsRiseOverTheFirstHalf) {
  for (int iterations : {1, 2, 7, 15, 60}) {
    const int levels = 4;
    std::vector<int> used(levels, 0);
    int previous = 0;
    for (int it = 0; it < iterations; ++it) {
      const int level = ArapDataLevel(it, iterations, levels);
      ASSERT_GE(level, previous) << iterations;
      ASSERT_LT(level, levels);
      if (2 * it >= iterations) {
        EXPECT_EQ(level, levels - 1) << it << " of " << iterations;
      }
      ++used[level];
      previous = level;
    }
    EXPECT_EQ(previous, levels - 1) << iterations;
    if (iterations >= 2 * (levels - 1)) {
      for (int l = 0; l < levels; ++l) EXPECT_GT(used[l], 0) << "level " << l << " of " << iterations;
    }
  }
  for (int it = 0; it < 15; ++it) EXPECT_EQ(ArapDataLevel(it, 15, 1), 0);
  ArapOptions bad;
  bad.data_weight_levels = 0;
  const MatX3d v = model::Forward(Quadruped(), model::ModelParams::Zero(Quadruped())).vertices;
  EXPECT_THROW(ArapRefine(v, Quadruped().faces, v, bad), ValueError);
}

// Offsets in the rest frame reproduce the refined posed vertices exactly.
TEST(ShapeStage, RestOffsetsRoundTrip) {
  model::ModelParams p = model::ModelParams::Zero(Toy());
  p.pose(0, 2) = 0.7;
  p.pose(testing::kToyLegLF, 1) = 0.4;
  p.scale = 1.2;
  const model::ModelOutput f = model::Forward(Toy(), p);
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 0.01);
  MatX3d refined = f.vertices;
  for (int i = 0; i < refined.rows(); ++i)
    for (int c = 0; c < 3; ++c) refined(i, c) += n(rng);
  const MatX3d off = RestOffsetsFromPosed(Toy(), f, refined);
  EXPECT_LT((PosedWithOffsets(Toy(), p, off) - refined).cwiseAbs().maxCoeff(), 1e-9);
}

// The whole stage on a partial view of a posed, rotated, head↔tail-flipped toy.
TEST(ShapeStage, StageImprovesChamferOnFlippedTarget) {
  model::ModelParams truth = model::ModelParams::Zero(Toy());
  truth.betas << 1.0;
  truth.pose(0, 2) = M_PI;  // head↔tail flip relative to the initial model
  truth.translation = Vec3d(1.0, 0.5, 0);
  const MatX3d target = model::Forward(Toy(), truth).vertices;
  ShapeStageOptions o;
  o.fit.iterations = 150;
  o.arap.iterations = 10;
  const ShapeResult r = RunShapeStage(Toy(), model::ModelParams::Zero(Toy()), target, o);
  const double c0 = r.report["chamfer_initial_m"].get<double>();
  const double c3 = r.report["arap"]["chamfer_after_m"].get<double>();
  std::printf("stage: %s\n", r.report.dump().c_str());
  EXPECT_LT(c3, 0.1 * c0);
  EXPECT_LT(r.report["model_fit"]["chamfer_after_m"].get<double>(), 0.01);
  EXPECT_EQ(r.offsets.rows(), Toy().num_vertices());
  ::paw4d::testing::TempDir dir;
  WriteShapeResult(dir.path(), r);
  EXPECT_TRUE(fs::exists(dir.path() / "shape.npz"));
  EXPECT_TRUE(fs::exists(dir.path() / "shape_report.json"));
  const ShapeFile back = ReadShapeFile(dir.path(), Toy());
  EXPECT_LT((back.betas - r.betas).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((back.offsets - r.offsets).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_THROW(ReadShapeFile(dir.path(), Quadruped()), FormatError);  // wrong model
}

TEST(ShapeStage, BadReferenceGeometryIsValueError) {
  const model::ModelParams p = model::ModelParams::Zero(Toy());
  EXPECT_THROW(RunShapeStage(Toy(), p, MatX3d(0, 3)), ValueError);
  MatX3d nan_pts = MatX3d::Random(200, 3);
  nan_pts(17, 1) = std::nan("");
  EXPECT_THROW(RunShapeStage(Toy(), p, nan_pts), ValueError);
  const MatX3d tiny = MatX3d::Random(200, 3) * 1e-6;
  try {
    RunShapeStage(Toy(), p, tiny);
    FAIL() << "expected ValueError";
  } catch (const ValueError& e) {
    EXPECT_NE(std::string(e.what()).find("too small"), std::string::npos) << e.what();
  }
}

TEST(ShapeStage, BackProjectAndReferenceFrame) {
  Camera cam;
  cam.intrinsics = Intrinsics::FromFocal(50, 40, 30);
  cam.world_from_camera = LookAt(Vec3d(0.3, -2, 1), Vec3d(0, 0, 0.2), cam.intrinsics).world_from_camera;
  // Planar depth varying per pixel (exact in float32: multiples of 1/64).
  cv::Mat depth(30, 40, CV_32F), mask(30, 40, CV_8U, cv::Scalar(0));
  for (int v = 0; v < 30; ++v)
    for (int u = 0; u < 40; ++u) depth.at<float>(v, u) = 1.5f + static_cast<float>(u + 2 * v) / 64.0f;
  mask(cv::Rect(10, 8, 12, 10)).setTo(255);
  const MatX3d pts = BackProjectDepth(depth, mask, cam);
  ASSERT_EQ(pts.rows(), 120);
  // Each point projects back onto the centre of one mask pixel, at that pixel's depth, and
  // every mask pixel gets exactly one point (world frame: the camera is not the identity).
  std::set<std::pair<int, int>> pixels;
  for (int i = 0; i < pts.rows(); ++i) {
    const Vec3d x = pts.row(i).transpose();
    const Vec2d uv = cam.Project(x);
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    EXPECT_NEAR(uv.x(), u, 1e-9);
    EXPECT_NEAR(uv.y(), v, 1e-9);
    ASSERT_TRUE(u >= 10 && u < 22 && v >= 8 && v < 18) << u << "," << v;
    EXPECT_NEAR(cam.CameraFromWorld(x).z(), depth.at<float>(v, u), 1e-12);
    pixels.insert({u, v});
  }
  EXPECT_EQ(pixels.size(), 120u);
  EXPECT_THROW(BackProjectDepth(depth, cv::Mat(10, 10, CV_8U), cam), ValueError);
  cv::Mat border = mask.clone();
  border(cv::Rect(0, 0, 20, 20)).setTo(255);  // larger but touches the border
  cv::Mat small(30, 40, CV_8U, cv::Scalar(0));
  small(cv::Rect(15, 12, 3, 3)).setTo(255);
  EXPECT_EQ(ChooseReferenceFrame({small, border, mask}), 1);  // mask is < 60% of border's area
  EXPECT_EQ(ChooseReferenceFrame({small, border, mask}, 4, 0.25), 2);
  EXPECT_EQ(ChooseReferenceFrame({border}), 0);
  EXPECT_THROW(ChooseReferenceFrame({cv::Mat(30, 40, CV_8U, cv::Scalar(0))}), ValueError);
}

}  // namespace
}  // namespace paw4d::recon
