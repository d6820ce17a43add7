// Robust semantic correspondences: gradient vs finite differences, shift recovery, bad input.
#include "reconstruct/rsc.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace paw4d::recon {
namespace {

cv::Mat Texture(int w, int h, int seed) {
  cv::Mat noise(h, w, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(), 2.0);
  cv::normalize(noise, noise, 0, 255, cv::NORM_MINMAX);
  return noise;
}

TEST(Rsc, LossGradientMatchesFiniteDifferences) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 50);
  MatXd uv(30, 2);
  for (int i = 0; i < uv.rows(); ++i) uv(i, 0) = u(rng), uv(i, 1) = u(rng);
  std::vector<RscMatch> matches;
  for (int i = 0; i < uv.rows(); i += 2) matches.push_back({i, Vec2d(u(rng), u(rng)), 0.8 + 0.005 * i, 1, 0.0});
  MatXd grad;
  RscLoss(uv, matches, &grad);
  const double h = 1e-5;
  double max_err = 0;
  for (int i = 0; i < uv.rows(); ++i)
    for (int c = 0; c < 2; ++c) {
      MatXd p = uv, m = uv;
      p(i, c) += h, m(i, c) -= h;
      const double fd = (RscLoss(p, matches) - RscLoss(m, matches)) / (2 * h);
      max_err = std::max(max_err, std::abs(fd - grad(i, c)));
    }
  EXPECT_LT(max_err, 1e-6);
  EXPECT_GT(grad.cwiseAbs().maxCoeff(), 1e-3);  // not trivially zero
  EXPECT_EQ(RscLoss(uv, {}), 0.0);
}

// Features baked from one image are found again in a shifted copy at the shifted positions (the
// soft target averages the window's pixels above η, so it sits within a pixel or so).
TEST(Rsc, MatchingRecoversAShift) {
  const cv::Mat a = Texture(96, 80, 3);
  cv::Mat b(a.size(), a.type(), cv::Scalar(0, 0, 0));
  const int sx = 3, sy = 2;
  a(cv::Rect(0, 0, a.cols - sx, a.rows - sy)).copyTo(b(cv::Rect(sx, sy, a.cols - sx, a.rows - sy)));
  const DescriptorImage da = ComputeDenseDescriptor(a), db = ComputeDenseDescriptor(b);
  EXPECT_EQ(da.channels, 21);
  MatXd uv(0, 2);
  std::vector<Vec2d> pts;
  for (int y = 20; y < 60; y += 4)
    for (int x = 20; x < 76; x += 4) pts.emplace_back(x, y);
  uv.resize(pts.size(), 2);
  for (size_t i = 0; i < pts.size(); ++i) uv.row(i) = pts[i].transpose();
  const MatXd feats = SampleDescriptor(da, uv);
  cv::Mat mask(a.size(), CV_8U, cv::Scalar(255));
  RscOptions o;
  o.eta = 0.5;
  const auto matches = FindMatches(db, mask, uv, feats, std::vector<bool>(uv.rows(), true), o);
  EXPECT_GE(matches.size(), 0.7 * pts.size());  // the others are not localised enough
  int correct = 0;
  double mean_error = 0;
  for (const auto& m : matches) {
    const double e = (m.target - (uv.row(m.vertex).transpose() + Vec2d(sx, sy))).norm();
    correct += e < 1.5;
    mean_error += e / matches.size();
  }
  std::printf("RSC shift recovery: %d of %zu matched, %d within 1.5 px, mean error %.2f px\n", static_cast<int>(matches.size()),
              pts.size(), correct, mean_error);
  EXPECT_GE(correct, 0.9 * matches.size());
  EXPECT_LT(mean_error, 1.0);  // vs 3.6 px without matching
  // A horizontal ramp matches along a whole column of the window: not localised, so no match is
  // kept (without the spread limit the targets would sit on the column's centre).
  cv::Mat ramp(a.size(), CV_8UC3);
  for (int y = 0; y < ramp.rows; ++y)
    for (int x = 0; x < ramp.cols; ++x) ramp.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(2 * x), 100, 50);
  const DescriptorImage flat = ComputeDenseDescriptor(ramp);
  EXPECT_TRUE(FindMatches(flat, mask, uv, SampleDescriptor(flat, uv), std::vector<bool>(uv.rows(), true), o).empty());
  RscOptions unlimited = o;
  unlimited.max_spread = 0;
  EXPECT_EQ(FindMatches(flat, mask, uv, SampleDescriptor(flat, uv), std::vector<bool>(uv.rows(), true), unlimited).size(), pts.size());
  // A mask without foreground gives no matches.
  EXPECT_TRUE(FindMatches(db, cv::Mat(a.size(), CV_8U, cv::Scalar(0)), uv, feats, std::vector<bool>(uv.rows(), true), o).empty());
}

// The compact table of matchable pixels against a direct scan of the descriptor image: the
// entries are exactly the foreground pixels with a non-zero descriptor, and each vertex's best
// similarity and number of valid pixels agree with a brute-force window scan (Eigen, double).
TEST(Rsc, MatchablePixelsAgreeWithAWholeImageScan) {
  const int w = 64, h = 48;
  DescriptorImage d = ComputeDenseDescriptor(Texture(w, h, 9));
  cv::Mat mask(h, w, CV_8U, cv::Scalar(0));
  cv::ellipse(mask, cv::Point(30, 24), cv::Size(22, 14), 15, 0, 360, cv::Scalar(255), -1);
  std::fill_n(d.data.begin() + (static_cast<size_t>(24) * w + 30) * d.channels, d.channels, 0.f);  // a zero descriptor
  const MatchablePixels table = MakeMatchablePixels(d, mask);
  size_t expected = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t p = static_cast<size_t>(y) * w + x;
      ASSERT_EQ(table.before[p], static_cast<int32_t>(expected));
      if (mask.at<uint8_t>(y, x) <= 127 || (x == 30 && y == 24)) continue;
      ASSERT_EQ(table.pixel[expected], static_cast<int32_t>(p));
      EXPECT_NEAR(table.norm[expected], 1.0, 1e-6);  // the descriptor is L2-normalised
      ++expected;
    }
  EXPECT_EQ(table.size(), expected);
  EXPECT_EQ(table.before.back(), static_cast<int32_t>(expected));
  EXPECT_LT(table.size(), static_cast<size_t>(w) * h / 2);

  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(-4, 68);
  const int n = 60;
  MatXd uv(n, 2), features(n, d.channels);
  for (int i = 0; i < n; ++i) {
    uv(i, 0) = pos(rng), uv(i, 1) = pos(rng) * 0.75;
    const int sx = std::clamp(static_cast<int>(uv(i, 0)) + 1, 0, w - 1), sy = std::clamp(static_cast<int>(uv(i, 1)), 0, h - 1);
    for (int c = 0; c < d.channels; ++c) features(i, c) = d.At(sx, sy)[c] + 0.05 * std::sin(3.0 * c + i);
  }
  RscOptions o;
  o.eta = 0.6;
  o.max_spread = 0;
  const std::vector<RscMatch> matches = FindMatches(table, uv, features, std::vector<bool>(n, true), o);
  std::vector<const RscMatch*> by_vertex(n, nullptr);
  for (const RscMatch& m : matches) by_vertex[m.vertex] = &m;
  int compared = 0;
  for (int i = 0; i < n; ++i) {
    const long cx = std::lround(uv(i, 0)), cy = std::lround(uv(i, 1));
    double best = -2;
    int valid = 0;
    for (long y = std::max(0L, cy - o.radius); y <= std::min<long>(h - 1, cy + o.radius); ++y)
      for (long x = std::max(0L, cx - o.radius); x <= std::min<long>(w - 1, cx + o.radius); ++x) {
        if (mask.at<uint8_t>(y, x) <= 127 || (x == 30 && y == 24)) continue;
        Eigen::VectorXd px(d.channels);
        for (int c = 0; c < d.channels; ++c) px(c) = d.At(x, y)[c];
        const double s = features.row(i).dot(px) / (features.row(i).norm() * px.norm());
        best = std::max(best, s);
        valid += s > o.eta;
      }
    if (valid == 0) {
      EXPECT_EQ(by_vertex[i], nullptr) << "vertex " << i;
      continue;
    }
    ASSERT_NE(by_vertex[i], nullptr) << "vertex " << i;
    EXPECT_NEAR(by_vertex[i]->similarity, best, 1e-12);
    EXPECT_EQ(by_vertex[i]->num_valid, valid);
    ++compared;
  }
  EXPECT_GT(compared, 10);
}

TEST(Rsc, BadInputIsValueError) {
  EXPECT_THROW(ComputeDenseDescriptor(cv::Mat()), ValueError);
  EXPECT_THROW(ComputeDenseDescriptor(cv::Mat(10, 10, CV_8U)), ValueError);
  const DescriptorImage d = ComputeDenseDescriptor(Texture(20, 20, 1));
  EXPECT_THROW(FindMatches(d, cv::Mat(10, 10, CV_8U), MatXd::Zero(1, 2), MatXd::Zero(1, d.channels), {true}), ValueError);
  EXPECT_THROW(FindMatches(d, cv::Mat(20, 20, CV_8U), MatXd::Zero(2, 2), MatXd::Zero(1, d.channels), {true}), ValueError);
  EXPECT_THROW(MakeMatchablePixels(d, cv::Mat(20, 10, CV_8U)), ValueError);
  EXPECT_THROW(MakeMatchablePixels(d, cv::Mat(20, 20, CV_32F)), ValueError);
  EXPECT_THROW(ComputeDenseDescriptor(Texture(20, 20, 1), cv::Mat(10, 20, CV_8U)), ValueError);
  FeatureBaker baker(5, d.channels);
  EXPECT_THROW(baker.AddView(d, MatX2d::Zero(4, 2), MatX3d::Zero(5, 3), std::vector<double>(400)), ValueError);
  EXPECT_THROW(baker.AddView(d, MatX2d::Zero(5, 2), MatX3d::Zero(5, 3), std::vector<double>(10)), ValueError);
}

// Baking: only vertices in front of the rendered surface get features; views are averaged.
TEST(Rsc, BakingKeepsVisibleVerticesAndAveragesViews) {
  const DescriptorImage d = ComputeDenseDescriptor(Texture(20, 20, 2));
  MatX2d uv(3, 2);
  uv << 5, 5, 10, 10, 30, 3;                       // the third is outside the image
  MatX3d cam(3, 3);
  cam << 0, 0, 1.0, 0, 0, 2.0, 0, 0, 1.0;          // the second lies behind the surface at z = 1
  std::vector<double> depth(400, 1.0);
  FeatureBaker baker(3, d.channels);
  baker.AddView(d, uv, cam, depth);
  baker.AddView(d, uv, cam, depth);
  const FeatureBaker::Result r = baker.Finish(0);
  ASSERT_EQ(r.vertices, std::vector<int>({0}));
  const float* f = d.At(5, 5);
  double dot = 0;
  for (int c = 0; c < d.channels; ++c) dot += r.features(0, c) * f[c];
  EXPECT_NEAR(dot, 1.0, 1e-6);  // the average of two identical unit features, renormalised
}

}  // namespace
}  // namespace paw4d::recon
