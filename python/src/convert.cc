#include "python/src/convert.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace paw4d::python {

namespace {

std::string ShapeText(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

py::array AsArray(const py::handle& object, const std::string& name) {
  if (object.is_none()) throw ValueError("", fmt::format("{}: got None, expected a numpy array", name), "");
  py::array a = py::array::ensure(object);
  if (!a) throw ValueError("", fmt::format("{}: cannot be converted to a numpy array", name), "pass a numpy array");
  return a;
}

bool IsReal(const py::array& a) {
  const char kind = a.dtype().kind();
  return kind == 'f' || kind == 'i' || kind == 'u';
}

// An image or mask needs at least one pixel (OpenCV asserts otherwise).
void RequirePixels(const py::array& a, const std::string& name) {
  if (a.ndim() >= 2 && (a.shape(0) == 0 || a.shape(1) == 0))
    throw ValueError("", fmt::format("{}: shape {} has no pixels", name, ShapeText(a)), "");
}

bool IsInteger(const py::array& a) {
  const char kind = a.dtype().kind();
  return kind == 'i' || kind == 'u';
}

// C-contiguous float64 view (one copy when the input is another dtype or strided).
py::array_t<double, py::array::c_style | py::array::forcecast> AsDoubles(const py::array& a, const std::string& name) {
  if (!IsReal(a))
    throw ValueError("", fmt::format("{}: dtype {} is not a real number type", name, std::string(py::str(a.dtype()))),
                     "pass a float or integer array");
  return py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
}

Eigen::MatrixXd ToMatrixOfShape(const py::handle& object, const std::string& name, py::ssize_t rows, py::ssize_t cols) {
  const py::array a = AsArray(object, name);
  if (a.ndim() != 2 || a.shape(0) != rows || a.shape(1) != cols)
    throw ValueError("", fmt::format("{}: shape {}, expected ({}, {})", name, ShapeText(a), rows, cols), "");
  const auto d = AsDoubles(a, name);
  Eigen::MatrixXd m(rows, cols);
  for (py::ssize_t r = 0; r < rows; ++r)
    for (py::ssize_t c = 0; c < cols; ++c) m(r, c) = d.at(r, c);
  if (!m.allFinite()) throw ValueError("", fmt::format("{}: contains NaN or infinity", name), "");
  return m;
}

}  // namespace

MatX3d ToPoints(const py::handle& object, const std::string& name) {
  const py::array a = AsArray(object, name);
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw ValueError("", fmt::format("{}: shape {}, expected (N, 3) points in metres", name, ShapeText(a)), "");
  const auto d = AsDoubles(a, name);
  MatX3d points = Eigen::Map<const MatX3d>(d.data(), a.shape(0), 3);
  if (!points.allFinite()) throw ValueError("", fmt::format("{}: contains NaN or infinity", name), "");
  return points;
}

MatX3i ToFaces(const py::handle& object, const std::string& name, Eigen::Index num_vertices) {
  const py::array a = AsArray(object, name);
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw ValueError("", fmt::format("{}: shape {}, expected (F, 3) vertex indices", name, ShapeText(a)), "");
  if (!IsInteger(a))
    throw ValueError("", fmt::format("{}: dtype {} is not an integer type", name, std::string(py::str(a.dtype()))),
                     "pass int32 or int64 vertex indices");
  const auto d = py::array_t<int64_t, py::array::c_style | py::array::forcecast>::ensure(a);
  MatX3i faces(a.shape(0), 3);
  const int64_t* p = d.data();
  for (Eigen::Index i = 0; i < faces.size(); ++i) {
    if (p[i] < 0 || p[i] >= num_vertices)
      throw ValueError("", fmt::format("{}: index {} at face {} is outside [0, {})", name, p[i], i / 3, num_vertices),
                       "faces index the rows of the vertex array (0-based)");
    faces.data()[i] = static_cast<int32_t>(p[i]);
  }
  return faces;
}

Mat3d ToMat3(const py::handle& object, const std::string& name) { return ToMatrixOfShape(object, name, 3, 3); }
Mat4d ToMat4(const py::handle& object, const std::string& name) { return ToMatrixOfShape(object, name, 4, 4); }

Isometry3d ToRigid(const py::handle& object, const std::string& name) {
  const Mat4d m = ToMat4(object, name);
  const Mat3d r = m.topLeftCorner<3, 3>();
  const bool last_row_ok = m.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9);
  if (!last_row_ok || !(r.transpose() * r).isApprox(Mat3d::Identity(), 1e-6) || r.determinant() < 0)
    throw ValueError("", fmt::format("{}: not a rigid transform (rotation must be orthonormal with det +1, last row "
                                     "0 0 0 1)", name), "");
  Isometry3d t = Isometry3d::Identity();
  t.linear() = r;
  t.translation() = m.topRightCorner<3, 1>();
  return t;
}

cv::Mat ToImage8(const py::handle& object, const std::string& name) {
  const py::array a = AsArray(object, name);
  if (a.dtype().kind() != 'u' || a.dtype().itemsize() != 1)
    throw ValueError("", fmt::format("{}: dtype {}, expected uint8 (0..255)", name, std::string(py::str(a.dtype()))),
                     "convert float images with (x * 255).round().astype(numpy.uint8)");
  const bool colour = a.ndim() == 3 && a.shape(2) == 3;
  if (!(a.ndim() == 2 || colour))
    throw ValueError("", fmt::format("{}: shape {}, expected (H, W, 3) RGB or (H, W) grey", name, ShapeText(a)), "");
  RequirePixels(a, name);
  const auto c = py::array_t<uint8_t, py::array::c_style>::ensure(a);
  const cv::Mat view(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), colour ? CV_8UC3 : CV_8UC1,
                     const_cast<uint8_t*>(c.data()));
  cv::Mat out;
  if (colour)
    cv::cvtColor(view, out, cv::COLOR_RGB2BGR);
  else
    out = view.clone();
  return out;
}

cv::Mat ToMask(const py::handle& object, const std::string& name) {
  const py::array a = AsArray(object, name);
  const bool bool_or_u8 = a.dtype().kind() == 'b' || (a.dtype().kind() == 'u' && a.dtype().itemsize() == 1);
  if (!bool_or_u8)
    throw ValueError("", fmt::format("{}: dtype {}, expected bool or uint8", name, std::string(py::str(a.dtype()))), "");
  if (a.ndim() != 2) throw ValueError("", fmt::format("{}: shape {}, expected (H, W)", name, ShapeText(a)), "");
  RequirePixels(a, name);
  const auto c = py::array_t<uint8_t, py::array::c_style>::ensure(a.attr("view")("uint8"));
  const cv::Mat view(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC1,
                     const_cast<uint8_t*>(c.data()));
  cv::Mat out;
  cv::compare(view, 0, out, cv::CMP_GT);
  return out;
}

py::array FromMat(cv::Mat mat) {
  if (!mat.isContinuous()) mat = mat.clone();
  auto* owner = new cv::Mat(std::move(mat));
  py::capsule free_when_done(owner, [](void* p) { delete static_cast<cv::Mat*>(p); });
  std::vector<py::ssize_t> shape = {owner->rows, owner->cols};
  if (owner->channels() > 1) shape.push_back(owner->channels());
  py::dtype dtype;
  switch (owner->depth()) {
    case CV_8U: dtype = py::dtype::of<uint8_t>(); break;
    case CV_16U: dtype = py::dtype::of<uint16_t>(); break;
    case CV_32S: dtype = py::dtype::of<int32_t>(); break;
    case CV_32F: dtype = py::dtype::of<float>(); break;
    case CV_64F: dtype = py::dtype::of<double>(); break;
    default: throw ValueError("", fmt::format("image depth {} has no numpy equivalent", owner->depth()), "");
  }
  return py::array(dtype, shape, owner->data, free_when_done);
}

py::array FromImageBgr(const cv::Mat& bgr) {
  cv::Mat rgb;
  if (bgr.channels() == 3)
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  else if (bgr.channels() == 4)
    cv::cvtColor(bgr, rgb, cv::COLOR_BGRA2RGBA);
  else
    rgb = bgr;
  return FromMat(rgb);
}

py::array FromPoints(const MatX3d& points) {
  py::array_t<double> out({static_cast<py::ssize_t>(points.rows()), py::ssize_t{3}});
  std::copy(points.data(), points.data() + points.size(), out.mutable_data());
  return out;
}

py::array FromFaces(const MatX3i& faces) {
  py::array_t<int32_t> out({static_cast<py::ssize_t>(faces.rows()), py::ssize_t{3}});
  std::copy(faces.data(), faces.data() + faces.size(), out.mutable_data());
  return out;
}

py::array FromMatrix(const Eigen::MatrixXd& m) {
  py::array_t<double> out({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) out.mutable_at(r, c) = m(r, c);
  return out;
}

}  // namespace paw4d::python
