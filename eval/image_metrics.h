#pragma once
// 2-D metrics on 8-bit images (docs/metrics.md, "2D Appearance"). Images are cv::Mat CV_8UC3
// in OpenCV's BGR order (channel order matters only for GMSD's luminance), masks CV_8UC1 0/255.
// `pred` is the composited prediction, `gt` the dataset frame; both the same size.
#include <limits>
#include <string>

#include <opencv2/core.hpp>

namespace paw4d::eval {

inline constexpr double kPsnrCap = 100.0;  // dB, reported when the images are identical

// An 8- or 16-bit gray, BGR or BGRA image as CV_8UC3 BGR (16-bit scaled by 1/257, alpha
// dropped). Throws FormatError naming `file` for other depths or channel counts.
cv::Mat ToBgr8(const cv::Mat& image, const std::string& file);

// 2-D silhouette IoU |P ∩ G| / |P ∪ G| over pixels (> 0 counts as foreground); 1 when both
// masks are empty.
double MaskIoU(const cv::Mat& pred_mask, const cv::Mat& gt_mask);

// PSNR = 10 log10(255² / MSE), MSE over all channels of the pixels where `region` is non-zero
// (every pixel when `region` is empty). Capped at kPsnrCap; NaN when the region is empty.
double Psnr(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& region = cv::Mat());

// Single-scale SSIM (Wang et al. 2004) as skimage structural_similarity(gaussian_weights=True,
// sigma=1.5, use_sample_covariance=False, data_range=255) and piq.ssim(downsample=False): 11-tap
// σ = 1.5 Gaussian window, k1 = 0.01, k2 = 0.03, valid region only, mean over channels (piq's
// default downsample=True would first average-pool images with a short side ≥ 384 px).
// NaN when a side is shorter than 11 pixels.
double Ssim(const cv::Mat& pred, const cv::Mat& gt);

// MS-SSIM as piq.multi_scale_ssim (defaults): 5 scales with weights
// (0.0448, 0.2856, 0.3001, 0.2363, 0.1333); before scales 2–5, p = max(H mod 2, W mod 2) rows on
// top and columns on the left replicated, then 2×2 average pooling (an odd last row / column
// dropped); relu on cs / ssim, product over scales, mean over channels. NaN when a side is
// ≤ 160 pixels.
double MsSsim(const cv::Mat& pred, const cv::Mat& gt);

// Ssim and MsSsim in one pass (the first MS-SSIM scale is the SSIM computation); same values.
void SsimAndMsSsim(const cv::Mat& pred, const cv::Mat& gt, double* ssim, double* ms_ssim);

// GMSD (Xue et al. 2014) as piq.gmsd (defaults): luminance Y = 0.299 R + 0.587 G + 0.114 B of
// the images scaled to [0, 1], bottom/right zero padding of max(H mod 2, W mod 2), 2×2 average
// pooling, Prewitt gradient magnitudes (kernels / 3, zero padding 1), GMS = (2 g_p g_g + c) /
// (g_p² + g_g² + c) with c = 170 / 255², score = population std of GMS. Lower is better.
double Gmsd(const cv::Mat& pred, const cv::Mat& gt);

// Every 2-D appearance metric of one frame in one pass over shared float64 channel planes
// (same values as the functions above): PSNR over all pixels, PSNR over `region` (e.g. the
// union of the silhouettes), SSIM, MS-SSIM (NaN when a side is ≤ 160 px) and GMSD.
struct ImageMetrics {
  double psnr = std::numeric_limits<double>::quiet_NaN();
  double psnr_masked = std::numeric_limits<double>::quiet_NaN();
  double ssim = std::numeric_limits<double>::quiet_NaN();
  double ms_ssim = std::numeric_limits<double>::quiet_NaN();
  double gmsd = std::numeric_limits<double>::quiet_NaN();
};
ImageMetrics ComputeImageMetrics(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& region);

}  // namespace paw4d::eval
