#pragma once
// Robust semantic correspondences (RSC, issue 8): a built-in, non-learned dense descriptor,
// feature baking onto model vertices from a reference frame, per-frame matching of projected
// vertices within a local foreground window, and a weighted 2-D loss with its gradient.
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/types.h"

namespace paw4d::recon {

// Per-pixel descriptor: for each scale σ in {1, 2, 4} px, Gaussian-blurred Lab colour (3) and a
// 4-bin gradient-orientation histogram of the blurred grey image (magnitude-weighted, blurred
// again by σ); each channel standardised over the image, then the vector L2-normalised.
struct DescriptorImage {
  int width = 0, height = 0, channels = 0;
  std::vector<float> data;  // row-major, (y·width + x)·channels + c
  const float* At(int x, int y) const { return data.data() + (static_cast<size_t>(y) * width + x) * channels; }
};
// `bgr` CV_8UC3. Throws ValueError on an empty or non-8-bit 3-channel image.
DescriptorImage ComputeDenseDescriptor(const cv::Mat& bgr);

// Features of the vertices at pixel positions `uv` (#N×2, integer = pixel centres), nearest
// pixel; rows of vertices outside the image are zero. Result #N×C.
MatXd SampleDescriptor(const DescriptorImage& desc, const MatXd& uv);

struct RscOptions {
  int radius = 6;          // search window half-size (pixels)
  double eta = 0.7;        // minimum cosine similarity kept
  double tau = 0.1;        // soft weight exp(s / τ)
};
struct RscMatch {
  int vertex = 0;          // index into the rows given to FindMatches
  Vec2d target;            // matched pixel (u, v)
  double similarity = 0;   // cosine similarity
  double weight = 0;       // exp(similarity / τ)
};
// For every row i with `visible[i]`: the foreground pixel (mask > 127) within the window around
// round(uv_i) whose descriptor has the largest cosine similarity with `features.row(i)`; kept
// when it exceeds η.
std::vector<RscMatch> FindMatches(const DescriptorImage& desc, const cv::Mat& mask, const MatXd& uv,
                                  const MatXd& features, const std::vector<bool>& visible, const RscOptions& options = {});

// L = Σ_m w_m ‖uv_{v_m} − target_m‖² / Σ_m w_m (pixels²; 0 without matches); when `grad` is
// given it receives dL/duv (#N×2), matches held fixed.
double RscLoss(const MatXd& uv, const std::vector<RscMatch>& matches, MatXd* grad = nullptr);

}  // namespace paw4d::recon
