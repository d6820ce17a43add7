#pragma once
// Robust semantic correspondences (RSC, issue 8): a built-in, non-learned dense descriptor,
// feature baking onto model vertices from a reference frame, per-frame matching of projected
// vertices within a local foreground window, and a weighted 2-D loss with its gradient.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/types.h"

namespace paw4d::recon {

// Per-pixel descriptor: for each scale σ in {1, 2, 4} px, Gaussian-blurred Lab colour (3) and a
// 4-bin gradient-orientation histogram of the blurred grey image (magnitude-weighted, blurred
// again by σ); each channel standardised (mean, standard deviation) over the foreground pixels
// (`mask` > 127; the whole image when `mask` is empty or has no foreground), so that framing and
// background do not change the animal's descriptors; then each pixel's vector L2-normalised.
struct DescriptorImage {
  int width = 0, height = 0, channels = 0;
  std::vector<float> data;  // row-major, (y·width + x)·channels + c
  const float* At(int x, int y) const { return data.data() + (static_cast<size_t>(y) * width + x) * channels; }
};
// `bgr` CV_8UC3, `mask` CV_8U of the same size or empty. Throws ValueError on an empty or
// non-8-bit 3-channel image or a mask of another size / type.
DescriptorImage ComputeDenseDescriptor(const cv::Mat& bgr, const cv::Mat& mask = cv::Mat());

// Features of the vertices at pixel positions `uv` (#N×2, integer = pixel centres), nearest
// pixel; rows of vertices outside the image are zero. Result #N×C.
MatXd SampleDescriptor(const DescriptorImage& desc, const MatXd& uv);

struct RscOptions {
  int radius = 6;          // search window half-size N(u) (pixels at the fitting resolution)
  double eta = 0.7;        // a vertex is reliable when its best cosine similarity exceeds η
  double tau = 0.02;       // soft weights α_{u,p} ∝ exp(s_{u,p} / τ) over the valid matches
  double max_spread = 1.5; // ... and the match is kept only when it is localised: the α-weighted
                           // RMS distance of the valid pixels from p̄_u is at most this (pixels);
                           // 0 = no limit. Uniform fur matches everywhere in the window, and its
                           // soft target (the window's centroid) would pull vertices inwards.
  void Check() const;      // ValueError naming the field
};
struct RscMatch {
  int vertex = 0;          // index into the rows given to FindMatches
  Vec2d target;            // soft target p̄_u = Σ_p α_{u,p}·p (pixel centres, (u, v))
  double similarity = 0;   // best cosine similarity max_p s_{u,p} (> η)
  int num_valid = 0;       // window pixels with s_{u,p} > η that form the soft target
  double spread = 0;       // α-weighted RMS distance of those pixels from the target (pixels)
};
// For every row i with `visible[i]`: cosine similarities s_{i,p} between `features.row(i)` and
// the descriptor at the foreground pixels p (mask > 127) of the window of half-size `radius`
// around round(uv_i); the vertex is kept when max_p s_{i,p} > η, and its target is the α-weighted
// mean of the pixels with s_{i,p} > η, α ∝ exp(s/τ) (paper, "Robust Semantic Correspondence"),
// provided that the match is localised (spread ≤ max_spread).
std::vector<RscMatch> FindMatches(const DescriptorImage& desc, const cv::Mat& mask, const MatXd& uv,
                                  const MatXd& features, const std::vector<bool>& visible, const RscOptions& options = {});
// The pixels of a frame that can match: foreground (`mask` > 127) with a descriptor of squared
// norm ≥ 1e-24, in row-major order (the entries), with their norms and descriptors. The fit
// matches every frame in every epoch and prepares each frame once; the animal covers a small part
// of the image, so that this table is a fraction of the descriptor image, and a window's
// candidates in one image row are one contiguous run of entries. The descriptors are stored
// channel-major per image row, so that a run's values of one channel are contiguous: channel c of
// entry k in row y is descriptor[channels·before[y·width] + c·n_y + (k − before[y·width])], with
// n_y the row's number of entries.
struct MatchablePixels {
  int width = 0, height = 0, channels = 0;
  std::vector<int32_t> before;    // (width·height + 1): number of entries before pixel y·width + x
  std::vector<int32_t> pixel;     // per entry: y·width + x
  std::vector<double> norm;       // per entry: ‖descriptor‖₂ (> 0)
  std::vector<float> descriptor;  // channels × entries, channel-major per image row (above)
  size_t size() const { return pixel.size(); }
};
// Throws ValueError when the mask is not 8-bit or not the descriptor's size.
MatchablePixels MakeMatchablePixels(const DescriptorImage& desc, const cv::Mat& mask);
// The same matching with the frame's table (MakeMatchablePixels of its descriptor and mask).
std::vector<RscMatch> FindMatches(const MatchablePixels& pixels, const MatXd& uv, const MatXd& features,
                                  const std::vector<bool>& visible, const RscOptions& options = {});

// L = (1/|U|) Σ_{u∈U} ‖uv_u − p̄_u‖² (pixels²; 0 without matches), U = the matched vertices; when
// `grad` is given it receives dL/duv (#N×2), the matches held fixed. (The paper prints
// Σ_p α(1 − s) as the loss; as written it has no derivative with respect to the projection, so
// the fit uses this attraction to the soft match, which has the same minimiser when the
// descriptors are sharp; docs/reconstruction.md.)
double RscLoss(const MatXd& uv, const std::vector<RscMatch>& matches, MatXd* grad = nullptr);

// Features baked on vertices from one or more views (docs/reconstruction.md, "Feature baking"):
// per view, the vertices visible in it (in front of the image, inside it, and not behind the
// rendered depth of the same mesh by more than `depth_tolerance` relative) get the descriptor
// at their projected pixel; the views are averaged per vertex and L2-normalised.
class FeatureBaker {
 public:
  FeatureBaker(int num_vertices, int channels);
  // `projected` #V×2 pixel positions, `vertices_in_camera` #V×3 (metres), `depth` H×W planar
  // depth of the rendered mesh in this view (metres, 0 = background), `desc` of the same size.
  void AddView(const DescriptorImage& desc, const MatX2d& projected, const MatX3d& vertices_in_camera,
               const std::vector<double>& depth, double depth_tolerance = 0.02);
  // Same for the mesh (`vertices_world`, `faces`) seen by `camera` (intrinsics of the
  // descriptor's size): projects it and renders its depth with the core rasteriser.
  void AddRenderedView(const DescriptorImage& desc, const Camera& camera, const MatX3d& vertices_world,
                       const MatX3i& faces);
  // The vertices seen in at least one view (ascending ids), at most `max_vertices` of them
  // (evenly strided: RSC uses sparse correspondences), and their averaged, normalised features.
  struct Result {
    std::vector<int> vertices;
    MatXd features;  // #vertices × C
  };
  Result Finish(int max_vertices) const;

 private:
  MatXd sum_;
  std::vector<int> count_;
};

// Pixel-wise visibility of a vertex in a rendered view (the rule of FeatureBaker::AddView and of
// the fitter's RSC term): inside the image, z > 0, and z ≤ depth(round(uv))·(1 + tolerance) at a
// foreground pixel.
bool VertexVisible(const Vec2d& uv, double z, const std::vector<double>& depth, int width, int height,
                   double tolerance = 0.02);

}  // namespace paw4d::recon
