#include "reconstruct/imported_features.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <thread>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/errors.h"
#include "core/npy.h"
#include "core/option_checks.h"

namespace paw4d::recon {
namespace {

constexpr const char* kReimportHint = "re-import the feature maps with `paw4d-import prior features`";

using RowMatXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMatXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Continuous cell coordinate of fit pixel `x` along one axis (see the header): fit pixel →
// full-image pixel u = (x + 0.5)·full/fit − 0.5 → cell coordinate (u + 0.5)/stride − 0.5, clamped
// to [0, cells − 1]; returns the lower cell, the upper cell and the upper weight.
struct Tap {
  int lo = 0, hi = 0;
  double w = 0;
};
std::vector<Tap> AxisTaps(int fit, int full, double stride, int cells) {
  std::vector<Tap> taps(fit);
  for (int x = 0; x < fit; ++x) {
    const double u = (x + 0.5) * full / fit - 0.5;
    double c = (u + 0.5) / stride - 0.5;
    c = std::clamp(c, 0.0, static_cast<double>(cells - 1));
    Tap& t = taps[x];
    t.lo = std::min(static_cast<int>(std::floor(c)), cells - 1);
    t.hi = std::min(t.lo + 1, cells - 1);
    t.w = c - t.lo;
  }
  return taps;
}

// Fit-resolution pixel of the centre of cell `j` along one axis, or -1 outside.
int CellCentrePixel(int j, double stride, int full, int fit) {
  const double u = (j + 0.5) * stride - 0.5;                      // full-image pixel
  const double x = std::round((u + 0.5) * fit / full - 0.5);      // fit pixel (Intrinsics::Resized)
  return x >= 0 && x < fit ? static_cast<int>(x) : -1;
}

}  // namespace

FeatureGridSpec ReadFeatureGridSpec(const SequenceInputs& in) {
  if (!in.priors.is_object() || !in.priors.contains("features"))
    throw ValueError(in.prior_dir.empty() ? in.name : in.prior_dir.string(),
                     fmt::format("sequence {} has no imported feature maps (no \"features\" prior)", in.name),
                     "import them with `paw4d-import prior features`, or use the built-in descriptor");
  if (in.prior_dir.empty())
    throw ValueError(in.name, "the \"features\" prior has no priors directory", "pass --priors DIR");
  const Json& e = in.priors["features"];
  const std::string ctx = (in.prior_dir.parent_path() / "manifest.json").string() + " (sequences." + in.name +
                          ".priors.features)";
  FeatureGridSpec s;
  if (!e.is_object()) throw FormatError(ctx, "the \"features\" entry is not an object", kReimportHint);
  s.directory = ResolveInside(in.prior_dir, e.value("directory", std::string("features")));
  s.source = e.value("source", std::string("imported"));
  s.channels = JsonGet<int>(e, "channels", ctx);
  s.grid_width = JsonGet<int>(e, "grid_width", ctx);
  s.grid_height = JsonGet<int>(e, "grid_height", ctx);
  s.stride_x = JsonGet<double>(e, "stride_x", ctx);
  s.stride_y = JsonGet<double>(e, "stride_y", ctx);
  if (s.channels < 1 || s.grid_width < 1 || s.grid_height < 1)
    throw FormatError(ctx, fmt::format("channels {}, grid {}x{}: all must be >= 1", s.channels, s.grid_width, s.grid_height),
                      kReimportHint);
  if (!(s.stride_x > 0) || !(s.stride_y > 0) || !std::isfinite(s.stride_x) || !std::isfinite(s.stride_y))
    throw FormatError(ctx, fmt::format("stride {} x {} must be positive and finite", s.stride_x, s.stride_y), kReimportHint);
  return s;
}

FeatureGrid ReadFeatureGrid(const fs::path& file, const FeatureGridSpec& spec) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec))
    throw FormatError(file.string(), "missing feature map: every frame of the sequence needs one", kReimportHint);
  NpyArray a = ReadNpy(file);
  if (a.ndim() != 3)
    throw FormatError(file.string(), fmt::format("feature map has {} dimensions, expected 3 (grid_height, grid_width, channels)",
                                                 a.ndim()),
                      kReimportHint);
  if (a.shape[2] != spec.channels)
    throw FormatError(file.string(),
                      fmt::format("feature map has {} channels, the manifest (and every other frame) {}", a.shape[2], spec.channels),
                      kReimportHint);
  if (a.shape[0] != spec.grid_height || a.shape[1] != spec.grid_width)
    throw FormatError(file.string(),
                      fmt::format("feature map grid is {}x{} (h x w), the manifest says {}x{}", a.shape[0], a.shape[1],
                                  spec.grid_height, spec.grid_width),
                      kReimportHint);
  FeatureGrid g;
  g.grid_width = spec.grid_width;
  g.grid_height = spec.grid_height;
  g.channels = spec.channels;
  const size_t n = static_cast<size_t>(a.size());
  g.data.resize(n);
  if (a.dtype == DType::kFloat32) {
    static_assert(std::endian::native == std::endian::little, "npy data is little-endian");
    std::memcpy(g.data.data(), a.bytes.data(), n * sizeof(float));
  } else if (a.dtype == DType::kFloat16 || a.dtype == DType::kFloat64) {
    std::vector<double> v = a.ToDoubles();
    for (size_t i = 0; i < n; ++i) g.data[i] = static_cast<float>(v[i]);
  } else {
    throw FormatError(file.string(), fmt::format("feature map has dtype {}, expected float32", DTypeDescr(a.dtype)),
                      kReimportHint);
  }
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(g.data[i])) {
      const size_t cell = i / g.channels;
      throw FormatError(file.string(),
                        fmt::format("feature map has a non-finite value at cell (row {}, column {}), channel {}",
                                    cell / g.grid_width, cell % g.grid_width, i % g.channels),
                        kReimportHint);
    }
  return g;
}

std::vector<uint8_t> ForegroundCells(const FeatureGridGeometry& g, const std::vector<uint8_t>& mask_binary) {
  if (mask_binary.size() != static_cast<size_t>(g.fit_width) * g.fit_height)
    throw ValueError("", fmt::format("mask has {} pixels, the fitting resolution {}x{}", mask_binary.size(), g.fit_width,
                                     g.fit_height));
  std::vector<uint8_t> fg(static_cast<size_t>(g.grid_width) * g.grid_height, 0);
  for (int i = 0; i < g.grid_height; ++i) {
    const int y = CellCentrePixel(i, g.stride_y, g.image_height, g.fit_height);
    if (y < 0) continue;
    for (int j = 0; j < g.grid_width; ++j) {
      const int x = CellCentrePixel(j, g.stride_x, g.image_width, g.fit_width);
      if (x >= 0 && mask_binary[static_cast<size_t>(y) * g.fit_width + x]) fg[static_cast<size_t>(i) * g.grid_width + j] = 1;
    }
  }
  return fg;
}

FeaturePca FitFeaturePca(const FeatureGrid& grid, const std::vector<uint8_t>& use_cell, int k, int max_cells) {
  const int n_cells = grid.grid_width * grid.grid_height;
  const int C = grid.channels;
  if (k < 1 || k > C) throw ValueError("", fmt::format("PCA to {} components of {} channels", k, C));
  if (!use_cell.empty() && static_cast<int>(use_cell.size()) != n_cells)
    throw ValueError("", fmt::format("cell selection has {} entries for {} cells", use_cell.size(), n_cells));
  std::vector<int> rows;
  for (int c = 0; c < n_cells; ++c)
    if (use_cell.empty() || use_cell[c]) rows.push_back(c);
  if (rows.empty()) throw ValueError("", "no feature cell selected for the PCA");
  if (max_cells > 0 && static_cast<int>(rows.size()) > max_cells) {
    std::vector<int> sub(max_cells);
    for (int s = 0; s < max_cells; ++s) sub[s] = rows[static_cast<size_t>(s) * rows.size() / max_cells];
    rows.swap(sub);
  }
  const int n = static_cast<int>(rows.size());
  RowMatXd X(n, C);
  for (int r = 0; r < n; ++r) {
    const float* f = grid.data.data() + static_cast<size_t>(rows[r]) * C;
    for (int c = 0; c < C; ++c) X(r, c) = f[c];
  }
  FeaturePca pca;
  pca.cells = n;
  pca.mean = X.colwise().mean().transpose();
  X.rowwise() -= pca.mean.transpose();
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(C, C);
  cov.selfadjointView<Eigen::Lower>().rankUpdate(X.transpose(), 1.0 / std::max(n - 1, 1));
  cov = cov.selfadjointView<Eigen::Lower>();
  pca.total_variance = cov.trace();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
  if (eig.info() != Eigen::Success) throw ValueError("", "the PCA of the feature maps did not converge");
  pca.basis.resize(C, k);
  pca.variance.resize(k);
  for (int c = 0; c < k; ++c) {  // eigenvalues ascending: take the last k, largest first
    Eigen::VectorXd v = eig.eigenvectors().col(C - 1 - c);
    Eigen::Index arg = 0;
    v.cwiseAbs().maxCoeff(&arg);
    if (v(arg) < 0) v = -v;
    pca.basis.col(c) = v;
    pca.variance(c) = std::max(0.0, eig.eigenvalues()(C - 1 - c));
  }
  return pca;
}

std::vector<double> ProjectCells(const FeatureGrid& grid, const FeaturePca& pca) {
  const int n = grid.grid_width * grid.grid_height, C = grid.channels, k = static_cast<int>(pca.basis.cols());
  if (pca.basis.rows() != C || pca.mean.size() != C)
    throw ValueError("", fmt::format("PCA of {} channels applied to a feature map of {}", pca.basis.rows(), C));
  std::vector<double> out(static_cast<size_t>(n) * k);
  constexpr int kChunk = 4096;  // rows converted to double at a time (bounded memory)
  Eigen::Map<const RowMatXf> X(grid.data.data(), n, C);
  Eigen::Map<RowMatXd> Y(out.data(), n, k);
  for (int r0 = 0; r0 < n; r0 += kChunk) {
    const int m = std::min(kChunk, n - r0);
    RowMatXd block = X.middleRows(r0, m).cast<double>();
    block.rowwise() -= pca.mean.transpose();
    Y.middleRows(r0, m).noalias() = block * pca.basis;
  }
  return out;
}

DescriptorImage UpsampleCells(const std::vector<double>& cells, int k, const FeatureGridGeometry& g, bool normalise) {
  if (k < 1 || cells.size() != static_cast<size_t>(g.grid_width) * g.grid_height * k)
    throw ValueError("", fmt::format("{} cell values for a {}x{} grid of {} channels", cells.size(), g.grid_width,
                                     g.grid_height, k));
  if (g.fit_width < 1 || g.fit_height < 1 || g.image_width < 1 || g.image_height < 1)
    throw ValueError("", fmt::format("image {}x{}, fitting resolution {}x{}: must be positive", g.image_width, g.image_height,
                                     g.fit_width, g.fit_height));
  const std::vector<Tap> tx = AxisTaps(g.fit_width, g.image_width, g.stride_x, g.grid_width);
  const std::vector<Tap> ty = AxisTaps(g.fit_height, g.image_height, g.stride_y, g.grid_height);
  DescriptorImage d;
  d.width = g.fit_width;
  d.height = g.fit_height;
  d.channels = k;
  d.data.resize(static_cast<size_t>(d.width) * d.height * k);
  auto cell = [&](int i, int j) { return cells.data() + (static_cast<size_t>(i) * g.grid_width + j) * k; };
  std::vector<double> v(k);
  for (int y = 0; y < d.height; ++y) {
    const Tap& a = ty[y];
    for (int x = 0; x < d.width; ++x) {
      const Tap& b = tx[x];
      const double* c00 = cell(a.lo, b.lo);
      const double* c01 = cell(a.lo, b.hi);
      const double* c10 = cell(a.hi, b.lo);
      const double* c11 = cell(a.hi, b.hi);
      const double w00 = (1 - a.w) * (1 - b.w), w01 = (1 - a.w) * b.w, w10 = a.w * (1 - b.w), w11 = a.w * b.w;
      double sq = 0;
      for (int c = 0; c < k; ++c) {
        v[c] = w00 * c00[c] + w01 * c01[c] + w10 * c10[c] + w11 * c11[c];
        sq += v[c] * v[c];
      }
      const double scale = normalise && sq > 0 ? 1.0 / std::sqrt(sq) : 1.0;
      float* out = d.data.data() + (static_cast<size_t>(y) * d.width + x) * k;
      for (int c = 0; c < k; ++c) out[c] = static_cast<float>(v[c] * scale);
    }
  }
  return d;
}

std::vector<DescriptorImage> LoadImportedDescriptors(const SequenceInputs& in, int reference_frame,
                                                     const ImportedFeatureOptions& o, Json* report) {
  o.Check();
  const FeatureGridSpec spec = ReadFeatureGridSpec(in);
  const int t_count = static_cast<int>(in.frames.size());
  if (t_count < 1) throw ValueError(in.name, "no frames to load feature maps for");
  if (reference_frame < 0 || reference_frame >= t_count)
    throw ValueError(in.name, fmt::format("reference frame {} is outside 0..{}", reference_frame, t_count - 1));
  if (in.width < 1 || in.height < 1)
    throw ValueError(in.name, fmt::format("full image size {}x{} must be positive", in.width, in.height));
  if (o.max_channels < 1) throw ValueError(in.name, fmt::format("max_channels {} must be >= 1", o.max_channels));
  const int k = std::min(o.max_channels, spec.channels);
  auto geometry = [&](int t) {
    const Intrinsics& K = in.frames[t].camera.intrinsics;
    if (K.width < 1 || K.height < 1)
      throw ValueError(in.name, fmt::format("frame {}: fitting resolution {}x{} must be positive", t, K.width, K.height));
    return FeatureGridGeometry{spec.grid_width, spec.grid_height, spec.stride_x, spec.stride_y,
                               in.width,        in.height,        K.width,       K.height};
  };
  auto file_of = [&](int t) { return spec.directory / FrameFileName(t, ".npy"); };

  // PCA on the reference frame's foreground cells.
  const FeatureGrid ref = ReadFeatureGrid(file_of(reference_frame), spec);
  const FeatureGridGeometry ref_geo = geometry(reference_frame);
  const std::vector<uint8_t>& mask = in.frames[reference_frame].mask_binary;
  std::vector<uint8_t> fg;
  int fg_count = 0;
  if (!mask.empty()) {
    if (mask.size() != static_cast<size_t>(ref_geo.fit_width) * ref_geo.fit_height)
      throw ValueError(in.name, fmt::format("frame {}: mask has {} pixels, the fitting resolution is {}x{}", reference_frame,
                                            mask.size(), ref_geo.fit_width, ref_geo.fit_height));
    fg = ForegroundCells(ref_geo, mask);
    fg_count = static_cast<int>(std::count(fg.begin(), fg.end(), 1));
  }
  const bool use_fg = fg_count >= 2 * k;
  const FeaturePca pca = FitFeaturePca(ref, use_fg ? fg : std::vector<uint8_t>{}, k, o.max_pca_cells);

  std::vector<DescriptorImage> out(t_count);
  out[reference_frame] = UpsampleCells(ProjectCells(ref, pca), k, ref_geo, o.normalise);
  // Frames in parallel, bounded so that the raw maps in flight stay under ~2 GB.
  const double frame_bytes = 4.0 * spec.grid_width * spec.grid_height * spec.channels;
  const int threads = std::clamp(static_cast<int>(2e9 / std::max(frame_bytes, 1.0)), 1,
                                 std::max(1, static_cast<int>(std::thread::hardware_concurrency())));
  tbb::task_arena arena(threads);
  arena.execute([&] {
    tbb::parallel_for(0, t_count, [&](int t) {
      if (t == reference_frame) return;
      const FeatureGrid grid = ReadFeatureGrid(file_of(t), spec);
      out[t] = UpsampleCells(ProjectCells(grid, pca), k, geometry(t), o.normalise);
    });
  });
  if (report) {
    const double explained = pca.total_variance > 0 ? pca.variance.sum() / pca.total_variance : 1.0;
    *report = {{"source", spec.source},
               {"directory", spec.directory.string()},
               {"channels_in", spec.channels},
               {"channels", k},
               {"grid_width", spec.grid_width},
               {"grid_height", spec.grid_height},
               {"stride_x", spec.stride_x},
               {"stride_y", spec.stride_y},
               {"reference_frame", reference_frame},
               {"pca_cells", pca.cells},
               {"pca_on_foreground", use_fg},
               {"foreground_cells", fg_count},
               {"explained_variance", explained},
               {"normalised", o.normalise}};
  }
  return out;
}

void ImportedFeatureOptions::Check() const {
  RequireAtLeast("ImportedFeatureOptions.max_channels", max_channels, 1);
  // The PCA of k components needs at least k cells.
  RequireAtLeast("ImportedFeatureOptions.max_pca_cells", max_pca_cells, max_channels);
}

}  // namespace paw4d::recon
