#include "reconstruct/initialisation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/errors.h"
#include "tests/reconstruct/test_model.h"

namespace paw4d::recon {
namespace {

const model::ArticulatedModel& Model() {
  static const model::ArticulatedModel m = testing::ToyQuadruped();
  return m;
}

// Frames of the toy in its rest pose at heading `yaw` (rad about world +Z), walking along x,
// seen by a camera on −y that looks along +y (a side view: a heading and its mirror through the
// view plane, yaw and −yaw, have nearly the same silhouette). Mask and planar depth from the core
// rasteriser (an independent implementation).
std::vector<FrameObservation> SideViewFrames(double yaw, int frames, int size) {
  std::vector<FrameObservation> obs;
  const Intrinsics k = Intrinsics::FromFocal(1.2 * size, size, size);
  for (int t = 0; t < frames; ++t) {
    FrameParams p;
    p.pose = MatX3d::Zero(Model().num_joints(), 3);
    p.pose(0, 2) = yaw;
    p.translation = Vec3d(0.05 * t, 0, 0);
    const model::ModelOutput body = PoseModel(Model(), Eigen::VectorXd(), 1.0, p);
    const Vec3d centre(0.05 * t, 0, 0.4);
    const Camera cam = LookAt(centre + Vec3d(0, -2.4, 0.3), centre, k);
    obs.push_back(testing::RasterObservation(cam, body.vertices, Model().faces, size));
  }
  return obs;
}

double WrappedDifference(double a, double b) { return std::remainder(a - b, 2 * std::numbers::pi); }

TEST(InitialisationTest, DepthConsistentIoUCountsOnlyPixelsWhoseDepthAgrees) {
  // Pixels: 0 both, depth equal; 1 both, depth 0.3 off; 2 both, no observed depth; 3 both, NaN
  // observed depth; 4 prediction only; 5 mask only; 6 neither.
  const std::vector<uint8_t> coverage = {1, 1, 1, 1, 1, 0, 0};
  const std::vector<uint8_t> mask = {1, 1, 1, 1, 0, 1, 0};
  const std::vector<double> rendered = {2.0, 2.3, 2.0, 2.0, 2.0, 0.0, 0.0};
  const std::vector<double> observed = {2.0, 2.0, 0.0, std::nan(""), 0.0, 2.0, 0.0};
  // Union = pixels 0..5 (6); shared within 0.1: 0, 2, 3 → 3/6; within 0.5 also 1 → 4/6.
  EXPECT_DOUBLE_EQ(DepthConsistentIoU(coverage, rendered, mask, observed, 0.1), 3.0 / 6.0);
  EXPECT_DOUBLE_EQ(DepthConsistentIoU(coverage, rendered, mask, observed, 0.5), 4.0 / 6.0);
  // Without observed depth it is the mask IoU (4 shared of 6), equal to MaskIoU.
  EXPECT_DOUBLE_EQ(DepthConsistentIoU(coverage, rendered, mask, {}, 0.1), 4.0 / 6.0);
  EXPECT_DOUBLE_EQ(DepthConsistentIoU(coverage, rendered, mask, {}, 0.1), MaskIoU(coverage, mask));
  EXPECT_DOUBLE_EQ(DepthConsistentIoU({0, 0}, {0, 0}, {0, 0}, {}, 0.1), 0.0);
  EXPECT_THROW(DepthConsistentIoU(coverage, rendered, mask, {1.0, 2.0}, 0.1), ValueError);
  EXPECT_THROW(DepthConsistentIoU({1}, rendered, mask, observed, 0.1), ValueError);
}

// The mirrored heading (−yaw in this side view) has almost the same silhouette, so the mask IoU
// alone cannot tell them apart; the depth does, in any world scale (the tolerance is relative to
// the model's size). The dev bear's initialisation picked such a wrong heading by mask IoU
// (docs/reconstruction.md "Level 0").
TEST(InitialisationTest, DepthTellsAHeadingFromItsMirrorThroughTheViewPlane) {
  const int yaws = 8, size = 64;
  int blind_wrong = 0;
  for (const double truth : {std::numbers::pi / 4, -std::numbers::pi / 4, 3 * std::numbers::pi / 4}) {
    const std::vector<FrameObservation> frames = SideViewFrames(truth, 3, size);
    const std::vector<FrameParams> init = InitialiseFromMasks(Model(), Eigen::VectorXd(), frames, yaws);
    ASSERT_EQ(init.size(), frames.size());
    for (const FrameParams& p : init) EXPECT_NEAR(WrappedDifference(p.pose(0, 2), truth), 0.0, 1e-9) << "truth " << truth;

    // Without depth (the mask IoU alone) the choice is not the truth: the test fails if the
    // initialisation ignores the depth.
    std::vector<FrameObservation> no_depth = frames;
    for (auto& o : no_depth) o.depth.clear();
    const std::vector<FrameParams> blind = InitialiseFromMasks(Model(), Eigen::VectorXd(), no_depth, yaws);
    blind_wrong += std::abs(WrappedDifference(blind[0].pose(0, 2), truth)) > 1e-6;
  }
  EXPECT_GE(blind_wrong, 2) << "the mask IoU alone should miss these headings (measured: 2 of 3)";
}

// The initial root rotations are axis-angles with |θ| ≤ π: a heading stored as 315° instead of −45°
// makes the root's tilt and roll respond to an Adam step 7× less (sin(|θ|/2)/(|θ|/2) = 0.14).
// Truths whose nearest candidate lies above π (225°, 270°, 315°) fail without the wrap.
TEST(InitialisationTest, InitialHeadingsAreWrappedToMinusPiPi) {
  for (const double truth : {-std::numbers::pi / 4, -std::numbers::pi / 2, -3 * std::numbers::pi / 4}) {
    const std::vector<FrameParams> init = InitialiseFromMasks(Model(), Eigen::VectorXd(), SideViewFrames(truth, 3, 64), 8);
    for (const FrameParams& p : init) {
      EXPECT_GT(p.pose(0, 2), -std::numbers::pi) << "truth " << truth;
      EXPECT_LE(p.pose(0, 2), std::numbers::pi) << "truth " << truth;
      EXPECT_LE(p.pose.row(0).norm(), std::numbers::pi + 1e-12) << "truth " << truth;
    }
  }
}

// --both-ends' second start: the body turned by π about +Z through its rest bounding-box centre.
// The centre keeps its world place, every other vertex is mirrored through the vertical axis
// through it (x, y → 2c − x, 2c − y, same height), the joints' angles are kept, and turning twice
// gives the start back.
TEST(InitialisationTest, TurnedEndToEndSwapsHeadAndTailInPlace) {
  std::vector<FrameParams> init(2);
  for (int t = 0; t < 2; ++t) {
    init[t].pose = MatX3d::Zero(Model().num_joints(), 3);
    init[t].pose(0, 2) = t == 0 ? 0.0 : 2.5;  // a heading of 0 turns to exactly π
    init[t].pose(1, 0) = 0.2;                 // a bent joint is carried unchanged
    init[t].translation = Vec3d(0.3 * t, -0.1, 0.05);
  }
  const std::vector<FrameParams> turned = TurnedEndToEnd(Model(), Eigen::VectorXd(), 1.0, init);
  const std::vector<FrameParams> back = TurnedEndToEnd(Model(), Eigen::VectorXd(), 1.0, turned);
  for (int t = 0; t < 2; ++t) {
    const model::ModelOutput a = PoseModel(Model(), Eigen::VectorXd(), 1.0, init[t]);
    const model::ModelOutput b = PoseModel(Model(), Eigen::VectorXd(), 1.0, turned[t]);
    const model::ModelOutput c = PoseModel(Model(), Eigen::VectorXd(), 1.0, back[t]);
    // The posed rest centre: where the rest bounding-box centre goes under the root's motion.
    Vec3d root;
    const Vec3d centre = ModelCentre(Model(), Eigen::VectorXd(), 1.0, nullptr, &root);
    const Mat3d r = model::AxisAngleToMatrix(init[t].pose.row(0).transpose());
    const Vec3d placed = init[t].translation + root + r * (centre - root);
    for (int v = 0; v < a.vertices.rows(); ++v) {
      const Vec3d x = a.vertices.row(v).transpose(), y = b.vertices.row(v).transpose();
      EXPECT_NEAR((x + y - 2 * placed).head<2>().norm(), 0.0, 1e-9) << "vertex " << v;
      EXPECT_NEAR(x.z(), y.z(), 1e-9) << "vertex " << v;
      EXPECT_NEAR((c.vertices.row(v) - a.vertices.row(v)).norm(), 0.0, 1e-9) << "vertex " << v;
    }
    EXPECT_EQ(turned[t].pose.bottomRows(Model().num_joints() - 1), init[t].pose.bottomRows(Model().num_joints() - 1));
    EXPECT_LE(turned[t].pose.row(0).norm(), std::numbers::pi + 1e-12);
  }
}

// A body walking along its heading at a known speed: path length and agreement have their
// closed-form values, and turning it end to end flips the agreement's sign.
std::vector<FrameParams> Walking(double heading, double direction, double step, int frames) {
  std::vector<FrameParams> walk(frames);
  for (int t = 0; t < frames; ++t) {
    walk[t].pose = MatX3d::Zero(Model().num_joints(), 3);
    walk[t].pose(0, 2) = heading;
    walk[t].translation = Vec3d(std::cos(direction), std::sin(direction), 0) * step * t + Vec3d(0, 0, 0.01 * (t % 2));
  }
  return walk;
}

TEST(InitialisationTest, TravelAlongHeadingHasItsClosedFormValues) {
  const TravelDirection ahead = TravelAlongHeading(Walking(0.4, 0.4, 0.05, 10));
  EXPECT_NEAR(ahead.path_length, 9 * 0.05, 1e-12);  // the vertical bob does not count
  EXPECT_NEAR(ahead.agreement, 1.0, 1e-12);
  EXPECT_NEAR(TravelAlongHeading(Walking(0.4 + std::numbers::pi, 0.4, 0.05, 10)).agreement, -1.0, 1e-12);
  EXPECT_NEAR(TravelAlongHeading(Walking(0.4 + std::numbers::pi / 2, 0.4, 0.05, 10)).agreement, 0.0, 1e-12);
  EXPECT_NEAR(TravelAlongHeading(Walking(0.4, 0.4 + std::numbers::pi / 3, 0.05, 10)).agreement, 0.5, 1e-12);
  const TravelDirection turned = TravelAlongHeading(TurnedEndToEnd(Model(), Eigen::VectorXd(), 1.0, Walking(0.4, 0.4, 0.05, 10)));
  EXPECT_NEAR(turned.agreement, -1.0, 1e-9);
  EXPECT_NEAR(turned.path_length, ahead.path_length, 1e-9);  // the turn keeps the centre's place
  EXPECT_EQ(TravelAlongHeading(Walking(0.4, 0.4, 0.0, 10)).agreement, 0.0);  // standing still
  EXPECT_EQ(TravelAlongHeading(Walking(0.4, 0.4, 0.05, 2)).agreement, 0.0);  // no interior frame
}

TEST(InitialisationTest, ChooseEndKeepsTheFitMovingHeadFirstElseTheLowerLoss) {
  const TravelDirection forwards{2.0, 0.96}, backwards{2.0, -0.96}, sideways{2.0, 0.3}, short_walk{0.4, 0.96};
  const double length = 1.0;
  // Travel decides when both fits move along their axis in opposite senses, whatever the losses.
  EXPECT_FALSE(ChooseEnd(0.55, false, forwards, 0.50, false, backwards, length).keep_turned);
  EXPECT_TRUE(ChooseEnd(0.50, false, backwards, 0.55, false, forwards, length).keep_turned);
  EXPECT_STREQ(ChooseEnd(0.55, false, forwards, 0.50, false, backwards, length).decided_by, "direction of travel");
  // Sideways, too short or not opposite: the loss decides.
  EXPECT_TRUE(ChooseEnd(0.55, false, sideways, 0.50, false, TravelDirection{2.0, -0.3}, length).keep_turned);
  EXPECT_TRUE(ChooseEnd(0.55, false, short_walk, 0.50, false, TravelDirection{0.4, -0.96}, length).keep_turned);
  EXPECT_FALSE(ChooseEnd(0.50, false, forwards, 0.55, false, forwards, length).keep_turned);
  EXPECT_STREQ(ChooseEnd(0.50, false, sideways, 0.55, false, sideways, length).decided_by, "loss");
  EXPECT_TRUE(ChooseEnd(0.55, false, forwards, 0.50, false, backwards, length, /*travel_decides=*/false).keep_turned);
  // A diverged fit never wins.
  EXPECT_FALSE(ChooseEnd(0.55, false, backwards, 0.50, true, forwards, length).keep_turned);
  EXPECT_TRUE(ChooseEnd(0.50, true, forwards, 0.55, false, backwards, length).keep_turned);
}

TEST(InitialisationTest, HeadingChoiceDoesNotDependOnTheWorldScale) {
  // The same scene in a world scaled by s (cameras' centres and depth times s, model scale s):
  // the chosen candidate is the same for every s.
  const std::vector<FrameObservation> frames = SideViewFrames(std::numbers::pi / 4, 2, 64);
  const std::vector<FrameParams> reference = InitialiseFromMasks(Model(), Eigen::VectorXd(), frames, 8);
  for (const double s : {0.5, 0.97, 1.03, 3.0}) {
    std::vector<FrameObservation> scaled = frames;
    for (auto& o : scaled) {
      Isometry3d wc = o.camera.world_from_camera;
      wc.translation() *= s;
      o.camera.world_from_camera = wc;
      for (double& z : o.depth) z *= s;
    }
    const std::vector<FrameParams> init = InitialiseFromMasks(Model(), Eigen::VectorXd(), scaled, 8, s);
    for (size_t t = 0; t < init.size(); ++t) {
      EXPECT_NEAR(init[t].pose(0, 2), reference[t].pose(0, 2), 1e-12) << "scale " << s;
      EXPECT_NEAR((init[t].translation - s * reference[t].translation).norm(), 0.0, 1e-9 * s) << "scale " << s;
    }
  }
}

}  // namespace
}  // namespace paw4d::recon
