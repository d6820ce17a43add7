#pragma once
// numpy <-> toolkit conversions for the paw4d extension. Every function checks dtype, shape and
// finiteness and throws paw4d::ValueError naming the argument, so that bad input becomes a
// Python exception (never undefined behaviour inside a kernel). Must be called with the GIL held.
#include <string>

#include <opencv2/core.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "core/types.h"

namespace paw4d::python {

namespace py = pybind11;

// (N, 3) real array (any float or integer dtype) -> N×3 doubles. Rejects NaN / inf.
MatX3d ToPoints(const py::handle& array, const std::string& name);
// (F, 3) integer array of 0-based vertex indices -> int32; every index must be < num_vertices.
MatX3i ToFaces(const py::handle& array, const std::string& name, Eigen::Index num_vertices);
// (3, 3) or (4, 4) real matrix.
Mat3d ToMat3(const py::handle& array, const std::string& name);
Mat4d ToMat4(const py::handle& array, const std::string& name);
// Proper rigid (4, 4) world_from_camera: orthonormal rotation with det +1, last row 0 0 0 1.
Isometry3d ToRigid(const py::handle& array, const std::string& name);

// 8-bit image (H, W, 3) RGB or (H, W) grey, dtype uint8 exactly (a float image in [0, 1] would
// silently score wrong, so it is refused) -> cv::Mat in OpenCV's BGR order (CV_8UC3 / CV_8UC1).
cv::Mat ToImage8(const py::handle& array, const std::string& name);
// Mask (H, W) of dtype bool or uint8 (non-zero = foreground) -> CV_8UC1 0/255.
cv::Mat ToMask(const py::handle& array, const std::string& name);

// cv::Mat -> numpy without a copy (the array owns the Mat's buffer). 3/4-channel images are
// converted from OpenCV's BGR(A) to RGB(A) first.
py::array FromMat(cv::Mat mat);
py::array FromImageBgr(const cv::Mat& bgr);
py::array FromPoints(const MatX3d& points);
py::array FromFaces(const MatX3i& faces);
py::array FromMatrix(const Eigen::MatrixXd& m);

}  // namespace paw4d::python
