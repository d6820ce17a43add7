#pragma once
// Loss terms of the ORMA fitting engine (paper: "Loss Functions" and its appendix;
// docs/reconstruction.md has the formulas and default weights). Each function returns the
// unweighted loss and, when asked, ADDS `scale` × its gradient to the given buffers, so the
// caller passes the term's weight as `scale`.
//
// Images are row-major H×W vectors of doubles. "pred" is the rendered (predicted) quantity,
// "obs" the observation (mask / depth of the input video, i.e. the target of the fit).
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "core/types.h"
#include "reconstruct/pixel_rect.h"

namespace paw4d::recon {

using Image = std::vector<double>;  // row-major H×W

// Edge terms are evaluated only inside a PixelRect: callers pass a rectangle outside of which
// both edge maps vanish (the band of the soft silhouette and the observed mask boundary), which
// makes the result exact and the cost proportional to the animal's size.

// Smooth-L1 (Huber) penalty ρ_β(x) = x²/(2β) for |x| < β, |x| − β/2 otherwise, and ρ'.
// (Inline: the edge and depth terms call them once per pixel.)
inline double SmoothL1(double x, double beta) {
  const double a = std::abs(x);
  return a < beta ? 0.5 * x * x / beta : a - 0.5 * beta;
}
inline double SmoothL1Derivative(double x, double beta) {
  if (std::abs(x) < beta) return x / beta;
  return x > 0 ? 1.0 : -1.0;
}

// Where a whole-image term may look: the pixels of `rect` in a `width`-wide image. The caller
// guarantees that the term's inputs vanish outside it (the terms then give the same value as a
// whole-image pass); gradients are written inside it only.
struct ImageRoi {
  int width = 0;
  PixelRect rect;
};

// L_dice = 1 − 2⟨A, M⟩ / (‖A‖₁ + ‖M‖₁ + ε). With `roi`, A and M must be 0 outside it and
// dL/dA is written inside it only (the renderer reads it on the soft band only).
double DiceLoss(const Image& pred, const Image& obs, double eps, double scale, Image* grad_pred,
                const ImageRoi* roi = nullptr);

// Sobel edge magnitude E(X)_q = sqrt(Gx² + Gy² + eps²) − eps with zero padding outside the
// image (Gx = [-1 0 1; -2 0 2; -1 0 1] correlation, Gy its transpose). `gx`, `gy` optional.
// Only pixels inside `roi` (default: the whole image) are computed; the others are 0.
Image SobelMagnitude(const Image& image, int width, int height, double eps, const PixelRect* roi = nullptr);
// Adds the adjoint: given dL/dE at `image` (read inside `roi` only), adds dL/d(image) to
// `grad_image` (written inside `roi` grown by one pixel).
void SobelMagnitudeBackward(const Image& image, int width, int height, double eps, const Image& grad_magnitude,
                            Image* grad_image, const PixelRect* roi = nullptr);

// The Sobel edge magnitude E(X) of an image inside a rectangle (the values of SobelMagnitude
// there), kept with what its backward pass needs: both boundary terms of a frame share one. An
// EdgeMap kept between calls (Compute) reuses its buffers.
//
// Sparse evaluation: with `soft` (a W·H mask, e.g. the renderer's band), the caller guarantees
// that every pixel of `rect` whose 3×3 neighbourhood holds no `soft` pixel has a constant 3×3
// neighbourhood inside the image (a hard 0/1 image away from its soft band). There Gx = Gy = 0
// and E = sqrt(eps²) − eps, which is exactly 0 for the eps values where that rounds to 0 (as
// 1e-2 does; otherwise every pixel is computed). E is then computed on the spans only: runs of
// pixels within one pixel of a `soft` pixel, or on the image border (zero padding), or where
// `other` (optional W·H, e.g. the observed E(M)) is non-zero, so that a loss over both maps may
// visit the spans only. The sums of the boundary terms see the same non-zero values in the same
// order either way, so results are bit-identical to a whole-rectangle pass.
class EdgeMap {
 public:
  // A run of pixels u0..u1 (inclusive) of image row v.
  struct Span {
    int v, u0, u1;
  };
  EdgeMap() = default;
  EdgeMap(const Image& image, int width, int height, const PixelRect& rect, double eps);
  // Recomputes E of `image` inside `rect` (see above for `soft` and `other`; null = every pixel of
  // `rect`), reusing the buffers of the last call.
  void Compute(const Image& image, int width, int height, const PixelRect& rect, double eps,
               const std::vector<uint8_t>* soft = nullptr, const Image* other = nullptr);
  const PixelRect& rect() const { return r_; }
  int width() const { return w_; }
  int height() const { return h_; }
  // The pixels of rect() where E or `other` may be non-zero, row-major order (runs of one row
  // ascending in u). E is exactly 0 elsewhere.
  const std::vector<Span>& spans() const { return spans_; }
  // E at pixel (u, v) of rect() (0 outside the spans).
  double at(int u, int v) const { return mag_[Local(u, v)]; }
  // Index of (u, v) in rect-sized buffers (row-major over rect()).
  size_t Local(int u, int v) const { return static_cast<size_t>(v - r_.v0) * rw_ + (u - r_.u0); }
  size_t size() const { return static_cast<size_t>(rw_) * rh_; }
  // Adds dL/d(image) to `grad_image` (full image, written inside rect() grown by one pixel) given
  // dL/dE at the pixels of rect() (`grad_magnitude`, rect-sized, Local order; read on the spans only).
  void Backward(const std::vector<double>& grad_magnitude, Image* grad_image) const;
  // The same for dL/dE = `grad` at every pixel of rect().
  void BackwardUniform(double grad, Image* grad_image) const;
  // A rect-sized scratch buffer (Local order) for a caller's dL/dE, kept between calls.
  std::vector<double>& GradientScratch() const {
    if (grad_scratch_.size() < size()) grad_scratch_.resize(size());
    return grad_scratch_;
  }
  // The spans hold every non-zero pixel of `x` inside rect() (it was Compute's `other`, or
  // the spans are whole rows).
  bool SpansCover(const Image& x) const { return !sparse_ || &x == other_; }

 private:
  void MakeSpans(const std::vector<uint8_t>* soft, const Image* other);
  void ClearSpans();
  template <class GradAt>
  void BackwardImpl(GradAt&& grad_at, Image* grad_image) const;

  int w_ = 0, h_ = 0;
  PixelRect r_;
  int rw_ = 0, rh_ = 0;
  std::vector<Span> spans_;
  std::vector<int32_t> row_spans_;      // spans of rect row j: spans_[row_spans_[j] .. row_spans_[j + 1])
  bool sparse_ = false;                 // the spans are not whole rows
  const Image* other_ = nullptr;
  std::vector<double> gx_, gy_, norm_;  // Sobel responses, sqrt(Gx² + Gy² + eps²): valid on the spans
  std::vector<double> mag_;             // E: rect-sized, 0 outside the spans
  std::vector<uint8_t> near_soft_;      // scratch of MakeSpans
  // Backward's dE/dG buffers padded by 2 pixels (0 outside the spans, restored after each use),
  // the output runs, and the callers' scratch.
  mutable std::vector<double> dgx_, dgy_;
  mutable std::vector<Span> out_spans_;
  mutable std::vector<double> grad_scratch_;
};

// L_per = ρ(‖E(A)‖₁ / (‖E(M)‖₁ + ε) − 1): similar overall boundary length. `obs_edges` = E(M).
double BoundaryRatioLoss(const Image& pred, const Image& obs_edges, int width, int height, double edge_eps,
                         double beta, double scale, Image* grad_pred, const PixelRect* roi = nullptr);
// L_bound = Σ_q ρ(E(A)_q − E(M)_q) / (‖E(M)‖₁ + ε): local boundary alignment, normalised by the
// observed boundary length so that it does not depend on the image size.
double BoundaryAlignLoss(const Image& pred, const Image& obs_edges, int width, int height, double edge_eps,
                         double beta, double scale, Image* grad_pred, const PixelRect* roi = nullptr);
// The same two terms on a precomputed E(A) (`pred_edges`, evaluated inside its rectangle).
double BoundaryRatioLoss(const EdgeMap& pred_edges, const Image& obs_edges, double beta, double scale, Image* grad_pred);
double BoundaryAlignLoss(const EdgeMap& pred_edges, const Image& obs_edges, double beta, double scale, Image* grad_pred);

// L_surf = mean over pixels q with pred_depth_q > 0, obs_mask_q and obs_depth_q > 0 of
// ρ((z_pred − z_obs) / z_ref), z_ref = mean observed foreground depth (a unit-free residual).
// Returns 0 (no gradient) when no pixel qualifies; `num_pixels` (optional) gets the count.
// With `roi`: `obs_mask` must be 0 outside it.
double SurfaceDepthLoss(const Image& pred_depth, const Image& obs_depth, const std::vector<uint8_t>& obs_mask,
                        double beta, double scale, Image* grad_pred_depth, int64_t* num_pixels = nullptr,
                        const ImageRoi* roi = nullptr);
// L_root = ρ((z̄_pred − z̄_obs) / z̄_obs): the whole animal's camera-space depth, with z̄_pred the
// mean rendered depth over the rendered foreground and z̄_obs the mean observed depth over the
// observed mask (valid depth only). Places the animal along the viewing ray even where the
// silhouettes do not overlap yet. 0 when either set is empty.
// With `roi`: `obs_mask` and `pred_depth` must be 0 outside it.
double RootDepthLoss(const Image& pred_depth, const Image& obs_depth, const std::vector<uint8_t>& obs_mask,
                     double beta, double scale, Image* grad_pred_depth, const ImageRoi* roi = nullptr);

// L_pose = mean over joints 1..J−1 and axes of (θ − θ_init)² (the root / global orientation
// row 0 is not included). Adds to `grad_pose` (J×3).
double PoseMseLoss(const MatX3d& pose, const MatX3d& pose_init, double scale, MatX3d* grad_pose);

// Second-order temporal terms over T frames (0 when T < 3):
// L = 1/(T−2) Σ_{t=1}^{T−2} ‖x_{t+1} − 2x_t + x_{t−1}‖² for rows of any width (each x_t a
// row-vector); adds to `grad` (T×D).
double SecondDifferenceLoss(const MatXd& x, double scale, MatXd* grad);
// L_rot on global rotations given as axis-angle rows (T×3): the same on the rotation matrices,
// ‖R_{t+1} − 2R_t + R_{t−1}‖_F², free of the axis-angle wrap-around; adds to `grad` (T×3).
double RotationSecondDifferenceLoss(const MatX3d& axis_angles, double scale, MatX3d* grad);

}  // namespace paw4d::recon
