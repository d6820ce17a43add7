// Cross-checks against independent implementations packaged by Debian, run by /usr/bin/python3:
// scipy cKDTree and Open3D (nearest distances, ICP), scikit-image (PSNR, SSIM), numpy Umeyama
// (evo's formula). Identical inputs are exported with core/npy.h; agreement to 1e-6 relative.
// Skipped when a package is missing (CI installs them).
#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include <opencv2/imgproc.hpp>

#include "core/json_io.h"
#include "core/npy.h"
#include "eval/image_metrics.h"
#include "geometry/icp.h"
#include "geometry/kdtree.h"
#include "geometry/sampling.h"
#include "geometry/similarity.h"
#include "tests/eval/test_meshes.h"
#include "tests/test_util.h"

namespace paw4d::eval {
namespace {

using geometry::AlignMode;
using geometry::AlignSimilarityIcp;
using geometry::IcpResult;
using geometry::KdTree3;
using geometry::NearestSquaredDistances;
using geometry::PointGrid3;
using geometry::SampleSurface;
using geometry::Similarity;
using geometry::Umeyama;
using paw4d::testing::TempDir;

constexpr const char* kScript = R"PY(
import json, sys
import numpy as np
d = sys.argv[1]
out = {}
P = np.load(d + "/pred.npy"); G = np.load(d + "/gt.npy")
from scipy.spatial import cKDTree
out["scipy_p2g"] = cKDTree(G).query(P)[0].tolist()
out["scipy_g2p"] = cKDTree(P).query(G)[0].tolist()
try:
    import open3d as o3d
    pc = lambda a: o3d.geometry.PointCloud(o3d.utility.Vector3dVector(a))
    out["o3d_p2g"] = np.asarray(pc(P).compute_point_cloud_distance(pc(G))).tolist()
    S = np.load(d + "/icp_src.npy"); T = np.load(d + "/icp_dst.npy")
    est = o3d.pipelines.registration.TransformationEstimationPointToPoint(with_scaling=True)
    crit = o3d.pipelines.registration.ICPConvergenceCriteria(relative_fitness=1e-12, relative_rmse=1e-12, max_iteration=200)
    r = o3d.pipelines.registration.registration_icp(pc(S), pc(T), 0.5, np.eye(4), est, crit)
    out["o3d_icp"] = np.asarray(r.transformation).tolist()
except ImportError:
    pass
from skimage.metrics import peak_signal_noise_ratio, structural_similarity
A = np.load(d + "/img_a.npy"); B = np.load(d + "/img_b.npy")
out["psnr"] = float(peak_signal_noise_ratio(B, A, data_range=255))
out["ssim"] = float(structural_similarity(A, B, channel_axis=2, gaussian_weights=True, sigma=1.5,
                                          use_sample_covariance=False, data_range=255))
X = np.load(d + "/ume_x.npy").T; Y = np.load(d + "/ume_y.npy").T   # 3×N as in evo
mx = X.mean(1); my = Y.mean(1); n = X.shape[1]
sx = np.mean(np.linalg.norm(X - mx[:, None], axis=0) ** 2)
C = (Y - my[:, None]) @ (X - mx[:, None]).T / n
U, D, Vt = np.linalg.svd(C)
S = np.eye(3)
if np.linalg.det(U) * np.linalg.det(Vt) < 0: S[2, 2] = -1
R = U @ S @ Vt; c = np.trace(np.diag(D) @ S) / sx; t = my - c * R @ mx
out["ume_r"] = R.tolist(); out["ume_c"] = float(c); out["ume_t"] = t.tolist()
json.dump(out, open(d + "/out.json", "w"))
)PY";

NpyArray FromMat(const MatX3d& m) { return NpyArray::FromMatrix(m, DType::kFloat64); }

// An 8-bit image as a uint8 npy array: (H, W) for one channel, (H, W, 3) otherwise, channels in
// OpenCV's BGR order or, with `rgb`, in RGB order (what piq expects).
NpyArray FromImage(const cv::Mat& image, bool rgb = false) {
  cv::Mat m;  // a new buffer: converting into a header of `image` would swap the caller's pixels
  if (rgb && image.channels() == 3) cv::cvtColor(image, m, cv::COLOR_BGR2RGB);
  else m = image;
  const int nc = m.channels();
  std::vector<double> v(m.total() * nc);
  for (int r = 0; r < m.rows; ++r)
    for (int i = 0; i < m.cols * nc; ++i) v[static_cast<size_t>(r) * m.cols * nc + i] = m.ptr<uint8_t>(r)[i];
  std::vector<int64_t> shape = {m.rows, m.cols};
  if (nc != 1) shape.push_back(nc);
  return NpyArray::FromDoubles(v, shape, DType::kUInt8);
}

void ExpectRel(double a, double b, double rel, const std::string& what) {
  EXPECT_LE(std::abs(a - b), rel * std::max(1e-12, std::abs(b))) << what << ": " << a << " vs " << b;
}

TEST(PythonCrossCheck, DistancesImagesUmeyamaIcp) {
  const std::string python = paw4d::testing::SystemPythonWith("scipy, skimage, numpy");
  if (python.empty()) GTEST_SKIP() << "/usr/bin/python3 with numpy, scipy and scikit-image not available";
  TempDir tmp;
  // Surface samples of two different meshes.
  const auto a = testing::Icosphere(0.3, Vec3d(0, 0, 0), 2), b = testing::Box(Vec3d(-0.25, -0.2, -0.3), Vec3d(0.3, 0.2, 0.25));
  const MatX3d pred = SampleSurface(a.v, a.f, 2000, 1), gt = SampleSurface(b.v, b.f, 3000, 2);
  WriteNpy(tmp / "pred.npy", FromMat(pred));
  WriteNpy(tmp / "gt.npy", FromMat(gt));
  // Images: smooth gradient + noise, and a noisy, shifted copy.
  cv::Mat img_a(190, 170, CV_8UC3), noise(190, 170, CV_8UC3), img_b;
  for (int r = 0; r < img_a.rows; ++r)
    for (int c = 0; c < img_a.cols; ++c) img_a.at<cv::Vec3b>(r, c) = cv::Vec3b(r, c, (r * c) % 256);
  cv::RNG rng(3);
  rng.fill(noise, cv::RNG::NORMAL, 0, 12);
  cv::add(img_a, noise, img_b);
  cv::GaussianBlur(img_b, img_b, cv::Size(3, 3), 0.8);
  WriteNpy(tmp / "img_a.npy", FromImage(img_a));
  WriteNpy(tmp / "img_b.npy", FromImage(img_b));
  // Umeyama on noisy correspondences.
  std::mt19937_64 g(9);
  std::normal_distribution<double> normal;
  MatX3d x(40, 3), y(40, 3);
  Similarity truth;
  truth.scale = 1.7;
  truth.rotation = Eigen::AngleAxisd(1.1, Vec3d(1, 2, 3).normalized()).toRotationMatrix();
  truth.translation = Vec3d(0.3, -1, 2);
  for (int i = 0; i < 40; ++i) {
    x.row(i) << normal(g), normal(g), normal(g);
    y.row(i) = (truth.Apply(Vec3d(x.row(i).transpose())) + 0.05 * Vec3d(normal(g), normal(g), normal(g))).transpose();
  }
  WriteNpy(tmp / "ume_x.npy", FromMat(x));
  WriteNpy(tmp / "ume_y.npy", FromMat(y));
  // ICP: a small similarity of an asymmetric sample set (noiseless: both must find it).
  MatX3d icp_dst = gt;
  for (int i = 0; i < icp_dst.rows(); ++i) icp_dst(i, 0) *= 1.5;
  Similarity small;
  small.scale = 1.05;
  small.rotation = Eigen::AngleAxisd(0.05, Vec3d(0, 0, 1)).toRotationMatrix();
  small.translation = Vec3d(0.01, -0.02, 0.015);
  MatX3d icp_src(icp_dst.rows(), 3);
  for (int i = 0; i < icp_dst.rows(); ++i)
    icp_src.row(i) = (small.rotation.transpose() * (icp_dst.row(i).transpose() - small.translation) / small.scale).transpose();
  WriteNpy(tmp / "icp_src.npy", FromMat(icp_src));
  WriteNpy(tmp / "icp_dst.npy", FromMat(icp_dst));

  {
    std::ofstream script((tmp / "check.py").string());
    script << kScript;
  }
  ASSERT_EQ(paw4d::testing::RunCommand(python + " " + (tmp / "check.py").string() + " " + tmp.path().string()), 0);
  const Json out = ReadJson(tmp / "out.json");

  const auto p2g = NearestSquaredDistances(pred, KdTree3(gt)), g2p = NearestSquaredDistances(gt, KdTree3(pred));
  const auto scipy_p2g = out["scipy_p2g"].get<std::vector<double>>(), scipy_g2p = out["scipy_g2p"].get<std::vector<double>>();
  ASSERT_EQ(scipy_p2g.size(), p2g.size());
  for (size_t i = 0; i < p2g.size(); ++i) ExpectRel(std::sqrt(p2g[i]), scipy_p2g[i], 1e-6, "scipy p2g");
  for (size_t i = 0; i < g2p.size(); ++i) ExpectRel(std::sqrt(g2p[i]), scipy_g2p[i], 1e-6, "scipy g2p");
  // The grid that ChamferFromSamples uses gives the same distances as the kd-tree, exactly.
  EXPECT_EQ(NearestSquaredDistances(pred, PointGrid3(gt)), p2g);
  EXPECT_EQ(NearestSquaredDistances(gt, PointGrid3(pred)), g2p);
  if (out.contains("o3d_p2g")) {
    const auto o3d = out["o3d_p2g"].get<std::vector<double>>();
    for (size_t i = 0; i < p2g.size(); ++i) ExpectRel(std::sqrt(p2g[i]), o3d[i], 1e-6, "open3d p2g");
    // ICP: Open3D's point-to-point ICP with scaling and ours find the same similarity.
    Mat4d t = Mat4d::Identity();
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) t(r, c) = out["o3d_icp"][r][c].get<double>();
    const IcpResult ours = AlignSimilarityIcp(icp_src, icp_dst);
    Mat4d m = Mat4d::Identity();
    m.topLeftCorner<3, 3>() = ours.transform.scale * ours.transform.rotation;
    m.topRightCorner<3, 1>() = ours.transform.translation;
    EXPECT_LT((m - t).cwiseAbs().maxCoeff(), 1e-5) << "ours\n" << m << "\nopen3d\n" << t;
  }
  ExpectRel(Psnr(img_b, img_a), out["psnr"].get<double>(), 1e-6, "psnr");
  ExpectRel(Ssim(img_b, img_a), out["ssim"].get<double>(), 1e-6, "ssim");
  const Similarity fit = Umeyama(x, y, AlignMode::kSim3);
  ExpectRel(fit.scale, out["ume_c"].get<double>(), 1e-9, "umeyama scale");
  for (int r = 0; r < 3; ++r) {
    EXPECT_NEAR(fit.translation[r], out["ume_t"][r].get<double>(), 1e-9);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(fit.rotation(r, c), out["ume_r"][r][c].get<double>(), 1e-9);
  }
}

// MS-SSIM and GMSD (the LPIPS-proxy column) against tests/eval/piq_reference.py, a numpy
// transcription of piq's definitions written independently of eval/image_metrics.cc (kernel,
// constants, scale weights, the replicate top/left padding before MS-SSIM's pooling, the
// bottom/right zero padding and Y of rgb2yiq in GMSD). Sizes: every pooling level even, odd
// sides (the padding rules), one grey image, and a composite that equals the GT outside a blob.
// Tolerance 1e-9 relative: both sides are float64 and differ only in summation order (≲ 1e-12
// relative, the variance's E[x²] − μ² cancellation included); any change of definition (a pad
// rule, a weight, a constant, a colour coefficient) moves the values by ≥ 1e-5 (see
// docs/metrics.md, "Agreement with piq").
TEST(PythonCrossCheck, MsSsimAndGmsdMatchPiqDefinitions) {
  const std::string python = paw4d::testing::SystemPythonWith("numpy");
  if (python.empty()) GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
  TempDir tmp;
  struct Case {
    int h, w, channels;
    bool composite;  // prediction = GT outside an ellipse
  };
  const std::vector<Case> cases = {{192, 256, 3, false}, {201, 179, 3, false}, {170, 333, 1, false},
                                   {211, 243, 3, true}, {96, 120, 3, false}};
  Json pairs = Json::array();
  std::vector<std::pair<cv::Mat, cv::Mat>> images;
  for (size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    cv::Mat gt(c.h, c.w, CV_8UC(c.channels)), noise(c.h, c.w, CV_8UC(c.channels)), pred;
    for (int r = 0; r < c.h; ++r)
      for (int k = 0; k < c.w * c.channels; ++k)
        gt.ptr<uint8_t>(r)[k] = static_cast<uint8_t>(128 + 90 * std::sin(0.05 * r + 0.031 * k) + (r * k) % 23);
    cv::rectangle(gt, cv::Rect(c.w / 5, c.h / 4, c.w / 3, c.h / 3), cv::Scalar(30, 200, 90), -1);
    cv::RNG rng(static_cast<uint64_t>(17 + i));
    rng.fill(noise, cv::RNG::UNIFORM, 0, 50);
    cv::Mat changed;
    cv::GaussianBlur(gt + noise, changed, cv::Size(3, 3), 0.9);
    if (c.composite) {
      pred = gt.clone();
      cv::Mat blob = cv::Mat::zeros(c.h, c.w, CV_8UC1);
      cv::ellipse(blob, cv::Point(c.w / 2, c.h / 2), cv::Size(c.w / 5, c.h / 4), 30, 0, 360, cv::Scalar(255), -1);
      changed.copyTo(pred, blob);
    } else {
      pred = changed;
    }
    const std::string p = "pred" + std::to_string(i) + ".npy", g = "gt" + std::to_string(i) + ".npy";
    WriteNpy(tmp / p, FromImage(pred, true));
    WriteNpy(tmp / g, FromImage(gt, true));
    pairs.push_back({p, g});
    images.emplace_back(pred, gt);
  }
  WriteJson(tmp / "piq_pairs.json", Json{{"pairs", pairs}});
  const std::string script = paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", ".") + "/tests/eval/piq_reference.py";
  ASSERT_EQ(paw4d::testing::RunCommand(python + " " + script + " " + tmp.path().string()), 0);
  const Json out = ReadJson(tmp / "piq_out.json");
  for (size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(::testing::Message() << cases[i].h << "x" << cases[i].w << "x" << cases[i].channels);
    const auto& [pred, gt] = images[i];
    const double ms = MsSsim(pred, gt), g = Gmsd(pred, gt);
    if (out["ms_ssim"][i].is_null()) {
      EXPECT_TRUE(std::isnan(ms)) << "piq refuses sides < 161 px";
    } else {
      ExpectRel(ms, out["ms_ssim"][i].get<double>(), 1e-9, "ms_ssim");
      EXPECT_LT(ms, 0.999);  // a real distortion, not the trivial 1
    }
    ExpectRel(g, out["gmsd"][i].get<double>(), 1e-9, "gmsd");
    EXPECT_GT(g, 1e-3);
  }
}

}  // namespace
}  // namespace paw4d::eval
