// The evaluator's 2-D IoU against ground truth that no rasteriser produced: the dataset's GT
// masks are replaced by the closed-form silhouettes of the ellipsoid the fixture's GT mesh
// approximates (tests/analytic_silhouette.h), and the prediction is a finely tessellated,
// shifted, rotated ellipsoid. Its IoU must lie in the analytic bracket [lo, hi] given by the
// silhouettes of the predicted ellipsoid and of its in-radius-shrunk copy.
#include <gtest/gtest.h>

#include "core/image.h"
#include "core/mesh.h"
#include "eval/evaluate.h"
#include "tests/analytic_silhouette.h"
#include "tests/eval/fixture.h"
#include "tests/test_util.h"

namespace paw4d::eval {
namespace {

using paw4d::testing::Ellipsoid;

// The ellipsoid of fixture.h GtMesh(t): radius 0.25 stretched ×1.8 along x, centred at
// (0.05 t + 0.002 t², 0, 0.3).
Ellipsoid GtEllipsoid(int t) { return {Vec3d(0.05 * t + 0.002 * t * t, 0, 0.3), Vec3d(0.45, 0.25, 0.25)}; }

// The prediction: another ellipsoid, 7 cm forward, 2 cm up, thinner, longer and turned by 0.3 rad.
Ellipsoid PredEllipsoid(int t) {
  Ellipsoid e = GtEllipsoid(t);
  e.centre += Vec3d(0.07, 0, 0.02);
  e.semi_axes = Vec3d(0.48, 0.22, 0.24);
  e.rotation = Eigen::AngleAxisd(0.3, Vec3d::UnitZ()).toRotationMatrix();
  return e;
}

TEST(AnalyticSilhouette, EvaluatorIouLiesInTheClosedFormBracket) {
  paw4d::testing::TempDir tmp;
  const fs::path gt = tmp / "gt", pred = tmp / "pred";
  testing::WriteDataset(gt);
  testing::WritePrediction(pred, {});
  Json manifest = ReadJson(pred / "manifest.json");
  manifest["vertex_correspondence"] = "none";  // the predicted meshes get another topology below
  WriteJson(pred / "manifest.json", manifest);
  const testing::TriMesh unit = testing::Icosphere(1.0, Vec3d::Zero(), 4);  // 5120 faces
  const double in_radius = paw4d::testing::InRadiusRatio(unit.v, unit.f);
  ASSERT_GT(in_radius, 0.99);
  double lo_sum = 0, hi_sum = 0;
  for (int t = 0; t < testing::kFrames; ++t) {
    const Camera cam = testing::GtCamera(t);
    const cv::Mat gt_mask = paw4d::testing::EllipsoidSilhouette(cam, {GtEllipsoid(t)});
    const cv::Mat outer = paw4d::testing::EllipsoidSilhouette(cam, {PredEllipsoid(t)});
    const cv::Mat inner = paw4d::testing::EllipsoidSilhouette(cam, {PredEllipsoid(t).Scaled(in_radius)});
    const paw4d::testing::IouBounds b = paw4d::testing::IouBracket(inner, outer, gt_mask);
    lo_sum += b.lo;
    hi_sum += b.hi;
    Mesh m;
    m.vertices = paw4d::testing::OnEllipsoid(unit.v, PredEllipsoid(t));
    m.faces = unit.f;
    for (const std::string seq : {"foxA_walk_follow", "dogB_run_orbit"}) {
      WritePng(gt / seq / "mask" / FrameFileName(t, ".png"), gt_mask);
      WritePly(pred / seq / "mesh" / FrameFileName(t, ".ply"), m, true);
    }
  }
  const double lo = lo_sum / testing::kFrames, hi = hi_sum / testing::kFrames;
  // ~0.002 wide here: a half-pixel shift of either mask (~15 of ~400 px) or a wrong focal length
  // moves the IoU by ≥ 0.02, far outside.
  ASSERT_LT(hi - lo, 0.005);
  ASSERT_LT(hi, 0.9);        // and the prediction is clearly wrong
  EvalOptions o;
  o.pred_dir = pred;
  o.gt_dir = gt;
  o.split = Split::kAll;
  o.samples = 500;
  o.voxel_rel = 1.0 / 32;
  const Json r = Evaluate(o);
  ASSERT_EQ(r["sequences"].size(), 2u);
  for (const Json& seq : r["sequences"]) {
    const double iou = seq["metrics"]["iou"].get<double>();
    EXPECT_GE(iou, lo) << seq["name"];
    EXPECT_LE(iou, hi) << seq["name"];
  }
  std::printf("mean IoU bracket [%.4f, %.4f], evaluator %.4f\n", lo, hi,
              r["sequences"][0]["metrics"]["iou"].get<double>());
}

}  // namespace
}  // namespace paw4d::eval
