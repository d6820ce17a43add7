#pragma once
// Eigen matrix types shared by every module. Row-major N×3 so that data() holds contiguous
// xyz triples, exactly as in .anime, .npy and binary PLY files.
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace paw4d {

using MatX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using MatX3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
using MatX2d = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
using MatX3i = Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;
using MatXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec2d = Eigen::Vector2d;
using Vec3d = Eigen::Vector3d;
using Mat3d = Eigen::Matrix3d;
using Mat4d = Eigen::Matrix4d;
using Isometry3d = Eigen::Isometry3d;

}  // namespace paw4d
