// Imported feature maps as RSC descriptors: PCA projection and upsampling against an
// independent (SVD) computation at the cell centres, bilinear values between them, recovery of a
// whole-cell shift with FindMatches, and clear errors on bad input.
#include "reconstruct/imported_features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/SVD>

#include "core/errors.h"
#include "core/npy.h"
#include "tests/test_util.h"

namespace paw4d::recon {
namespace {

// Full image 160×120, grid 16×12 of 10-pixel cells, fitting resolution 80×60: the centre of cell
// (i, j), full-image pixel (10j + 4.5, 10i + 4.5), is fit pixel (5j + 2, 5i + 2) exactly.
constexpr int kW = 160, kH = 120, kGw = 16, kGh = 12, kFitW = 80, kFitH = 60;
constexpr int kC = 64, kK = 8;
constexpr double kStride = 10;

// A smooth 8-D field of the (continuous) cell position embedded linearly in 64 channels: the
// centred data have rank 8, so PCA to 8 components is lossless.
struct Field {
  Eigen::MatrixXd embed = Eigen::MatrixXd(kC, kK);
  Eigen::VectorXd offset = Eigen::VectorXd(kC);
  double a[kK], b[kK], phase[kK];
  explicit Field(int seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0, 1);
    std::uniform_real_distribution<double> f(0.8, 1.5), p(0, 6.283);
    for (int r = 0; r < kC; ++r) {
      offset(r) = n(rng);
      for (int c = 0; c < kK; ++c) embed(r, c) = n(rng);
    }
    for (int m = 0; m < kK; ++m) {
      const double angle = m * 3.14159265 / kK;
      const double freq = f(rng);
      a[m] = freq * std::sin(angle), b[m] = freq * std::cos(angle), phase[m] = p(rng);
    }
  }
  Eigen::VectorXd At(double i, double j) const {
    Eigen::VectorXd g(kK);
    for (int m = 0; m < kK; ++m) g(m) = std::cos(a[m] * i + b[m] * j + phase[m]);
    return embed * g + offset;
  }
  // Grid of a frame whose content is moved by (di, dj) cells: cell (i, j) shows g(i − di, j − dj).
  std::vector<double> Grid(int di, int dj) const {
    std::vector<double> v;
    for (int i = 0; i < kGh; ++i)
      for (int j = 0; j < kGw; ++j) {
        Eigen::VectorXd x = At(i - di, j - dj);
        v.insert(v.end(), x.data(), x.data() + kC);
      }
    return v;
  }
};

// Foreground: an ellipse at the fitting resolution.
std::vector<uint8_t> EllipseMask() {
  std::vector<uint8_t> m(kFitW * kFitH, 0);
  for (int y = 0; y < kFitH; ++y)
    for (int x = 0; x < kFitW; ++x) {
      const double dx = (x - 40.0) / 28, dy = (y - 30.0) / 20;
      m[y * kFitW + x] = dx * dx + dy * dy <= 1 ? 1 : 0;
    }
  return m;
}

struct Sequence {
  paw4d::testing::TempDir tmp;
  SequenceInputs in;
  fs::path features;
  Sequence(const Field& field, const std::vector<std::pair<int, int>>& shifts) {
    in.name = "synthetic_walk_follow";
    in.width = kW, in.height = kH;
    in.prior_dir = tmp / in.name;
    features = in.prior_dir / "features";
    fs::create_directories(features);
    in.priors = Json::parse(R"({"features": {"source": "synthetic", "directory": "features", "layout": "HWC",
        "channels": 64, "grid_width": 16, "grid_height": 12, "stride_x": 10.0, "stride_y": 10.0}})");
    const Intrinsics full = Intrinsics::FromFocal(150, kW, kH);
    for (size_t t = 0; t < shifts.size(); ++t) {
      FrameObservation obs;
      obs.camera.intrinsics = full.Resized(kFitW, kFitH);
      obs.mask_binary = EllipseMask();
      in.frames.push_back(obs);
      WriteNpy(features / FrameFileName(static_cast<int>(t), ".npy"),
               NpyArray::FromDoubles(field.Grid(shifts[t].first, shifts[t].second), {kGh, kGw, kC}, DType::kFloat32));
    }
  }
};

// The grid as stored (float32), as a cells × C matrix.
Eigen::MatrixXd StoredCells(const fs::path& file) {
  std::vector<double> v = ReadNpy(file).ToDoubles();
  Eigen::MatrixXd X(kGh * kGw, kC);
  for (int r = 0; r < X.rows(); ++r)
    for (int c = 0; c < kC; ++c) X(r, c) = v[static_cast<size_t>(r) * kC + c];
  return X;
}

TEST(ImportedFeatures, CellCentresEqualPcaProjectionBySvd) {
  const Field field(3);
  Sequence s(field, {{0, 0}});
  ImportedFeatureOptions o;
  o.max_channels = kK;
  o.normalise = false;
  Json report;
  std::vector<DescriptorImage> d = LoadImportedDescriptors(s.in, 0, o, &report);
  ASSERT_EQ(d.size(), 1u);
  ASSERT_EQ(d[0].width, kFitW);
  ASSERT_EQ(d[0].height, kFitH);
  ASSERT_EQ(d[0].channels, kK);

  // Independent PCA: foreground cells from the analytic cell-centre pixels, SVD of the centred data.
  const std::vector<uint8_t> mask = EllipseMask();
  const Eigen::MatrixXd X = StoredCells(s.features / "000000.npy");
  std::vector<int> fg;
  for (int i = 0; i < kGh; ++i)
    for (int j = 0; j < kGw; ++j)
      if (mask[(5 * i + 2) * kFitW + 5 * j + 2]) fg.push_back(i * kGw + j);
  ASSERT_GE(static_cast<int>(fg.size()), 2 * kK);
  EXPECT_EQ(report["foreground_cells"].get<int>(), static_cast<int>(fg.size()));
  EXPECT_TRUE(report["pca_on_foreground"].get<bool>());
  EXPECT_EQ(report["pca_cells"].get<int>(), static_cast<int>(fg.size()));
  Eigen::MatrixXd F(fg.size(), kC);
  for (size_t r = 0; r < fg.size(); ++r) F.row(r) = X.row(fg[r]);
  const Eigen::RowVectorXd mean = F.colwise().mean();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(F.rowwise() - mean, Eigen::ComputeThinV);
  Eigen::MatrixXd V = svd.matrixV().leftCols(kK);
  for (int c = 0; c < kK; ++c) {
    Eigen::Index arg;
    V.col(c).cwiseAbs().maxCoeff(&arg);
    if (V(arg, c) < 0) V.col(c) *= -1;
  }
  const Eigen::MatrixXd Y = (X.rowwise() - mean) * V;  // cells × k
  // Rank 8: the 8 components reconstruct the centred data.
  EXPECT_LT(((X.rowwise() - mean) - Y * V.transpose()).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_GT(report["explained_variance"].get<double>(), 1 - 1e-9);

  double max_err = 0, max_abs = 0;
  for (int i = 0; i < kGh; ++i)
    for (int j = 0; j < kGw; ++j) {
      const float* p = d[0].At(5 * j + 2, 5 * i + 2);
      for (int c = 0; c < kK; ++c) {
        max_err = std::max(max_err, std::abs(p[c] - Y(i * kGw + j, c)));
        max_abs = std::max(max_abs, std::abs(Y(i * kGw + j, c)));
      }
    }
  EXPECT_LT(max_err, 1e-5) << "largest coefficient " << max_abs;
  EXPECT_GT(max_abs, 1.0);

  // Between centres: fit pixel (5j + 2 + dx, 5i + 2 + dy) is cell (i + dy/5, j + dx/5); at the
  // borders the cell coordinate is clamped (pixel 0 is cell −0.4 → 0).
  auto bilinear = [&](double ci, double cj, int c) {
    ci = std::clamp(ci, 0.0, kGh - 1.0), cj = std::clamp(cj, 0.0, kGw - 1.0);
    const int i0 = std::min(static_cast<int>(ci), kGh - 2), j0 = std::min(static_cast<int>(cj), kGw - 2);
    const double wy = ci - i0, wx = cj - j0;
    auto y = [&](int i, int j) { return Y(i * kGw + j, c); };
    return (1 - wy) * ((1 - wx) * y(i0, j0) + wx * y(i0, j0 + 1)) + wy * ((1 - wx) * y(i0 + 1, j0) + wx * y(i0 + 1, j0 + 1));
  };
  double max_between = 0;
  for (int y = 0; y < kFitH; ++y)
    for (int x = 0; x < kFitW; ++x)
      for (int c = 0; c < kK; ++c)
        max_between = std::max(max_between, std::abs(d[0].At(x, y)[c] - bilinear((y - 2) / 5.0, (x - 2) / 5.0, c)));
  EXPECT_LT(max_between, 1e-5);
  for (int c = 0; c < kK; ++c) EXPECT_NEAR(d[0].At(0, 0)[c], Y(0, c), 1e-5);

  // Normalised: the same directions, unit length.
  std::vector<DescriptorImage> n = LoadImportedDescriptors(s.in, 0, kK);
  ASSERT_EQ(n[0].channels, kK);
  double max_norm_err = 0;
  for (int y = 0; y < kFitH; ++y)
    for (int x = 0; x < kFitW; ++x) {
      const Eigen::Map<const Eigen::VectorXf> raw(d[0].At(x, y), kK), unit(n[0].At(x, y), kK);
      max_norm_err = std::max(max_norm_err, static_cast<double>((raw.normalized() - unit).cwiseAbs().maxCoeff()));
    }
  EXPECT_LT(max_norm_err, 1e-6);
  std::printf("cell centres: max |error| %.2e (coefficients up to %.2f); all pixels vs bilinear: %.2e; normalised: %.2e\n",
              max_err, max_abs, max_between, max_norm_err);
}

TEST(ImportedFeatures, FallsBackToAllCellsForASmallMask) {
  const Field field(4);
  Sequence s(field, {{0, 0}});
  std::fill(s.in.frames[0].mask_binary.begin(), s.in.frames[0].mask_binary.end(), 0);
  s.in.frames[0].mask_binary[(5 * 3 + 2) * kFitW + 5 * 4 + 2] = 1;  // one cell centre only
  Json report;
  ImportedFeatureOptions o;
  o.max_channels = 4;
  LoadImportedDescriptors(s.in, 0, o, &report);
  EXPECT_EQ(report["foreground_cells"].get<int>(), 1);
  EXPECT_FALSE(report["pca_on_foreground"].get<bool>());
  EXPECT_EQ(report["pca_cells"].get<int>(), kGw * kGh);
  EXPECT_EQ(report["channels"].get<int>(), 4);
  EXPECT_EQ(report["channels_in"].get<int>(), kC);
}

TEST(ImportedFeatures, Float64AndFloat32MapsGiveTheSameDescriptor) {
  const Field field(5);
  Sequence s(field, {{0, 0}, {0, 0}});
  // Frame 1: the float32 values of frame 0 stored as float64.
  WriteNpy(s.features / "000001.npy", NpyArray::FromDoubles(ReadNpy(s.features / "000000.npy").ToDoubles(), {kGh, kGw, kC},
                                                            DType::kFloat64));
  std::vector<DescriptorImage> d = LoadImportedDescriptors(s.in, 0, kK);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].data, d[1].data);
  double norm = 0;
  for (int c = 0; c < kK; ++c) norm += d[0].At(40, 30)[c] * d[0].At(40, 30)[c];
  EXPECT_NEAR(norm, 1.0, 1e-6);
}

TEST(ImportedFeatures, WholeCellShiftIsRecoveredByFindMatches) {
  const Field field(7);
  const int di = -1, dj = 1;  // frame 1 shows frame 0's content one cell up and one cell right
  Sequence s(field, {{0, 0}, {di, dj}});
  std::vector<DescriptorImage> d = LoadImportedDescriptors(s.in, 0, kK);
  ASSERT_EQ(d.size(), 2u);
  // "Vertices" at interior pixels of frame 0 (cell centres and between them), their descriptors
  // baked from frame 0, searched in frame 1 around the same pixel.
  std::vector<Vec2d> px;
  for (int y = 15; y <= 45; y += 3)
    for (int x = 15; x <= 65; x += 4) px.emplace_back(x, y);
  MatXd uv(px.size(), 2), features(px.size(), kK);
  for (size_t r = 0; r < px.size(); ++r) {
    uv.row(r) = px[r].transpose();
    const float* f = d[0].At(static_cast<int>(px[r].x()), static_cast<int>(px[r].y()));
    for (int c = 0; c < kK; ++c) features(r, c) = f[c];
  }
  const cv::Mat mask(kFitH, kFitW, CV_8U, cv::Scalar(255));
  const std::vector<bool> visible(px.size(), true);
  const Vec2d shift(5.0 * dj, 5.0 * di);  // fit pixels
  // Brute force: the most similar pixel of frame 1 within ±10 px is exactly p + shift (a whole-cell
  // shift moves the bilinear weights with it, so the descriptor is reproduced there).
  int exact = 0;
  for (size_t r = 0; r < px.size(); ++r) {
    double best = -2;
    Vec2d arg(0, 0);
    for (int y = static_cast<int>(px[r].y()) - 10; y <= px[r].y() + 10; ++y)
      for (int x = static_cast<int>(px[r].x()) - 10; x <= px[r].x() + 10; ++x) {
        double sim = 0;
        for (int c = 0; c < kK; ++c) sim += features(r, c) * d[1].At(x, y)[c];
        if (sim > best) best = sim, arg = Vec2d(x, y);
      }
    exact += (arg - (px[r] + shift)).norm() == 0 && best > 1 - 1e-6;
  }
  EXPECT_EQ(exact, static_cast<int>(px.size()));
  // FindMatches' soft target (window large enough to hold the match's neighbourhood). At the
  // default τ the smooth field's targets are spread over several pixels, so the localisation
  // test (max_spread) is switched off to measure the target itself; a sharp τ passes it.
  for (double tau : {0.02, 0.005, 0.0001}) {  // 0.005: ReferenceStageOptions::imported_tau
    RscOptions ro;
    ro.radius = 10;
    ro.tau = tau;
    if (tau > 0.01) ro.max_spread = 0;
    std::vector<RscMatch> m = FindMatches(d[1], mask, uv, features, visible, ro);
    // All found; at the imported default τ = 0.005 the localisation test drops 1 of 143 here.
    if (tau == 0.005)
      ASSERT_GE(m.size(), 0.95 * px.size());
    else
      ASSERT_EQ(m.size(), px.size()) << "tau " << tau;
    double max_err = 0, mean_err = 0, min_sim = 1;
    for (const RscMatch& r : m) {
      const double e = (r.target - (px[r.vertex] + shift)).norm();
      max_err = std::max(max_err, e);
      mean_err += e / m.size();
      min_sim = std::min(min_sim, r.similarity);
    }
    EXPECT_GT(min_sim, 1 - 1e-5) << "tau " << tau;
    // The default τ averages over the near-1 similarities of the smooth field's neighbourhood
    // (measured: mean 0.31 px, max 1.6 px); a sharp τ gives the exact shift.
    EXPECT_LT(mean_err, tau < 0.001 ? 0.01 : 0.5) << "tau " << tau;
    EXPECT_LT(max_err, tau < 0.001 ? 0.05 : 2.0) << "tau " << tau;
    std::printf("tau %.4f: %zu matches, target error mean %.4f max %.4f px, min similarity %.7f\n", tau, m.size(), mean_err,
                max_err, min_sim);
  }
}

TEST(ImportedFeatures, BadInputThrowsNamingTheFile) {
  const Field field(9);
  auto expect_format_error = [](Sequence& s, const fs::path& file, const std::string& what) {
    try {
      LoadImportedDescriptors(s.in, 0, kK);
      ADD_FAILURE() << "no error for " << what;
    } catch (const FormatError& e) {
      EXPECT_EQ(fs::path(e.file()), file) << what << ": " << e.OneLine();
      EXPECT_NE(e.OneLine().find(file.filename().string()), std::string::npos) << e.OneLine();
    }
  };
  {
    Sequence s(field, {{0, 0}, {0, 0}, {0, 0}});
    fs::remove(s.features / "000002.npy");
    expect_format_error(s, s.features / "000002.npy", "missing frame");
  }
  {
    Sequence s(field, {{0, 0}, {0, 0}});
    WriteNpy(s.features / "000001.npy", NpyArray::FromDoubles(std::vector<double>(kGh * kGw * 63, 0.5), {kGh, kGw, 63},
                                                              DType::kFloat32));
    expect_format_error(s, s.features / "000001.npy", "wrong channel count");
  }
  {
    Sequence s(field, {{0, 0}, {0, 0}});
    WriteNpy(s.features / "000001.npy", NpyArray::FromDoubles(std::vector<double>(kGh * kGw * kC, 0.5), {kGh * kGw, kC},
                                                              DType::kFloat32));
    expect_format_error(s, s.features / "000001.npy", "2-D array");
  }
  {
    Sequence s(field, {{0, 0}, {0, 0}});
    WriteNpy(s.features / "000001.npy", NpyArray::FromDoubles(std::vector<double>(10 * kGw * kC, 0.5), {10, kGw, kC},
                                                              DType::kFloat32));
    expect_format_error(s, s.features / "000001.npy", "wrong grid height");
  }
  {
    Sequence s(field, {{0, 0}, {0, 0}});
    std::vector<double> v = field.Grid(0, 0);
    v[1234] = std::nan("");
    WriteNpy(s.features / "000000.npy", NpyArray::FromDoubles(v, {kGh, kGw, kC}, DType::kFloat32));
    expect_format_error(s, s.features / "000000.npy", "NaN");
  }
  {
    Sequence s(field, {{0, 0}});
    s.in.priors = Json::parse(R"({"masks": {"source": "sam2", "directory": "masks"}})");
    EXPECT_THROW(LoadImportedDescriptors(s.in, 0, kK), ValueError);
    s.in.priors = Json::object();
    EXPECT_THROW(LoadImportedDescriptors(s.in, 0, kK), ValueError);
  }
  {
    Sequence s(field, {{0, 0}});
    EXPECT_THROW(LoadImportedDescriptors(s.in, 1, kK), ValueError);  // reference frame out of range
    s.in.priors["features"].erase("stride_x");
    EXPECT_THROW(LoadImportedDescriptors(s.in, 0, kK), FormatError);
  }
}

}  // namespace
}  // namespace paw4d::recon
