// 2-D metrics: analytic values (PSNR of known noise, IoU of known masks) and invariants.
#include <gtest/gtest.h>

#include <cmath>
#include <tuple>

#include <opencv2/imgproc.hpp>

#include "eval/image_metrics.h"
#include "tests/eval/image_metrics_reference.h"

namespace paw4d::eval {
namespace {

cv::Mat Pattern(int h, int w) {
  cv::Mat m(h, w, CV_8UC3);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) m.at<cv::Vec3b>(r, c) = cv::Vec3b((r * 3) % 200 + 20, (c * 5) % 200 + 20, ((r + c) * 7) % 200 + 20);
  return m;
}

TEST(Psnr, KnownNoise) {
  const cv::Mat gt = Pattern(40, 50);
  cv::Mat pred = gt.clone();
  // ±5 on every channel in a checkerboard: MSE = 25 exactly.
  for (int r = 0; r < pred.rows; ++r)
    for (int c = 0; c < pred.cols; ++c)
      for (int k = 0; k < 3; ++k) pred.at<cv::Vec3b>(r, c)[k] += ((r + c) % 2 ? 5 : -5);
  EXPECT_NEAR(Psnr(pred, gt), 10 * std::log10(255.0 * 255.0 / 25.0), 1e-12);
  EXPECT_EQ(Psnr(gt, gt), kPsnrCap);
  // Masked: errors only inside the region count.
  cv::Mat region = cv::Mat::zeros(40, 50, CV_8UC1);
  region(cv::Rect(0, 0, 10, 10)).setTo(255);
  cv::Mat partial = gt.clone();
  pred(cv::Rect(0, 0, 10, 10)).copyTo(partial(cv::Rect(0, 0, 10, 10)));
  EXPECT_NEAR(Psnr(partial, gt, region), 10 * std::log10(255.0 * 255.0 / 25.0), 1e-12);
  EXPECT_NEAR(Psnr(partial, gt), 10 * std::log10(255.0 * 255.0 / (25.0 * 100 / 2000)), 1e-9);
  EXPECT_TRUE(std::isnan(Psnr(partial, gt, cv::Mat::zeros(40, 50, CV_8UC1))));
}

TEST(MaskIoU, KnownMasks) {
  cv::Mat a = cv::Mat::zeros(10, 10, CV_8UC1), b = a.clone();
  a(cv::Rect(0, 0, 6, 10)).setTo(255);  // 60 px
  b(cv::Rect(3, 0, 6, 10)).setTo(255);  // 60 px, overlap 30
  EXPECT_NEAR(MaskIoU(a, b), 30.0 / 90.0, 1e-15);
  EXPECT_EQ(MaskIoU(cv::Mat::zeros(4, 4, CV_8UC1), cv::Mat::zeros(4, 4, CV_8UC1)), 1.0);
}

TEST(Perceptual, IdentityAndMonotonicInNoise) {
  const cv::Mat gt = Pattern(200, 180);
  EXPECT_NEAR(Ssim(gt, gt), 1.0, 1e-12);
  EXPECT_NEAR(MsSsim(gt, gt), 1.0, 1e-12);
  EXPECT_NEAR(Gmsd(gt, gt), 0.0, 1e-12);
  double last_ms = 1, last_g = 0;
  for (double sigma : {4.0, 12.0, 30.0}) {
    cv::Mat noise(gt.size(), CV_8UC3), noisy;
    cv::RNG rng(1);
    rng.fill(noise, cv::RNG::NORMAL, 0, sigma);
    cv::Mat gt16, n16;
    gt.convertTo(gt16, CV_16SC3);
    noise.convertTo(n16, CV_16SC3);
    cv::Mat sum = gt16 + n16;
    sum.convertTo(noisy, CV_8UC3);
    const double ms = MsSsim(noisy, gt), g = Gmsd(noisy, gt);
    EXPECT_LT(ms, last_ms);
    EXPECT_GT(g, last_g);
    last_ms = ms;
    last_g = g;
  }
  EXPECT_TRUE(std::isnan(MsSsim(Pattern(100, 300), Pattern(100, 300))));  // ≤ 160 px side
  {
    cv::Mat noise(gt.size(), CV_8UC3), noisy;
    cv::RNG rng(5);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 30);
    noisy = gt + noise;
    double s, ms;
    SsimAndMsSsim(noisy, gt, &s, &ms);
    EXPECT_EQ(s, Ssim(noisy, gt));  // the fused pass gives the same numbers
    EXPECT_LT(ms, 1.0);
    EXPECT_GT(ms, 0.0);
  }
  // Odd sizes exercise the padding rules.
  EXPECT_NEAR(MsSsim(Pattern(201, 199), Pattern(201, 199)), 1.0, 1e-12);
  EXPECT_NEAR(Gmsd(Pattern(31, 17), Pattern(31, 17)), 0.0, 1e-12);
}

// The fused float64 kernels against the straightforward reference implementation (the code
// before the optimisation) on noisy natural-ish images of even, odd and small sizes.
TEST(ImageMetrics, FastKernelsMatchReference) {
  auto rel = [](double a, double b) { return std::abs(a - b) / std::max(1e-300, std::abs(b)); };
  int seed = 0;
  for (const auto& [h, w, channels] : {std::tuple{512, 512, 3}, std::tuple{201, 199, 3}, std::tuple{170, 333, 1},
                                       std::tuple{31, 17, 3}, std::tuple{11, 12, 1}}) {
    cv::Mat gt(h, w, CV_8UC(channels)), noise(h, w, CV_8UC(channels)), pred;
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w * channels; ++c) gt.ptr<uint8_t>(r)[c] = static_cast<uint8_t>((r * 3 + c * 5 + (r * c) % 17) % 256);
    cv::RNG rng(++seed);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 40);
    pred = gt + noise;
    cv::Mat region = cv::Mat::zeros(h, w, CV_8UC1);
    cv::circle(region, cv::Point(w / 2, h / 2), std::min(h, w) / 3, cv::Scalar(255), -1);
    SCOPED_TRACE(::testing::Message() << h << "x" << w << "x" << channels);
    EXPECT_EQ(Psnr(pred, gt), reference::Psnr(pred, gt));
    EXPECT_EQ(Psnr(pred, gt, region), reference::Psnr(pred, gt, region));
    EXPECT_EQ(MaskIoU(region, gt.channels() == 1 ? gt : region), reference::MaskIoU(region, gt.channels() == 1 ? gt : region));
    EXPECT_LT(rel(Ssim(pred, gt), reference::Ssim(pred, gt)), 1e-12);
    const double ms = MsSsim(pred, gt), ms_ref = reference::MsSsim(pred, gt);
    EXPECT_EQ(std::isnan(ms), std::isnan(ms_ref));
    if (!std::isnan(ms_ref)) {
      EXPECT_LT(rel(ms, ms_ref), 1e-12);
    }
    EXPECT_LT(rel(Gmsd(pred, gt), reference::Gmsd(pred, gt)), 1e-10);
    const ImageMetrics all = ComputeImageMetrics(pred, gt, region);
    EXPECT_EQ(all.psnr, Psnr(pred, gt));
    EXPECT_EQ(all.psnr_masked, Psnr(pred, gt, region));
    EXPECT_EQ(all.ssim, Ssim(pred, gt));
    EXPECT_EQ(std::isnan(all.ms_ssim), std::isnan(ms));
    if (!std::isnan(ms)) {
      EXPECT_EQ(all.ms_ssim, ms);
    }
    EXPECT_EQ(all.gmsd, Gmsd(pred, gt));
  }
  EXPECT_THROW(Ssim(cv::Mat::zeros(20, 20, CV_8UC3), cv::Mat::zeros(20, 21, CV_8UC3)), ValueError);
}

// A composite equals the GT frame outside the predicted silhouette: windows with identical
// content are not recomputed (SSIM = CS = 1 exactly there). Same values as the full reference
// computation up to its own cancellation error in those windows.
TEST(ImageMetrics, IdenticalRegionsMatchReference) {
  auto rel = [](double a, double b) { return std::abs(a - b) / std::max(1e-300, std::abs(b)); };
  for (const auto& [h, w, channels] : {std::tuple{512, 512, 3}, std::tuple{203, 181, 1}}) {
    cv::Mat gt(h, w, CV_8UC(channels)), noise(h, w, CV_8UC(channels));
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w * channels; ++c) gt.ptr<uint8_t>(r)[c] = static_cast<uint8_t>((r * 7 + c * 3 + (r * c) % 23) % 256);
    cv::RNG rng(9);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 60);
    cv::Mat pred = gt.clone(), blob = cv::Mat::zeros(h, w, CV_8UC1);
    cv::ellipse(blob, cv::Point(w / 3, h / 2), cv::Size(w / 6, h / 5), 20, 0, 360, cv::Scalar(255), -1);
    cv::Mat changed = gt + noise;
    changed.copyTo(pred, blob);
    pred.at<uint8_t>(h - 1, w * channels - 1) ^= 1;  // one differing pixel in a far corner
    SCOPED_TRACE(::testing::Message() << h << "x" << w << "x" << channels);
    EXPECT_LT(rel(Ssim(pred, gt), reference::Ssim(pred, gt)), 1e-11);
    EXPECT_LT(rel(MsSsim(pred, gt), reference::MsSsim(pred, gt)), 1e-11);
    EXPECT_LT(rel(Gmsd(pred, gt), reference::Gmsd(pred, gt)), 1e-10);
    EXPECT_LT(Ssim(pred, gt), 1.0);
    EXPECT_EQ(Ssim(gt, gt), 1.0);  // every window identical: exactly 1
  }
  EXPECT_THROW(Psnr(cv::Mat::zeros(20, 20, CV_32FC1), cv::Mat::zeros(20, 20, CV_32FC1)), ValueError);
}

}  // namespace
}  // namespace paw4d::eval
