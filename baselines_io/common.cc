#include "baselines_io/common.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <tuple>

#include <Eigen/SVD>
#include <fmt/format.h>

#include "core/errors.h"
#include "core/log.h"
#include "core/npy.h"
#include "core/option_checks.h"
#include "formats/dataset.h"
#include "formats/dataset_layout.h"
#include "formats/prediction.h"
#include "formats/priors.h"

namespace paw4d::io {

// ---- Frame matching ---------------------------------------------------------------------

bool NaturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit(static_cast<unsigned char>(a[i2]))) ++i2;
      while (j2 < b.size() && std::isdigit(static_cast<unsigned char>(b[j2]))) ++j2;
      std::string na = a.substr(i, i2 - i), nb = b.substr(j, j2 - j);
      // Compare by value: strip leading zeros, then by length, then lexicographically.
      auto strip = [](std::string s) {
        size_t k = s.find_first_not_of('0');
        return k == std::string::npos ? std::string("0") : s.substr(k);
      };
      std::string sa = strip(na), sb = strip(nb);
      if (sa.size() != sb.size()) return sa.size() < sb.size();
      if (sa != sb) return sa < sb;
      if (na.size() != nb.size()) return na.size() < nb.size();
      i = i2;
      j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

namespace {
std::regex CompileRegex(const std::string& pattern, const std::string& what) {
  try {
    return std::regex(pattern, std::regex::ECMAScript);
  } catch (const std::regex_error& e) {
    throw UsageError("", fmt::format("invalid {} pattern '{}': {}", what, pattern, e.what()),
                     "use an ECMAScript regex such as 'frame_(\\d+)\\.obj'");
  }
}

std::string FrameList(const std::vector<int>& frames) {
  std::string s;
  for (size_t k = 0; k < frames.size() && k < 10; ++k) s += (k ? ", " : "") + std::to_string(frames[k]);
  if (frames.size() > 10) s += fmt::format(", ... ({} in all)", frames.size());
  return s;
}
}  // namespace

std::vector<fs::path> MatchFrameFiles(const fs::path& dir, const std::string& default_regex,
                                      const FrameMatchOptions& options, const std::string& what) {
  options.Check();
  RequireDirectory(dir, what + " directory");
  std::vector<fs::path> all;
  for (const auto& entry : fs::directory_iterator(dir))
    if (entry.is_regular_file()) all.push_back(entry.path());
  const std::string hint = "pass --pattern REGEX (first capture group = frame number) or --num-frames";
  if (options.pattern.empty()) {
    std::regex re = CompileRegex(default_regex, what);
    std::vector<fs::path> files;
    for (const auto& p : all)
      if (std::regex_match(p.filename().string(), re)) files.push_back(p);
    std::sort(files.begin(), files.end(),
              [](const fs::path& a, const fs::path& b) { return NaturalLess(a.filename().string(), b.filename().string()); });
    if (files.empty())
      throw ValueError(dir.string(), fmt::format("no {} files (names matching '{}')", what, default_regex), hint);
    if (options.num_frames >= 0 && static_cast<int>(files.size()) != options.num_frames) {
      std::string problem =
          static_cast<int>(files.size()) < options.num_frames
              ? fmt::format("{} {} files for {} frames: frames {} are missing", files.size(), what, options.num_frames,
                            FrameList([&] {
                              std::vector<int> v;
                              for (int f = static_cast<int>(files.size()); f < options.num_frames; ++f) v.push_back(f);
                              return v;
                            }()))
              : fmt::format("{} {} files for {} frames: {} extra (first extra: {})", files.size(), what,
                            options.num_frames, files.size() - options.num_frames,
                            files[options.num_frames].filename().string());
      throw ValueError(dir.string(), problem, hint);
    }
    return files;
  }
  std::regex re = CompileRegex(options.pattern, what);
  if (re.mark_count() < 1)
    throw UsageError("", fmt::format("pattern '{}' has no capture group for the frame number", options.pattern),
                     "e.g. 'img_(\\d+)_0\\.obj'");
  std::map<int, fs::path> by_frame;
  std::vector<int> duplicates;
  for (const auto& p : all) {
    std::smatch m;
    std::string name = p.filename().string();
    if (!std::regex_match(name, m, re)) continue;
    std::string digits = m[1].str();
    if (digits.empty() || !std::all_of(digits.begin(), digits.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
      throw ValueError(p.string(), fmt::format("capture group 1 of '{}' is '{}', not a frame number", options.pattern, digits));
    int frame = std::stoi(digits) - options.first_frame;
    if (frame < 0)
      throw ValueError(p.string(), fmt::format("frame number {} is below --first-frame {}", frame + options.first_frame,
                                               options.first_frame));
    if (by_frame.count(frame)) duplicates.push_back(frame);
    by_frame[frame] = p;
  }
  if (!duplicates.empty())
    throw ValueError(dir.string(), fmt::format("several {} files for frames {}", what, FrameList(duplicates)),
                     "make the pattern specific (e.g. select one detection index)");
  if (by_frame.empty())
    throw ValueError(dir.string(), fmt::format("no {} files match the pattern '{}'", what, options.pattern), hint);
  int count = options.num_frames >= 0 ? options.num_frames : by_frame.rbegin()->first + 1;
  std::vector<int> missing, extra;
  for (int f = 0; f < count; ++f)
    if (!by_frame.count(f)) missing.push_back(f);
  for (const auto& [f, p] : by_frame)
    if (f >= count) extra.push_back(f);
  if (!missing.empty() && !options.allow_missing)
    throw ValueError(dir.string(), fmt::format("{} files missing for frames {} (of 0..{})", what, FrameList(missing), count - 1),
                     "every frame needs a file; check --first-frame and --num-frames");
  if (!extra.empty())
    throw ValueError(dir.string(), fmt::format("{} files for frames {} beyond the last frame {}", what, FrameList(extra), count - 1),
                     "check --num-frames / --first-frame");
  std::vector<fs::path> files;
  for (int f = 0; f < count; ++f) files.push_back(by_frame.count(f) ? by_frame[f] : fs::path());
  if (!missing.empty()) LogWarning("{}: no {} file for frames {}", dir.string(), what, FrameList(missing));
  return files;
}

fs::path SiblingWithSuffix(const fs::path& path, const std::string& from, const std::string& to) {
  std::string name = path.filename().string();
  if (name.size() < from.size() || name.compare(name.size() - from.size(), from.size(), from) != 0)
    throw ValueError(path.string(), fmt::format("file name does not end with '{}'", from));
  return path.parent_path() / (name.substr(0, name.size() - from.size()) + to);
}

// ---- Text files --------------------------------------------------------------------------

namespace {
std::vector<double> ParseLine(const std::string& line, const fs::path& path, int line_no) {
  std::vector<double> values;
  std::string token;
  auto flush = [&]() {
    if (token.empty()) return;
    char* end = nullptr;
    double v = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0')
      throw FormatError(path.string(), fmt::format("line {}: '{}' is not a number", line_no, token),
                        "expected numbers separated by spaces or commas");
    values.push_back(v);
    token.clear();
  };
  for (char c : line) {
    if (std::isspace(static_cast<unsigned char>(c)) || c == ',' || c == ';' || c == '[' || c == ']' || c == '(' || c == ')')
      flush();
    else
      token += c;
  }
  flush();
  return values;
}
}  // namespace

std::vector<std::vector<double>> ReadNumberRows(const fs::path& path, int columns) {
  RequireFile(path);
  std::istringstream in(ReadFileBytes(path));
  std::string line;
  std::vector<std::vector<double>> rows;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line[0] == '#') continue;
    auto row = ParseLine(line, path, line_no);
    if (row.empty()) continue;
    if (columns == -2) {  // any count per line
      rows.push_back(std::move(row));
      continue;
    }
    int expected = columns >= 0 ? columns : (rows.empty() ? static_cast<int>(row.size()) : static_cast<int>(rows[0].size()));
    if (static_cast<int>(row.size()) != expected)
      throw FormatError(path.string(), fmt::format("line {}: {} numbers, expected {}", line_no, row.size(), expected));
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<double> ReadNumbers(const fs::path& path) {
  std::vector<double> all;
  for (auto& row : ReadNumberRows(path, -2)) all.insert(all.end(), row.begin(), row.end());
  return all;
}

// ---- Dataset -----------------------------------------------------------------------------

SequenceInfo ReadSequenceInfo(const fs::path& dataset, const std::string& seq) {
  const formats::DatasetManifest manifest = formats::ReadDatasetManifest(dataset);
  const std::string file = (dataset / formats::layout::kManifestFile).string();
  SequenceInfo info;
  const formats::DatasetSequence* entry = manifest.Find(seq);
  if (!entry)
    throw ValueError(file, fmt::format("sequence '{}' is not in the dataset ({} sequences{})", seq, manifest.sequences.size(),
                                       manifest.sequences.empty() ? "" : ", e.g. " + manifest.sequences.front().name),
                     "pass --seq with a sequence name of the dataset");
  info.num_frames = entry->num_frames;
  fs::path cams = ResolveInside(dataset, fs::path(seq) / "cameras.json");
  if (fs::exists(cams)) {
    info.cameras = ReadCameras(cams);
    info.width = info.cameras->frames.front().intrinsics.width;
    info.height = info.cameras->frames.front().intrinsics.height;
    if (static_cast<int>(info.cameras->frames.size()) != info.num_frames)
      throw FormatError(cams.string(), fmt::format("{} cameras for {} frames", info.cameras->frames.size(), info.num_frames));
  }
  return info;
}

// ---- Crops -------------------------------------------------------------------------------

Intrinsics FullImageIntrinsicsFromCrop(double f_crop, double crop_cx, double crop_cy, double crop_size,
                                       const CropBox& box, int full_width, int full_height) {
  if (!(box.w > 0 && box.h > 0 && crop_size > 0))
    throw ValueError("", fmt::format("crop box must have a positive size, got {}x{}", box.w, box.h));
  // Continuous full-image coordinate: x_full = x0 + u_c · (w / crop_size).
  double sx = box.w / crop_size, sy = box.h / crop_size;
  Intrinsics k;
  k.fx = f_crop * sx;
  k.fy = f_crop * sy;
  k.cx = CornerToCentre(box.x0 + crop_cx * sx);
  k.cy = CornerToCentre(box.y0 + crop_cy * sy);
  k.width = full_width;
  k.height = full_height;
  return k;
}

// ---- DLT ---------------------------------------------------------------------------------

DltCamera FitProjectionDlt(const MatX3d& points, const MatX2d& pixels, const std::string& context) {
  const int n = static_cast<int>(points.rows());
  if (n < 6 || pixels.rows() != n)
    throw ValueError(context, fmt::format("need at least 6 point/pixel pairs of equal count, got {} and {}", n, pixels.rows()));
  if (!points.allFinite() || !pixels.allFinite()) throw ValueError(context, "non-finite points or pixels");
  // Hartley normalisation.
  Vec3d c3 = points.colwise().mean().transpose();
  double s3 = 0;
  for (int i = 0; i < n; ++i) s3 += (points.row(i).transpose() - c3).norm();
  s3 = s3 > 0 ? std::sqrt(3.0) * n / s3 : 1.0;
  Vec2d c2 = pixels.colwise().mean().transpose();
  double s2 = 0;
  for (int i = 0; i < n; ++i) s2 += (pixels.row(i).transpose() - c2).norm();
  s2 = s2 > 0 ? std::sqrt(2.0) * n / s2 : 1.0;
  Eigen::MatrixXd A(2 * n, 12);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector4d X;
    X << (points.row(i).transpose() - c3) * s3, 1.0;
    Vec2d x = (pixels.row(i).transpose() - c2) * s2;
    A.row(2 * i) << X.transpose(), Eigen::RowVector4d::Zero(), -x.x() * X.transpose();
    A.row(2 * i + 1) << Eigen::RowVector4d::Zero(), X.transpose(), -x.y() * X.transpose();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const auto& sv = svd.singularValues();
  if (sv(10) < 1e-9 * sv(0))
    throw ValueError(context, "points are degenerate for a projective fit (coplanar or collinear)",
                     "check that the vertex file and the NDC file describe the same mesh");
  Eigen::VectorXd p = svd.matrixV().col(11);
  Eigen::Matrix<double, 3, 4> Pn;
  Pn << p.segment<4>(0).transpose(), p.segment<4>(4).transpose(), p.segment<4>(8).transpose();
  Mat3d T2 = Mat3d::Identity();
  T2(0, 0) = T2(1, 1) = s2;
  T2(0, 2) = -s2 * c2.x();
  T2(1, 2) = -s2 * c2.y();
  Eigen::Matrix4d T3 = Eigen::Matrix4d::Identity();
  T3.topLeftCorner<3, 3>() *= s3;
  T3.topRightCorner<3, 1>() = -s3 * c3;
  Eigen::Matrix<double, 3, 4> P = T2.inverse() * Pn * T3;
  // Sign: points must be in front (positive homogeneous w for the majority).
  int positive = 0;
  for (int i = 0; i < n; ++i) positive += (P.row(2).head<3>().dot(points.row(i)) + P(2, 3)) > 0;
  if (positive * 2 < n) P = -P;
  Mat3d M = P.leftCols<3>();
  if (M.determinant() < 0) {
    // A valid camera has det M > 0 after the sign fix only if the points are in front; a negative
    // determinant means the correspondences are mirrored (a reflection), not a camera.
    throw ValueError(context, "the 3D-2D correspondences imply a mirrored camera (reflection)",
                     "check the NDC y convention and the vertex order");
  }
  // RQ decomposition M = K R via QR of the flipped transpose.
  Mat3d flip;
  flip << 0, 0, 1, 0, 1, 0, 1, 0, 0;
  Eigen::HouseholderQR<Mat3d> qr((flip * M).transpose());
  Mat3d Q = qr.householderQ();
  Mat3d R_up = qr.matrixQR().triangularView<Eigen::Upper>();
  Mat3d K = flip * R_up.transpose() * flip;
  Mat3d R = flip * Q.transpose();
  // Make the diagonal of K positive.
  Mat3d D = Mat3d::Identity();
  for (int i = 0; i < 3; ++i)
    if (K(i, i) < 0) D(i, i) = -1;
  K = K * D;
  R = D * R;
  double scale = K(2, 2);
  K /= scale;
  Vec3d t = (K * scale).inverse() * P.col(3);
  if (R.determinant() < 0) {
    R = -R;
    t = -t;
  }
  DltCamera result;
  result.K = K;
  result.camera_from_object.linear() = R;
  result.camera_from_object.translation() = t;
  double sum = 0, worst = 0;
  for (int i = 0; i < n; ++i) {
    Vec3d xc = result.camera_from_object * Vec3d(points.row(i).transpose());
    Vec3d uvw = K * xc;
    Vec2d uv(uvw.x() / uvw.z(), uvw.y() / uvw.z());
    double e = (uv - pixels.row(i).transpose()).norm();
    sum += e * e;
    worst = std::max(worst, e);
  }
  result.rms_px = std::sqrt(sum / n);
  result.max_px = worst;
  return result;
}

// ---- Provenance --------------------------------------------------------------------------

Json SourceFilesJson(const std::vector<fs::path>& files) {
  Json list = Json::array();
  for (const auto& f : files) list.push_back({{"path", f.string()}, {"sha256", Sha256File(f)}});
  return list;
}

// ---- Prediction writer ------------------------------------------------------------------

void RequireOutputDiffersFromInput(const fs::path& input, const fs::path& out) {
  std::error_code ec;
  if (fs::exists(out, ec) && fs::exists(input, ec) && fs::equivalent(fs::absolute(out), fs::absolute(input), ec))
    throw UsageError("", fmt::format("--out {} is the --input folder", out.string()),
                     "write the import into another folder");
}

void CheckSequenceName(const std::string& name) {
  if (name.empty() || name == "." || name == ".." || name.find('/') != std::string::npos ||
      name.find('\\') != std::string::npos)
    throw UsageError("", fmt::format("'{}' is not a sequence name", name), "pass --seq NAME, e.g. foxAB1_walk_follow");
}

void CheckSourceOptions(const fs::path& input, const fs::path& out, const std::string& seq, int width, int height,
                        const FrameMatchOptions& frames) {
  if (input.empty()) throw UsageError("--input", "is required", "give the source file or folder");
  if (out.empty()) throw UsageError("--out", "is required", "give the output directory");
  if (!seq.empty()) CheckSequenceName(seq);
  if (width < 0 || height < 0) throw UsageError("--width/--height", "must be >= 0", "");
  if ((width > 0) != (height > 0)) throw UsageError("--width/--height", "give both --width and --height, or neither", "");
  RethrowAsUsage([&] { frames.Check(); });
}

PredictionWriter::PredictionWriter(fs::path out_dir, PredictionInfo info) : out_dir_(std::move(out_dir)), info_(std::move(info)) {
  if (info_.mesh_frame != "camera" && info_.mesh_frame != "world")
    throw InternalError("", "mesh_frame must be camera or world");
}

void PredictionWriter::WriteSequence(const std::string& seq, const std::vector<Mesh>& meshes,
                                     const CameraSequence* cameras, const std::vector<MatX3d>& joints) {
  CheckSequenceName(seq);
  if (meshes.empty()) throw ValueError(seq, "no meshes to write");
  if (cameras && cameras->frames.size() != meshes.size())
    throw InternalError("", fmt::format("{} cameras for {} meshes", cameras->frames.size(), meshes.size()));
  fs::path manifest_path = out_dir_ / "manifest.json";
  Json manifest;
  if (fs::exists(manifest_path)) {
    manifest = formats::ReadPredictionManifest(out_dir_).json;
    auto same = [&](const char* key, const Json& value) {
      if (manifest.contains(key) && manifest[key] != value)
        throw ValueError(manifest_path.string(),
                         fmt::format("existing prediction has {} = {}, this import has {}", key, manifest[key].dump(), value.dump()),
                         "import each method (and each variant) into its own --out directory");
    };
    same("method", info_.method);
    same("mesh_frame", info_.mesh_frame);
    same("appearance", info_.appearance);
    same("uses_gt_cameras", info_.uses_gt_cameras);
  }
  fs::path seq_dir = out_dir_ / seq;
  fs::path mesh_dir = seq_dir / "mesh";
  if (fs::exists(mesh_dir)) fs::remove_all(mesh_dir);  // stale frames of an earlier import
  for (size_t f = 0; f < meshes.size(); ++f) {
    CheckMesh(meshes[f], fmt::format("{} frame {}", seq, f));
    WritePly(mesh_dir / FrameFileName(static_cast<int>(f), ".ply"), meshes[f]);
  }
  if (cameras) WriteCameras(seq_dir / "cameras.json", *cameras);
  else if (fs::exists(seq_dir / "cameras.json")) fs::remove(seq_dir / "cameras.json");
  if (!joints.empty()) {
    if (joints.size() != meshes.size()) throw InternalError("", "joints and meshes differ in frame count");
    const int J = static_cast<int>(joints[0].rows());
    std::vector<double> values;
    values.reserve(joints.size() * J * 3);
    for (const auto& j : joints) {
      if (j.rows() != J) throw InternalError("", "joint count varies between frames");
      for (int r = 0; r < J; ++r)
        for (int c = 0; c < 3; ++c) values.push_back(j(r, c));
    }
    WriteNpy(seq_dir / "joints.npy",
             NpyArray::FromDoubles(values, {static_cast<int64_t>(joints.size()), J, 3}, DType::kFloat32));
  }
  // Manifest (merge).
  formats::PredictionManifestFields m;
  m.method = info_.method;
  m.method_version = info_.method_version;
  m.mesh_frame = info_.mesh_frame;
  m.uses_gt_cameras = info_.uses_gt_cameras;
  m.uses_gt_masks = info_.uses_gt_masks;
  m.uses_gt_depth = info_.uses_gt_depth;
  m.appearance = info_.appearance;
  m.scale_free = info_.scale_free;
  m.places_in_world = info_.places_in_world;
  if (!info_.dataset.empty()) formats::RecordDataset(info_.dataset, &m);
  m.vertex_correspondence = "none";
  m.joint_layout = info_.joint_layout;
  if (manifest.contains("joint_layout") && info_.joint_layout.empty())
    m.joint_layout = manifest["joint_layout"].get<std::string>();
  std::set<std::string> seqs;
  if (manifest.contains("sequences") && manifest["sequences"].is_array())
    for (const auto& s : manifest["sequences"]) seqs.insert(s.get<std::string>());
  seqs.insert(seq);
  m.sequences.assign(seqs.begin(), seqs.end());
  m.extra = info_.carried;
  formats::WritePredictionManifest(out_dir_, "paw4d-import", info_.options, m);
  LogInfo("wrote {} frames of {}", meshes.size(), seq);
}

// ---- Priors manifest ---------------------------------------------------------------------

namespace {

// A priors import must agree with the sizes the sequence's other kinds already state.
void CheckPriorSizes(const fs::path& priors_dir, const formats::PriorsSequence& s, int num_frames, int image_width,
                     int image_height, const std::string& kind) {
  for (const auto& [key, stated, value] : {std::tuple{"num_frames", s.num_frames, num_frames},
                                           std::tuple{"image_width", s.image_width, image_width},
                                           std::tuple{"image_height", s.image_height, image_height}})
    if (value > 0 && stated > 0 && stated != value)
      throw ValueError((priors_dir / formats::layout::kManifestFile).string(),
                       fmt::format("sequence '{}' has {} = {} in the priors, but this {} import has {}", s.name, key,
                                   stated, kind, value),
                       "priors of one sequence must share frame count and image size; pass --width/--height or "
                       "--dataset, or use a new --out");
}

}  // namespace

void CheckPriorsCompatible(const fs::path& priors_dir, const std::string& seq, int num_frames, int image_width,
                           int image_height, const std::string& kind) {
  CheckSequenceName(seq);
  if (!fs::exists(priors_dir / formats::layout::kManifestFile)) return;
  const formats::PriorsManifest manifest = formats::ReadPriorsManifest(priors_dir);
  if (const formats::PriorsSequence* s = manifest.Find(seq))
    CheckPriorSizes(priors_dir, *s, num_frames, image_width, image_height, kind);
}

Json MergePriorsManifest(const fs::path& priors_dir, const std::string& seq, int num_frames, int image_width,
                         int image_height, const std::string& kind, Json entry, const Json& options) {
  CheckSequenceName(seq);
  formats::PriorsManifest manifest;  // a new directory: this build's format version
  if (fs::exists(priors_dir / formats::layout::kManifestFile)) manifest = formats::ReadPriorsManifest(priors_dir);
  formats::PriorsSequence& s = manifest.FindOrAdd(seq);
  CheckPriorSizes(priors_dir, s, num_frames, image_width, image_height, kind);
  if (num_frames > 0) s.num_frames = num_frames;
  if (image_width > 0) s.image_width = image_width;
  if (image_height > 0) s.image_height = image_height;
  s.priors[kind] = formats::PriorEntry(std::move(entry), "paw4d-import", options);
  const Json json = formats::PriorsManifestJson(manifest, "paw4d-import", options);
  WriteJson(priors_dir / formats::layout::kManifestFile, json);
  return json;
}

void FrameMatchOptions::Check() const {
  RequireAtLeast("--first-frame", first_frame, 0);
  RequireAtLeast("--num-frames", num_frames, -1, "-1 = as many as found");
  Require(!allow_missing || !pattern.empty(), "--allow-missing needs --pattern",
          "missing frames can only be recognised by their number in the name");
}

}  // namespace paw4d::io
