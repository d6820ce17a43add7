#pragma once
// Imported per-frame feature maps (e.g. DINOv2/v3, AnyUp; docs/formats/priors.md, kind
// `features`) as RSC descriptors (rsc.h DescriptorImage) at the fitting resolution
// (docs/reconstruction.md, "Imported features (DINO, AnyUp)").
//
// Pipeline: read PRIOR_DIR/<directory>/<frame>.npy, float32 (grid_h, grid_w, C); fit a PCA to
// k = min(max_channels, C) components on the reference frame's foreground cells (all cells when
// fewer than 2·k of them lie on the mask); project every frame on that basis (mean-centred with
// the reference mean); upsample each component bilinearly from the cell centres to the
// fitting-resolution pixel centres (clamped at the borders); L2-normalise each pixel.
//
// Coordinates: cell (i, j) has its centre at full-image pixel ((j + 0.5)·stride_x − 0.5,
// (i + 0.5)·stride_y − 0.5) (integer = pixel centre); a fitting pixel x' (of w' pixels, full
// image W) is full-image pixel u = (x' + 0.5)·W/w' − 0.5 (Intrinsics::Resized). Hence the
// continuous cell coordinate of x' is j(x') = (x' + 0.5)·(W/w')/stride_x − 0.5.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/fs.h"
#include "core/json_io.h"
#include "reconstruct/sequence_inputs.h"
#include "reconstruct/rsc.h"

namespace paw4d::recon {

struct ImportedFeatureOptions {
  int max_channels = 32;       // PCA components kept (k = min(max_channels, C))
  bool normalise = true;       // L2-normalise each pixel; false keeps the raw PCA coefficients
  int max_pca_cells = 8192;    // cells used to fit the PCA at most (evenly strided subset)
  void Check() const;          // ValueError naming the field
};

// The `features` manifest entry of a priors sequence, and where its files are.
struct FeatureGridSpec {
  fs::path directory;          // PRIOR_DIR/<directory>
  std::string source;          // free-text name given at import ("dinov2-vitb14")
  int grid_width = 0, grid_height = 0, channels = 0;
  double stride_x = 0, stride_y = 0;  // full-image pixels per cell
};
// Throws ValueError when `in.priors` has no "features" entry (or `in.prior_dir` is empty), and
// FormatError naming the manifest entry when a field is missing or not positive.
FeatureGridSpec ReadFeatureGridSpec(const SequenceInputs& in);

// One frame's feature map: row-major cells, cell (i, j) at (i·grid_width + j)·channels.
struct FeatureGrid {
  int grid_width = 0, grid_height = 0, channels = 0;
  std::vector<float> data;
  const float* Cell(int i, int j) const { return data.data() + (static_cast<size_t>(i) * grid_width + j) * channels; }
};
// Reads one .npy (float16/32/64, 3-D) and checks its shape against `spec`; FormatError naming
// `file` when it is missing, not 3-D, of another shape / channel count, or has a non-finite value.
FeatureGrid ReadFeatureGrid(const fs::path& file, const FeatureGridSpec& spec);

// Geometry shared by the cell-to-pixel mappings.
struct FeatureGridGeometry {
  int grid_width = 0, grid_height = 0;
  double stride_x = 0, stride_y = 0;   // full-image pixels per cell
  int image_width = 0, image_height = 0;  // full image (W, H)
  int fit_width = 0, fit_height = 0;      // fitting resolution (w', h')
};

// Cells whose centre falls on a foreground pixel of `mask_binary` (fit resolution, row-major
// fit_width × fit_height, nonzero = foreground): centre → full-image pixel → fit pixel
// x' = round((u + 0.5)·w'/W − 0.5); cells whose centre lies outside the fit image are background.
std::vector<uint8_t> ForegroundCells(const FeatureGridGeometry& g, const std::vector<uint8_t>& mask_binary);

struct FeaturePca {
  Eigen::VectorXd mean;        // C
  Eigen::MatrixXd basis;       // C × k, orthonormal columns, decreasing variance; the entry of
                               // largest |.| of each column is positive
  Eigen::VectorXd variance;    // k eigenvalues of the covariance (decreasing)
  double total_variance = 0;   // trace of the covariance
  int cells = 0;               // cells the PCA was fitted on
};
// PCA of the cells with `use_cell` nonzero (all cells when `use_cell` is empty); at most
// `max_cells` of them, evenly strided. ValueError when no cell is selected or k < 1.
FeaturePca FitFeaturePca(const FeatureGrid& grid, const std::vector<uint8_t>& use_cell, int k, int max_cells = 8192);

// basisᵀ·(x − mean) for every cell: grid_h·grid_w × k, row-major.
std::vector<double> ProjectCells(const FeatureGrid& grid, const FeaturePca& pca);

// Bilinear upsampling of `cells` (grid_h·grid_w × k, row-major) from the cell centres to the
// fit-resolution pixel centres (continuous cell coordinates clamped to [0, grid_w − 1] ×
// [0, grid_h − 1]); each pixel L2-normalised when `normalise` (a zero vector stays zero).
DescriptorImage UpsampleCells(const std::vector<double>& cells, int k, const FeatureGridGeometry& g, bool normalise);

// Every frame of `in` as a DescriptorImage at its fitting resolution
// (frames[t].camera.intrinsics width × height), from the priors' feature maps, PCA fitted on
// frame `reference_frame`. Throws ValueError without a "features" prior or for a bad
// reference frame, FormatError naming the file for a bad feature map. `report` (optional)
// receives source, channels in/out, grid, PCA cells, whether they were the foreground, and the
// explained variance fraction.
std::vector<DescriptorImage> LoadImportedDescriptors(const SequenceInputs& in, int reference_frame,
                                                     const ImportedFeatureOptions& options, Json* report = nullptr);
inline std::vector<DescriptorImage> LoadImportedDescriptors(const SequenceInputs& in, int reference_frame,
                                                            int max_channels = 32) {
  ImportedFeatureOptions o;
  o.max_channels = max_channels;
  return LoadImportedDescriptors(in, reference_frame, o);
}

}  // namespace paw4d::recon
