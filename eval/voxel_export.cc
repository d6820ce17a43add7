// IoU3D occupancy → OpenVDB files. See eval/voxel_export.h.
#include "eval/voxel_export.h"

#include <algorithm>
#include <iterator>
#include <mutex>
#include <vector>

#include <fmt/format.h>
#include <openvdb/openvdb.h>

#include "core/errors.h"
#include "eval/iou3d.h"

namespace paw4d::eval {
namespace {

void InitOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

// (k, j, i) order: the order OccupiedVoxels returns.
bool VoxelLess(const Eigen::Vector3i& a, const Eigen::Vector3i& b) {
  if (a[2] != b[2]) return a[2] < b[2];
  if (a[1] != b[1]) return a[1] < b[1];
  return a[0] < b[0];
}

// Fog volume "density" = 1 at the voxels; index (i, j, k) ↦ world ((i + ½) h, (j + ½) h, (k + ½) h).
openvdb::FloatGrid::Ptr OccupancyGrid(const std::vector<Eigen::Vector3i>& voxels, double h) {
  openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(0.0f);
  openvdb::math::Transform::Ptr transform = openvdb::math::Transform::createLinearTransform(h);
  transform->postTranslate(openvdb::Vec3d(0.5 * h, 0.5 * h, 0.5 * h));
  grid->setTransform(transform);
  grid->setName("density");
  grid->setGridClass(openvdb::GRID_FOG_VOLUME);
  openvdb::FloatGrid::Accessor access = grid->getAccessor();
  for (const Eigen::Vector3i& v : voxels) access.setValueOn(openvdb::Coord(v[0], v[1], v[2]), 1.0f);
  return grid;
}

void WriteGrid(const fs::path& path, const openvdb::FloatGrid::Ptr& grid, const std::string& role,
               const std::string& sequence, int frame, double h) {
  openvdb::MetaMap meta;
  meta.insertMeta("paw4d_role", openvdb::StringMetadata(role));
  meta.insertMeta("paw4d_sequence", openvdb::StringMetadata(sequence));
  meta.insertMeta("paw4d_frame", openvdb::Int32Metadata(frame));
  meta.insertMeta("paw4d_voxel_size_m", openvdb::DoubleMetadata(h));
  WriteAtomicWith(path, [&](const fs::path& tmp) {
    try {
      openvdb::io::File file(tmp.string());
      file.write({grid}, meta);
      file.close();
    } catch (const openvdb::Exception& e) {
      throw IoError(path.string(), fmt::format("cannot write the OpenVDB file: {}", e.what()),
                    "check that the --voxels-out folder is writable");
    }
  });
}

}  // namespace

VoxelFramePaths VoxelFrameFiles(const fs::path& dir, const std::string& sequence, int frame) {
  const fs::path folder = dir / sequence;
  const std::string suffix = FrameFileName(frame, ".vdb");
  return {folder / ("gt_" + suffix), folder / ("pred_" + suffix), folder / ("intersection_" + suffix)};
}

VoxelFrameCounts WriteFrameVoxels(const fs::path& dir, const std::string& sequence, int frame,
                                  const MatX3d& pred_vertices, const MatX3i& pred_faces, const MatX3d& gt_vertices,
                                  const MatX3i& gt_faces, double voxel_size) {
  InitOpenVdb();
  const std::vector<Eigen::Vector3i> gt = OccupiedVoxels(gt_vertices, gt_faces, voxel_size);
  const std::vector<Eigen::Vector3i> pred = OccupiedVoxels(pred_vertices, pred_faces, voxel_size);
  std::vector<Eigen::Vector3i> both;
  std::set_intersection(gt.begin(), gt.end(), pred.begin(), pred.end(), std::back_inserter(both), VoxelLess);
  const VoxelFramePaths paths = VoxelFrameFiles(dir, sequence, frame);
  std::error_code ec;
  fs::create_directories(paths.gt.parent_path(), ec);
  if (ec) throw IoError(paths.gt.parent_path().string(), "cannot create the folder: " + ec.message(),
                        "check the --voxels-out path");
  WriteGrid(paths.gt, OccupancyGrid(gt, voxel_size), "gt", sequence, frame, voxel_size);
  WriteGrid(paths.pred, OccupancyGrid(pred, voxel_size), "pred", sequence, frame, voxel_size);
  WriteGrid(paths.intersection, OccupancyGrid(both, voxel_size), "intersection", sequence, frame, voxel_size);
  return {static_cast<int64_t>(gt.size()), static_cast<int64_t>(pred.size()), static_cast<int64_t>(both.size())};
}

}  // namespace paw4d::eval
