// PFERD → PAW4D dataset (pferd.h, docs/evaluation.md "PFERD").
#include "baselines_io/pferd.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <regex>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/errors.h"
#include "core/image.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/npz_members.h"
#include "core/progress.h"
#include "formats/dataset.h"
#include "formats/dataset_layout.h"
#include "model/model.h"

namespace paw4d::io {
namespace {

constexpr const char* kLayoutHint = "see docs/evaluation.md \"PFERD\" for the folder layout PFERD ships";

const NpyArray& Member(const NpzArchive& npz, const std::string& key, const fs::path& file, const std::string& what) {
  const auto it = npz.find(key);
  if (it == npz.end()) throw FormatError(file.string(), fmt::format("missing array '{}' ({})", key, what), kLayoutHint);
  return it->second;
}

std::vector<double> FiniteValues(const NpyArray& a, const fs::path& file, const std::string& key) {
  std::vector<double> v = a.ToDoubles();
  for (size_t i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw FormatError(file.string(), fmt::format("array '{}' has a NaN or infinity at element {}", key, i));
  return v;
}

Mat3d Matrix3(const NpyArray& a, const fs::path& file, const std::string& key) {
  const std::vector<double> v = FiniteValues(a, file, key);
  if (v.size() != 9) throw FormatError(file.string(), fmt::format("'{}' has {} values, expected a 3×3 matrix", key, v.size()));
  Mat3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = v[3 * r + c];
  return m;
}

void RequireInput(const fs::path& path, const std::string& what) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw IoError(path.string(), fmt::format("missing ({})", what), kLayoutHint);
}

struct VideoInfo {
  int frames = 0;
  double fps = 0;
  int width = 0, height = 0;
};
VideoInfo ProbeVideo(const fs::path& path) {
  cv::VideoCapture cap(path.string());
  if (!cap.isOpened()) throw FormatError(path.string(), "OpenCV cannot open the video", "is it a complete .avi/.mp4?");
  VideoInfo info;
  info.frames = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_COUNT));
  info.fps = cap.get(cv::CAP_PROP_FPS);
  info.width = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_WIDTH));
  info.height = static_cast<int>(cap.get(cv::CAP_PROP_FRAME_HEIGHT));
  if (info.frames <= 0 || info.width <= 0 || info.height <= 0)
    throw FormatError(path.string(), "the video reports no frames or no size");
  return info;
}

// The first SHA-256 hex digits of "<seed>:<name>": the deterministic rank of a video.
std::string Rank(int seed, const std::string& name) { return Sha256Bytes(fmt::format("{}:{}", seed, name)); }

}  // namespace

// ---- names and files ------------------------------------------------------------------------

PferdVideo ParsePferdVideoName(const std::string& name) {
  static const std::regex kName(R"(^(\d{8}_ID_(\d+)_\d+)_((?:[A-Za-z0-9]+_)*([0-9]+))$)");
  std::smatch m;
  if (!std::regex_match(name, m, kName))
    throw UsageError("", fmt::format("'{}' is not a PFERD video name", name),
                     "names are <trial>_<camcode>, e.g. 20201128_ID_2_0010_Miqus_65_20715");
  PferdVideo v;
  v.name = name;
  v.trial = m[1];
  v.horse = std::stoi(m[2]);
  v.camcode = m[3];
  v.serial = m[4];
  return v;
}

PferdFiles PferdFilesOf(const fs::path& root, const PferdVideo& v) {
  const fs::path id = root / fmt::format("ID_{}", v.horse);
  PferdFiles f;
  f.camera = id / "CAM_DATA" / fmt::format("Camera_Miqus_Video_{}.npz", v.serial);
  f.motion = id / "MODEL_DATA" / (v.trial + "_hsmal.npz");
  f.video = id / "VIDEO_DATA" / v.trial / (v.name + ".avi");
  f.segmentation = id / "SEGMENT_DATA" / (v.name + "_seg.mp4");
  f.keypoints = id / "KP2D_DATA" / v.trial / (v.name + "_2Dkp.npz");
  return f;
}

std::vector<std::string> ListPferdVideos(const fs::path& root) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& id : fs::directory_iterator(root, ec)) {
    if (!id.is_directory() || id.path().filename().string().rfind("ID_", 0) != 0) continue;
    const fs::path videos = id.path() / "VIDEO_DATA";
    if (!fs::is_directory(videos, ec)) continue;
    for (const auto& trial : fs::directory_iterator(videos, ec)) {
      if (!trial.is_directory()) continue;
      for (const fs::path& avi : ListFiles(trial.path(), {".avi"})) {
        const std::string name = avi.stem().string();
        try {
          if (ParsePferdVideoName(name).trial == trial.path().filename().string()) out.push_back(name);
        } catch (const UsageError&) {
          // not a PFERD video name: ignored
        }
      }
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

// ---- cameras, fits, frame mapping -----------------------------------------------------------

PferdCamera ReadPferdCamera(const fs::path& path) {
  RequireInput(path, "PFERD camera file");
  const NpzArchive npz = ReadNpzMembers(path, {"R", "T", "K", "D"});
  PferdCamera c;
  c.R = Matrix3(Member(npz, "R", path, "rotation"), path, "R");
  c.K = Matrix3(Member(npz, "K", path, "intrinsics"), path, "K");
  const std::vector<double> t = FiniteValues(Member(npz, "T", path, "translation"), path, "T");
  if (t.size() != 3) throw FormatError(path.string(), fmt::format("'T' has {} values, expected 3", t.size()));
  c.T = Vec3d(t[0], t[1], t[2]);
  c.D = FiniteValues(Member(npz, "D", path, "distortion"), path, "D");
  if (c.D.size() != 4 && c.D.size() != 5 && c.D.size() != 8 && c.D.size() != 12 && c.D.size() != 14)
    throw FormatError(path.string(), fmt::format("'D' has {} coefficients, expected OpenCV's 4, 5, 8, 12 or 14", c.D.size()));
  if ((c.R.transpose() * c.R - Mat3d::Identity()).cwiseAbs().maxCoeff() > 1e-4 || c.R.determinant() < 0)
    throw FormatError(path.string(), "'R' is not a rotation");
  if (!(c.K(0, 0) > 0 && c.K(1, 1) > 0)) throw FormatError(path.string(), "'K' has no positive focal lengths");
  return c;
}

Camera PinholeCamera(const PferdCamera& c, int width, int height) {
  Camera cam;
  cam.intrinsics = Intrinsics::FromK(c.K, width, height);
  Isometry3d camera_from_world = Isometry3d::Identity();
  camera_from_world.linear() = c.R;
  camera_from_world.translation() = c.T;
  cam.world_from_camera = camera_from_world.inverse();
  return cam;
}

PferdMotion ReadPferdMotion(const fs::path& path) {
  RequireInput(path, "PFERD hSMAL fit");
  const NpzArchive npz = ReadNpzMembers(path, {"betas", "poses", "trans", "missing_frame"});
  PferdMotion m;
  const std::vector<double> betas = FiniteValues(Member(npz, "betas", path, "hSMAL shape"), path, "betas");
  m.betas = Eigen::Map<const Eigen::VectorXd>(betas.data(), static_cast<int>(betas.size()));
  const NpyArray& poses = Member(npz, "poses", path, "hSMAL pose per mocap frame");
  const NpyArray& trans = Member(npz, "trans", path, "hSMAL translation per mocap frame");
  if (poses.ndim() != 2 || poses.shape[1] % 3 != 0)
    throw FormatError(path.string(), "'poses' is not (T, 3·J)", "PFERD's poses are (T, 108): 36 joints");
  if (trans.ndim() != 2 || trans.shape[1] != 3 || trans.shape[0] != poses.shape[0])
    throw FormatError(path.string(), fmt::format("'trans' has shape ({}), expected ({}, 3)", fmt::join(trans.shape, ", "),
                                                 poses.shape[0]));
  const int T = static_cast<int>(poses.shape[0]), P = static_cast<int>(poses.shape[1]);
  const std::vector<double> p = FiniteValues(poses, path, "poses"), t = FiniteValues(trans, path, "trans");
  m.poses = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(p.data(), T, P);
  m.trans = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(t.data(), T, 3);
  if (auto it = npz.find("missing_frame"); it != npz.end())
    for (double f : it->second.ToDoubles()) m.missing.insert(static_cast<int>(std::lround(f)));
  return m;
}

PferdFrameMap MapPferdFrames(int mocap_frames, double mocap_rate, double video_fps, int video_frames,
                             const std::set<int>& missing, const std::string& context) {
  if (!(video_fps > 0)) throw FormatError(context, fmt::format("video frame rate {} is not positive", video_fps));
  const double ratio = mocap_rate / video_fps;
  const int interval = static_cast<int>(std::lround(ratio));
  if (interval < 1 || std::abs(ratio - interval) > 1e-6)
    throw FormatError(context, fmt::format("the mocap rate {} Hz is not a whole multiple of the video's {} fps", mocap_rate,
                                           video_fps),
                      "pass --mocap-rate if the fit is not at 240 Hz");
  const int expected = (mocap_frames + interval - 1) / interval;  // len(poses[::interval])
  if (expected != video_frames)
    throw FormatError(context,
                      fmt::format("{} hSMAL frames at {} Hz give {} frames at {} fps (every {}th), the video has {}",
                                  mocap_frames, mocap_rate, expected, video_fps, interval, video_frames),
                      "the fit and the video are of different trials, or a file is truncated");
  PferdFrameMap map;
  map.interval = interval;
  for (int i = 0; i < video_frames; ++i) {
    map.mocap_frame.push_back(i * interval);
    if (missing.count(i * interval)) map.missing.push_back(i);
  }
  return map;
}

// ---- protocol -------------------------------------------------------------------------------

const std::vector<PferdClip>& DessieClips() {
  static const std::vector<PferdClip> kClips = {{"20201128_ID_1_0001_Miqus_50_23416", 0, 8},
                                                {"20201128_ID_2_0008_Miqus_61_23417", 15, 20},
                                                {"20201128_ID_2_0010_Miqus_65_20715", 4, 15},
                                                {"20201129_ID_4_0005_Miqus_64_23414", 0, 5},
                                                {"20201129_ID_4_0008_Miqus_64_23414", 32, 36}};
  return kClips;
}

std::vector<std::string> PferdProtocolVideos(const std::vector<std::string>& available, const fs::path& root, int count,
                                             int seed, int min_horses) {
  std::map<int, std::vector<std::pair<std::string, std::string>>> by_horse;  // horse -> (rank, name)
  std::map<std::string, bool> trial_complete;
  for (const std::string& name : available) {
    const PferdVideo v = ParsePferdVideoName(name);
    if (!root.empty()) {
      auto [it, fresh] = trial_complete.try_emplace(v.trial, true);
      if (fresh) {
        const fs::path motion = PferdFilesOf(root, v).motion;
        it->second = fs::exists(motion) && ReadPferdMotion(motion).missing.empty();
      }
      if (!it->second) continue;
    }
    by_horse[v.horse].emplace_back(Rank(seed, name), name);
  }
  int usable = 0;
  for (auto& [horse, list] : by_horse) {
    std::sort(list.begin(), list.end());
    usable += static_cast<int>(list.size());
  }
  if (static_cast<int>(by_horse.size()) < min_horses || usable < count)
    throw ValueError("", fmt::format("the protocol needs {} videos of {} horses; found {} usable videos of {} horses",
                                     count, min_horses, usable, by_horse.size()),
                     "point --pferd at the complete PFERD folder (ID_1 .. ID_5)");
  std::vector<std::string> chosen;
  for (size_t round = 0; static_cast<int>(chosen.size()) < count; ++round)
    for (auto& [horse, list] : by_horse)
      if (round < list.size() && static_cast<int>(chosen.size()) < count) chosen.push_back(list[round].second);
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

// ---- joint correspondence ------------------------------------------------------------------

namespace {
MatX3d NormalisedJoints(const MatX3d& joints, const MatX3d& vertices) {
  const Vec3d lo = vertices.colwise().minCoeff().transpose(), hi = vertices.colwise().maxCoeff().transpose();
  const double length = hi.x() - lo.x();
  if (!(length > 0)) throw ValueError("", "a template with no extent along x: not in the SMAL canonical frame");
  return (joints.rowwise() - (0.5 * (lo + hi)).transpose()) / length;
}
int Nearest(const MatX3d& points, const Vec3d& p, double* distance) {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int i = 0; i < points.rows(); ++i) {
    const double d = (Vec3d(points.row(i).transpose()) - p).norm();
    if (d < best_d) best_d = d, best = i;
  }
  *distance = best_d;
  return best;
}
}  // namespace

std::vector<std::pair<int, int>> JointMapByRestPose(const MatX3d& from_joints, const MatX3d& from_vertices,
                                                    const MatX3d& to_joints, const MatX3d& to_vertices,
                                                    double max_distance) {
  const MatX3d a = NormalisedJoints(from_joints, from_vertices), b = NormalisedJoints(to_joints, to_vertices);
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < a.rows(); ++i) {
    double d = 0, back_d = 0;
    const int j = Nearest(b, a.row(i).transpose(), &d);
    if (j < 0 || d > max_distance) continue;
    if (Nearest(a, b.row(j).transpose(), &back_d) == i) pairs.emplace_back(i, j);
  }
  return pairs;
}

// ---- conversion -----------------------------------------------------------------------------

const char* PferdProtocolName(PferdProtocol protocol) {
  switch (protocol) {
    case PferdProtocol::kVideos: return "videos";
    case PferdProtocol::kPaper: return "paper";
    case PferdProtocol::kDessie: return "dessie";
  }
  return "?";
}

PferdProtocol ParsePferdProtocol(const std::string& name) {
  if (name == "videos") return PferdProtocol::kVideos;
  if (name == "paper") return PferdProtocol::kPaper;
  if (name == "dessie") return PferdProtocol::kDessie;
  throw UsageError("--protocol", fmt::format("unknown protocol '{}'", name), "paper | dessie");
}

void PferdOptions::Check() const {
  if (root.empty()) throw UsageError("", "--pferd is required", "the PFERD folder holding ID_1 .. ID_5");
  if (model.empty()) throw UsageError("", "--model is required", "your hSMAL converted with scripts/convert_smal_pkl.py");
  if (out.empty()) throw UsageError("", "--out is required");
  if (protocol != PferdProtocol::kVideos && protocol != PferdProtocol::kPaper && protocol != PferdProtocol::kDessie)
    throw UsageError("--protocol", "must be paper or dessie (ParsePferdProtocol)", "paper | dessie");
  const bool by_videos = protocol == PferdProtocol::kVideos;
  if (by_videos && videos.empty()) throw UsageError("", "give --video NAME (repeatable) or --protocol paper|dessie");
  if (!by_videos && !videos.empty()) throw UsageError("", "--video and --protocol exclude each other");
  if (!(mocap_rate > 0)) throw UsageError("", "--mocap-rate must be positive");
}

namespace {

// Everything one sequence needs, gathered and checked before anything is written.
struct PlannedVideo {
  PferdVideo video;
  PferdFiles files;
  PferdCamera camera;
  PferdMotion motion;
  PferdFrameMap map;
  VideoInfo info;
  int first = 0, last = 0;  // video frames [first, last)
};

PlannedVideo PlanVideo(const PferdOptions& o, const std::string& name, double start_s, double end_s, int num_joints) {
  PlannedVideo p;
  p.video = ParsePferdVideoName(name);
  p.files = PferdFilesOf(o.root, p.video);
  RequireInput(p.files.video, "PFERD video");
  RequireInput(p.files.segmentation, "PFERD silhouette video");
  RequireInput(p.files.keypoints, "PFERD 2D keypoint file (videoFps, videoFrameNum)");
  p.camera = ReadPferdCamera(p.files.camera);
  p.motion = ReadPferdMotion(p.files.motion);
  if (p.motion.poses.cols() != 3 * num_joints)
    throw FormatError(p.files.motion.string(),
                      fmt::format("poses have {} values per frame ({} joints), the model {} joints",
                                  p.motion.poses.cols(), p.motion.poses.cols() / 3, num_joints),
                      "PFERD's fits are hSMAL (36 joints): pass your converted hSMAL as --model");
  const NpzArchive kp = ReadNpzMembers(p.files.keypoints, {"videoFps", "videoFrameNum"});
  const std::vector<double> fps = FiniteValues(Member(kp, "videoFps", p.files.keypoints, "video frame rate"),
                                               p.files.keypoints, "videoFps");
  const std::vector<double> num = FiniteValues(Member(kp, "videoFrameNum", p.files.keypoints, "video frame count"),
                                               p.files.keypoints, "videoFrameNum");
  if (fps.size() != 1 || num.size() != 1)
    throw FormatError(p.files.keypoints.string(), "videoFps and videoFrameNum must be scalars");
  p.info = ProbeVideo(p.files.video);
  if (std::abs(p.info.fps - fps[0]) > 1e-3)
    throw FormatError(p.files.video.string(), fmt::format("the video runs at {} fps, its 2D keypoint file says {}",
                                                          p.info.fps, fps[0]));
  if (p.info.frames != static_cast<int>(std::lround(num[0])))
    throw FormatError(p.files.video.string(), fmt::format("the video has {} frames, its 2D keypoint file says {}",
                                                          p.info.frames, num[0]));
  const VideoInfo seg = ProbeVideo(p.files.segmentation);
  if (seg.frames < p.info.frames || seg.width != p.info.width || seg.height != p.info.height)
    throw FormatError(p.files.segmentation.string(),
                      fmt::format("the silhouette video has {} frames of {}x{}, the video {} of {}x{}", seg.frames,
                                  seg.width, seg.height, p.info.frames, p.info.width, p.info.height));
  p.map = MapPferdFrames(static_cast<int>(p.motion.poses.rows()), o.mocap_rate, fps[0], p.info.frames,
                         p.motion.missing, p.files.motion.string() + " vs " + p.files.video.string());
  p.first = start_s > 0 ? static_cast<int>(start_s * fps[0]) : 0;
  p.last = end_s > 0 ? std::min(p.info.frames, static_cast<int>(end_s * fps[0])) : p.info.frames;
  if (o.max_frames > 0) p.last = std::min(p.last, p.first + o.max_frames);
  if (p.first >= p.last)
    throw UsageError("", fmt::format("{}: the frame window [{}, {}) is empty", name, p.first, p.last));
  const auto missing_inside = std::count_if(p.map.missing.begin(), p.map.missing.end(),
                                            [&](int f) { return f >= p.first && f < p.last; });
  if (missing_inside > 0 && !o.allow_missing)
    throw FormatError(p.files.motion.string(),
                      fmt::format("{} of the frames of {} have no hSMAL fit (missing_frame)", missing_inside, name),
                      "pass --allow-missing to keep them (flagged in meta.json), or choose another video");
  return p;
}

// Reads frame `index` of an opened capture (sequential reading), FormatError on failure.
cv::Mat NextFrame(cv::VideoCapture& cap, const fs::path& file, int index) {
  cv::Mat frame;
  if (!cap.read(frame) || frame.empty())
    throw FormatError(file.string(), fmt::format("cannot decode frame {}", index), "the video is truncated or corrupt");
  return frame;
}

// Writes one sequence into OUT/<seq>.partial and renames it; returns its manifest entry.
formats::DatasetSequence WriteSequence(const PferdOptions& o, const PlannedVideo& p, const model::ArticulatedModel& hsmal,
                   const std::string& model_sha) {
  const std::string seq = p.video.name;
  const fs::path final_dir = o.out / seq, dir = o.out / (seq + ".partial");
  fs::remove_all(dir);
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "mask");
  fs::create_directories(dir / "mesh");
  const int W = p.info.width, H = p.info.height, n = p.last - p.first;
  const cv::Mat K = (cv::Mat_<double>(3, 3) << p.camera.K(0, 0), p.camera.K(0, 1), p.camera.K(0, 2), p.camera.K(1, 0),
                     p.camera.K(1, 1), p.camera.K(1, 2), p.camera.K(2, 0), p.camera.K(2, 1), p.camera.K(2, 2));
  const cv::Mat D(p.camera.D, true);
  cv::Mat map1, map2;
  if (o.undistort) cv::initUndistortRectifyMap(K, D, cv::Mat(), K, cv::Size(W, H), CV_32FC1, map1, map2);

  cv::VideoCapture video(p.files.video.string()), seg(p.files.segmentation.string());
  for (int f = 0; f < p.first; ++f) {
    NextFrame(video, p.files.video, f);
    NextFrame(seg, p.files.segmentation, f);
  }
  model::ModelParams params = model::ModelParams::Zero(hsmal);
  if (p.motion.betas.size() > hsmal.num_betas())
    throw FormatError(p.files.motion.string(), fmt::format("{} betas, the model has {}", p.motion.betas.size(),
                                                           hsmal.num_betas()));
  params.betas.head(p.motion.betas.size()) = p.motion.betas;
  std::vector<double> joint_values(static_cast<size_t>(n) * hsmal.num_joints() * 3);
  CameraSequence cameras;
  double lowest_z = std::numeric_limits<double>::infinity();
  Progress progress("pferd " + seq, n, "frame");
  for (int i = 0; i < n; ++i) {
    const int vf = p.first + i;
    cv::Mat rgb = NextFrame(video, p.files.video, vf);
    cv::Mat sil = NextFrame(seg, p.files.segmentation, vf);
    if (sil.channels() == 3) cv::cvtColor(sil, sil, cv::COLOR_BGR2GRAY);
    cv::Mat mask;
    cv::threshold(sil, mask, 127, 255, cv::THRESH_BINARY);
    if (o.undistort) {
      cv::Mat u;
      cv::remap(rgb, u, map1, map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
      rgb = u;
      cv::remap(mask, u, map1, map2, cv::INTER_NEAREST, cv::BORDER_CONSTANT);
      mask = u;
    }
    WritePng(dir / "rgb" / FrameFileName(i, ".png"), rgb);
    WritePng(dir / "mask" / FrameFileName(i, ".png"), mask);
    const int mf = p.map.mocap_frame[vf];
    for (int k = 0; k < hsmal.num_joints(); ++k)
      for (int c = 0; c < 3; ++c) params.pose(k, c) = p.motion.poses(mf, 3 * k + c);
    params.translation = p.motion.trans.row(mf).transpose();
    const model::ModelOutput posed = model::Forward(hsmal, params);
    Mesh mesh;
    mesh.vertices = posed.vertices;
    mesh.faces = hsmal.faces;
    WritePly(dir / "mesh" / FrameFileName(i, ".ply"), mesh);
    lowest_z = std::min(lowest_z, posed.vertices.col(2).minCoeff());
    for (int k = 0; k < hsmal.num_joints(); ++k)
      for (int c = 0; c < 3; ++c) joint_values[(static_cast<size_t>(i) * hsmal.num_joints() + k) * 3 + c] = posed.joints(k, c);
    cameras.frames.push_back(PinholeCamera(p.camera, W, H));
    progress.Advance();
  }
  progress.Finish();
  WriteNpy(dir / "joints.npy", NpyArray::FromDoubles(joint_values, {n, hsmal.num_joints(), 3}, DType::kFloat32));
  WriteCameras(dir / "cameras.json", cameras);

  Json missing = Json::array();
  for (int f : p.map.missing)
    if (f >= p.first && f < p.last) missing.push_back(f - p.first);
  formats::SequenceMeta meta;
  meta.sequence = {seq, "horse", "static", "eval", n, p.info.fps};
  meta.width = W;
  meta.height = H;
  meta.records = {
      {"source",
       {{"dataset", "PFERD"},
        {"video", p.video.name},
        {"trial", p.video.trial},
        {"horse", p.video.horse},
        {"camera", p.video.camcode},
        {"first_video_frame", p.first},
        {"mocap_rate_hz", o.mocap_rate},
        {"mocap_frames_per_video_frame", p.map.interval},
        {"first_mocap_frame", p.map.mocap_frame[p.first]},
        {"files",
         {{"video", fs::relative(p.files.video, o.root).generic_string()},
          {"segmentation", fs::relative(p.files.segmentation, o.root).generic_string()},
          {"camera", fs::relative(p.files.camera, o.root).generic_string()},
          {"motion", fs::relative(p.files.motion, o.root).generic_string()},
          {"keypoints", fs::relative(p.files.keypoints, o.root).generic_string()}}}}},
      {"capture",
       {{"kind", "real"},
        {"depth", false},
        {"undistorted", o.undistort},
        {"distortion", p.camera.D},
        {"distortion_model", "OpenCV (k1, k2, p1, p2, k3): frames and masks remapped to the pinhole camera K"},
        {"world", "PFERD motion-capture frame, metres (Z up as calibrated by the lab: not checked here)"},
        {"lowest_vertex_z_m", lowest_z},
        {"missing_frames", missing}}},
      {"gt",
       {{"model", o.model.filename().string()},
        {"model_sha256", model_sha},
        {"model_source", hsmal.source},
        {"num_joints", hsmal.num_joints()},
        {"joints", "posed bone origins of the model (model::Forward), world frame"}}}};
  meta.records["files"] = formats::SequenceFileHashes(dir);
  formats::WriteSequenceMeta(dir, meta);
  fs::remove_all(final_dir);
  fs::rename(dir, final_dir);
  return meta.sequence;
}

}  // namespace

PferdSummary ConvertPferd(const PferdOptions& o) {
  o.Check();
  RequireDirectory(o.root, "PFERD folder");
  std::error_code ec;
  if (fs::exists(o.out / "manifest.json", ec))
    throw UsageError("", fmt::format("{} already holds a dataset", o.out.string()), "choose a new --out folder");
  const model::ArticulatedModel hsmal = model::LoadModel(o.model);

  // Which videos, and which part of each.
  std::vector<PferdClip> clips;
  if (o.protocol == PferdProtocol::kDessie) {
    clips = DessieClips();
  } else {
    const std::vector<std::string> names =
        o.protocol == PferdProtocol::kPaper ? PferdProtocolVideos(ListPferdVideos(o.root), o.root, o.protocol_count, o.seed, 5) : o.videos;
    for (const std::string& name : names) clips.push_back({name, 0, 0});
  }
  std::vector<PlannedVideo> planned;
  std::set<std::string> seen;
  for (const PferdClip& clip : clips) {
    if (!seen.insert(clip.video).second) throw UsageError("", fmt::format("video {} is given twice", clip.video));
    planned.push_back(PlanVideo(o, clip.video, clip.start_s, clip.end_s, hsmal.num_joints()));
  }

  fs::create_directories(o.out);
  const std::string model_sha = Sha256File(o.model);
  PferdSummary summary;
  std::vector<formats::DatasetSequence> sequences;
  Json files = Json::object();
  for (const PlannedVideo& p : planned) {
    sequences.push_back(WriteSequence(o, p, hsmal, model_sha));
    summary.sequences.push_back(p.video.name);
    summary.frames += p.last - p.first;
    const fs::path meta = formats::SequenceAt(o.out, p.video.name).Meta();
    files[p.video.name + "/" + formats::layout::kMetaFile] = Sha256File(meta);
  }
  Json clip_json = Json::array();
  for (const PferdClip& c : clips) clip_json.push_back({{"video", c.video}, {"start_s", c.start_s}, {"end_s", c.end_s}});
  Json options = {{"source", "PFERD"},
                  {"protocol", PferdProtocolName(o.protocol)},
                  {"seed", o.seed},
                  {"clips", clip_json},
                  {"undistort", o.undistort},
                  {"allow_missing", o.allow_missing},
                  {"mocap_rate_hz", o.mocap_rate},
                  {"max_frames", o.max_frames},
                  {"model_sha256", model_sha}};
  formats::WriteDatasetManifest(o.out, "paw4d-import", options, sequences, files);
  return summary;
}

}  // namespace paw4d::io
