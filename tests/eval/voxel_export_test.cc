// `--voxels-out` (eval/voxel_export.h): the .vdb files read back with OpenVDB recount IoU3D's
// numerator and denominator exactly; and OpenVDB's own meshToLevelSet occupancy as an
// independent cross-check of the exact run-length IoU3D (agreement up to boundary voxels).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include <openvdb/openvdb.h>
#include <openvdb/tools/MeshToVolume.h>

#include "core/mesh.h"
#include "eval/evaluate.h"
#include "eval/iou3d.h"
#include "eval/voxel_export.h"
#include "geometry/meshing.h"
#include "geometry/sdf.h"
#include "tests/eval/fixture.h"
#include "tests/test_util.h"

namespace paw4d::eval {
namespace {

using paw4d::testing::TempDir;

// A small quadruped-like body (capsule torso, ellipsoid head, four legs) meshed by the
// geometry kit: closed, manifold, about 0.9 m long.
Mesh Body() {
  geometry::SdfUnion u;
  u.Add(geometry::SdfPrimitive::RoundCone(Vec3d(-0.3, 0, 0.45), Vec3d(0.25, 0, 0.48), 0.14, 0.12, 0, 0));
  u.Add(geometry::SdfPrimitive::Ellipsoid(Vec3d(0.42, 0, 0.62), Vec3d(0.12, 0.08, 0.08), 0.05, 1));
  for (int leg = 0; leg < 4; ++leg) {
    const Vec3d top((leg < 2 ? 0.2 : -0.25), (leg % 2 ? -0.08 : 0.08), 0.4);
    u.Add(geometry::SdfPrimitive::RoundCone(top, top - Vec3d(0, 0, 0.36), 0.05, 0.035, 0.04, 2 + leg));
  }
  geometry::ImplicitMeshOptions o;
  o.voxel_size = 0.01;
  u.Bounds(&o.lo, &o.hi, 0.04);
  return geometry::PolygonizeLevelSet([&](const Vec3d& p) { return u.Eval(p); }, o);
}

// The prediction: the body scaled by 0.95 about a point and shifted.
Mesh Predicted(const Mesh& gt) {
  Mesh m = gt;
  for (int v = 0; v < m.num_vertices(); ++v)
    m.vertices.row(v) = (0.95 * (gt.vertices.row(v) - Eigen::RowVector3d(0, 0, 0.4)) + Eigen::RowVector3d(0.031, 0.012, 0.4));
  return m;
}

openvdb::FloatGrid::Ptr ReadDensity(const fs::path& path, openvdb::MetaMap::Ptr* meta = nullptr) {
  openvdb::initialize();
  openvdb::io::File file(path.string());
  file.open();
  if (meta) *meta = file.getMetadata();
  openvdb::GridBase::Ptr base = file.readGrid("density");
  file.close();
  return openvdb::gridPtrCast<openvdb::FloatGrid>(base);
}

TEST(VoxelExport, FilesRecountIoU3dExactly) {
  const Mesh gt = Body(), pred = Predicted(gt);
  const double h = 0.02;
  const IoU3dResult iou = VoxelIoU3d(pred.vertices, pred.faces, gt.vertices, gt.faces, h);
  ASSERT_GT(iou.intersection, 1000);
  ASSERT_LT(iou.iou, 0.95);
  TempDir dir;
  const VoxelFrameCounts counts =
      WriteFrameVoxels(dir.path(), "foxA_walk", 7, pred.vertices, pred.faces, gt.vertices, gt.faces, h);
  const VoxelFramePaths paths = VoxelFrameFiles(dir.path(), "foxA_walk", 7);
  EXPECT_EQ(paths.gt, dir.path() / "foxA_walk" / "gt_000007.vdb");
  openvdb::MetaMap::Ptr meta;
  const openvdb::FloatGrid::Ptr g = ReadDensity(paths.gt, &meta);
  const openvdb::FloatGrid::Ptr p = ReadDensity(paths.pred);
  const openvdb::FloatGrid::Ptr x = ReadDensity(paths.intersection);
  ASSERT_TRUE(g && p && x);
  EXPECT_EQ(meta->metaValue<std::string>("paw4d_role"), "gt");
  EXPECT_EQ(meta->metaValue<std::string>("paw4d_sequence"), "foxA_walk");
  EXPECT_EQ(meta->metaValue<int32_t>("paw4d_frame"), 7);
  EXPECT_EQ(meta->metaValue<double>("paw4d_voxel_size_m"), h);
  EXPECT_EQ(g->getGridClass(), openvdb::GRID_FOG_VOLUME);
  // Voxel (0, 0, 0) is centred at (h/2, h/2, h/2) (IoU3D's lattice).
  const openvdb::Vec3d c = g->indexToWorld(openvdb::Coord(0, 0, 0));
  EXPECT_NEAR((Vec3d(c.x(), c.y(), c.z()) - Vec3d::Constant(0.5 * h)).norm(), 0.0, 1e-15);
  // Counts from the files: |G|, |P|, |G ∩ P| (recounted by looking up every P voxel in G).
  const int64_t ng = static_cast<int64_t>(g->activeVoxelCount()), np = static_cast<int64_t>(p->activeVoxelCount());
  int64_t both = 0;
  openvdb::FloatGrid::ConstAccessor in_gt = g->getConstAccessor(), in_x = x->getConstAccessor();
  for (auto it = p->cbeginValueOn(); it; ++it) {
    EXPECT_EQ(*it, 1.0f);
    const bool shared = in_gt.isValueOn(it.getCoord());
    both += shared;
    EXPECT_EQ(shared, in_x.isValueOn(it.getCoord()));
  }
  EXPECT_EQ(static_cast<int64_t>(x->activeVoxelCount()), both);
  EXPECT_EQ(ng, iou.gt.occupied);
  EXPECT_EQ(np, iou.pred.occupied);
  EXPECT_EQ(both, iou.intersection);           // IoU3D's numerator
  EXPECT_EQ(ng + np - both, iou.union_count);  // and denominator
  EXPECT_EQ(counts.gt, ng);
  EXPECT_EQ(counts.pred, np);
  EXPECT_EQ(counts.intersection, both);
}

// Inside voxels of a closed mesh by OpenVDB: meshToLevelSet on the IoU3D lattice (same
// transform as the export), inside = negative distance at the voxel centre.
std::set<std::array<int, 3>> OpenVdbInside(const Mesh& m, double h, openvdb::FloatGrid::Ptr* grid_out) {
  openvdb::initialize();
  openvdb::math::Transform::Ptr xf = openvdb::math::Transform::createLinearTransform(h);
  xf->postTranslate(openvdb::Vec3d(0.5 * h, 0.5 * h, 0.5 * h));
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> tris;
  for (int v = 0; v < m.num_vertices(); ++v)
    points.emplace_back(static_cast<float>(m.vertices(v, 0)), static_cast<float>(m.vertices(v, 1)),
                        static_cast<float>(m.vertices(v, 2)));
  for (int f = 0; f < m.num_faces(); ++f) tris.emplace_back(m.faces(f, 0), m.faces(f, 1), m.faces(f, 2));
  openvdb::FloatGrid::Ptr grid = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*xf, points, tris, 3.0f);
  const Vec3d lo = m.vertices.colwise().minCoeff(), hi = m.vertices.colwise().maxCoeff();
  std::set<std::array<int, 3>> inside;
  openvdb::FloatGrid::ConstAccessor a = grid->getConstAccessor();
  for (int k = static_cast<int>(std::floor(lo.z() / h)) - 2; k <= static_cast<int>(std::ceil(hi.z() / h)) + 2; ++k)
    for (int j = static_cast<int>(std::floor(lo.y() / h)) - 2; j <= static_cast<int>(std::ceil(hi.y() / h)) + 2; ++j)
      for (int i = static_cast<int>(std::floor(lo.x() / h)) - 2; i <= static_cast<int>(std::ceil(hi.x() / h)) + 2; ++i)
        if (a.getValue(openvdb::Coord(i, j, k)) < 0) inside.insert({i, j, k});
  *grid_out = grid;
  return inside;
}

std::set<std::array<int, 3>> ExactInside(const Mesh& m, double h) {
  std::set<std::array<int, 3>> out;
  for (const Eigen::Vector3i& v : OccupiedVoxels(m.vertices, m.faces, h)) out.insert({v[0], v[1], v[2]});
  return out;
}

// Voxels in exactly one of the two sets; each must be a boundary voxel: its centre within
// half a voxel diagonal (√3/2 h) of the surface by OpenVDB's own distance.
int64_t CountBoundaryDisagreements(const std::set<std::array<int, 3>>& a, const std::set<std::array<int, 3>>& b,
                                   const openvdb::FloatGrid::Ptr& distance, double h) {
  std::vector<std::array<int, 3>> diff;
  std::set_symmetric_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(diff));
  openvdb::FloatGrid::ConstAccessor d = distance->getConstAccessor();
  for (const auto& v : diff)
    EXPECT_LE(std::abs(d.getValue(openvdb::Coord(v[0], v[1], v[2]))), 0.5 * std::sqrt(3.0) * h)
        << "voxel " << v[0] << " " << v[1] << " " << v[2] << " disagrees away from the surface";
  return static_cast<int64_t>(diff.size());
}

TEST(VoxelExport, OpenVdbMeshToVolumeCrossChecksIoU3d) {
  const Mesh gt = Body(), pred = Predicted(gt);
  double previous_share = 1;
  for (const double h : {0.03, 0.015, 0.0075}) {
    openvdb::FloatGrid::Ptr gt_distance, pred_distance;
    const auto gt_vdb = OpenVdbInside(gt, h, &gt_distance);
    const auto pred_vdb = OpenVdbInside(pred, h, &pred_distance);
    const auto gt_exact = ExactInside(gt, h), pred_exact = ExactInside(pred, h);
    const int64_t dg = CountBoundaryDisagreements(gt_exact, gt_vdb, gt_distance, h);
    const int64_t dp = CountBoundaryDisagreements(pred_exact, pred_vdb, pred_distance, h);
    std::vector<std::array<int, 3>> both;
    std::set_intersection(gt_vdb.begin(), gt_vdb.end(), pred_vdb.begin(), pred_vdb.end(), std::back_inserter(both));
    const double u_vdb = static_cast<double>(gt_vdb.size() + pred_vdb.size() - both.size());
    const double iou_vdb = static_cast<double>(both.size()) / u_vdb;
    const IoU3dResult exact = VoxelIoU3d(pred.vertices, pred.faces, gt.vertices, gt.faces, h);
    // d disagreeing voxels change |I| and |U| by at most d each: |ΔIoU| ≤ 2d / (|U| − d).
    const double d = static_cast<double>(dg + dp);
    EXPECT_LE(std::abs(iou_vdb - exact.iou), 2 * d / (exact.union_count - d)) << "h = " << h;
    // Both classify the same voxel centres; they disagree only at boundary voxels (checked
    // above: OpenVDB's sign near the surface comes from its own distance with float vertices),
    // whose share of the union falls with the voxel size: 2.9 %, 0.56 %, 0.13 % here.
    const double share = d / static_cast<double>(exact.union_count);
    EXPECT_LE(share, 0.04) << "h = " << h;
    EXPECT_LT(share, previous_share) << "h = " << h;
    previous_share = share;
    std::printf("h %.4f m: IoU3D exact %.6f, OpenVDB %.6f, %lld/%lld voxels disagree (GT %lld, pred %lld)\n", h,
                exact.iou, iou_vdb, static_cast<long long>(dg + dp), static_cast<long long>(exact.union_count),
                static_cast<long long>(dg), static_cast<long long>(dp));
  }
}

TEST(VoxelExport, EvaluateWritesEveryScoredFrame) {
  TempDir tmp;
  testing::WriteDataset(tmp / "gt");
  testing::WritePrediction(tmp / "pred", testing::PredSpec{.scale = 1.1});
  EvalOptions o;
  o.pred_dir = tmp / "pred";
  o.gt_dir = tmp / "gt";
  o.samples = 1000;
  o.voxel_rel = 1.0 / 64;
  // --align none (auto for this world-frame prediction) and icp: the files hold the prediction
  // as it was scored, after the frame alignment.
  for (const FrameAlign align : {FrameAlign::kAuto, FrameAlign::kIcp}) {
    o.align = align;
    o.voxels_out.clear();
    std::string csv_plain;
    const std::string plain = Evaluate(o, &csv_plain).dump(2);
    o.voxels_out = tmp / FrameAlignName(align);
    std::string csv;
    const Json r = Evaluate(o, &csv);
    EXPECT_EQ(r.dump(2), plain);  // the export changes no number
    EXPECT_EQ(csv, csv_plain);
    const std::string seq = r["sequences"][0]["name"];
    // Per-frame IoU3D from the CSV against the files' counts.
    std::istringstream lines(csv);
    std::string header, line;
    std::getline(lines, header);
    std::vector<std::string> columns;
    for (std::stringstream hs(header); std::getline(hs, line, ',');) columns.push_back(line);
    const size_t iou_col = std::find(columns.begin(), columns.end(), "iou3d") - columns.begin();
    ASSERT_LT(iou_col, columns.size());
    int rows = 0;
    while (std::getline(lines, line)) {
      std::vector<std::string> cells;
      for (std::stringstream ls(line); std::getline(ls, header, ',');) cells.push_back(header);
      const int frame = std::stoi(cells[1]);
      const VoxelFramePaths paths = VoxelFrameFiles(o.voxels_out, seq, frame);
      const double inter = static_cast<double>(ReadDensity(paths.intersection)->activeVoxelCount());
      const double uni = static_cast<double>(ReadDensity(paths.gt)->activeVoxelCount() +
                                             ReadDensity(paths.pred)->activeVoxelCount()) - inter;
      EXPECT_NEAR(inter / uni, std::stod(cells[iou_col]), 1e-9) << FrameAlignName(align) << " frame " << frame;
      ++rows;
    }
    EXPECT_EQ(rows, testing::kFrames);
  }
}

// Blender (when installed) loads the files as Volume data with the "density" float grid.
TEST(VoxelExport, BlenderLoadsTheFilesAsVolumes) {
  const std::string blender = PAW4D_BLENDER_EXECUTABLE;
  if (blender.empty() || !fs::exists(blender)) GTEST_SKIP() << "Blender not found at configure time";
  const Mesh gt = Body(), pred = Predicted(gt);
  TempDir dir;
  const VoxelFrameCounts counts =
      WriteFrameVoxels(dir.path(), "seq", 0, pred.vertices, pred.faces, gt.vertices, gt.faces, 0.02);
  const VoxelFramePaths paths = VoxelFrameFiles(dir.path(), "seq", 0);
  const fs::path script = dir.path() / "load.py", log = dir.path() / "log.txt";
  std::ofstream(script) << "import bpy\n"
                        << "v = bpy.data.volumes.new('iou')\n"
                        << "v.filepath = r'" << paths.intersection.string() << "'\n"
                        << "v.grids.load()\n"
                        << "o = bpy.data.objects.new('iou', v)\n"
                        << "bpy.context.scene.collection.objects.link(o)\n"
                        << "g = v.grids[0]\n"
                        << "print('PAW4D_VDB', len(v.grids), g.name, g.data_type, v.grids.is_loaded)\n";
  const std::string command = "\"" + blender + "\" -b --factory-startup -noaudio --python \"" + script.string() +
                              "\" > \"" + log.string() + "\" 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << ReadFileBytes(log);
  const std::string out = ReadFileBytes(log);
  EXPECT_NE(out.find("PAW4D_VDB 1 density FLOAT True"), std::string::npos) << out;
  EXPECT_GT(counts.intersection, 0);
}

}  // namespace
}  // namespace paw4d::eval
