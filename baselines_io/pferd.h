#pragma once
// PFERD (Li et al., Scientific Data 2024: 5 horses, 10 calibrated Miqus cameras at 1920×1088,
// hSMAL fits of motion capture at 240 Hz) converted from its own folder layout into a PAW4D
// dataset (docs/formats/dataset.md), and the paper's evaluation protocol on it
// (docs/evaluation.md "PFERD"). The layout, as PFERD's and DESSIE's loaders read it:
//
//   ID_<n>/CAM_DATA/Camera_Miqus_Video_<serial>.npz     R (3,3), T (3,), K (3,3), D (5,): X_cam = R·X + T,
//                                                        OpenCV distortion (k1, k2, p1, p2, k3)
//   ID_<n>/MODEL_DATA/<trial>_hsmal.npz                 betas (B,), poses (T,108), trans (T,3),
//                                                        missing_frame (mocap frame ids), at 240 Hz
//   ID_<n>/VIDEO_DATA/<trial>/<trial>_<camcode>.avi     the video (camcode = Miqus_<k>_<serial>)
//   ID_<n>/SEGMENT_DATA/<trial>_<camcode>_seg.mp4       silhouette video
//   ID_<n>/KP2D_DATA/<trial>/<trial>_<camcode>_2Dkp.npz  kp2d (F,K,2) NaN = missing, videoFps,
//                                                        videoFrameNum, labels, mocap3d
//
// A video's name is "<trial>_<camcode>", e.g. 20201128_ID_2_0010_Miqus_65_20715.
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/fs.h"
#include "core/types.h"

namespace paw4d::io {

struct PferdVideo {
  std::string name;     // 20201128_ID_2_0010_Miqus_65_20715
  std::string trial;    // 20201128_ID_2_0010
  int horse = 0;        // 2 (folder ID_2)
  std::string camcode;  // Miqus_65_20715
  std::string serial;   // 20715 (the camera file's suffix)
};
// UsageError unless `name` is "<YYYYMMDD>_ID_<n>_<NNNN>_<camcode ending in _<serial>>".
PferdVideo ParsePferdVideoName(const std::string& name);

struct PferdFiles {
  fs::path camera, motion, video, segmentation, keypoints;
};
PferdFiles PferdFilesOf(const fs::path& root, const PferdVideo& video);

// One camera: world → camera X_c = R·X_w + T (metres), pinhole K, OpenCV distortion D.
struct PferdCamera {
  Mat3d K = Mat3d::Identity(), R = Mat3d::Identity();
  Vec3d T = Vec3d::Zero();
  std::vector<double> D;  // k1, k2, p1, p2, k3 (4, 5, 8, 12 or 14 coefficients are accepted)
};
PferdCamera ReadPferdCamera(const fs::path& path);
// The undistorted pinhole camera of the dataset (same K; world_from_camera = [R|T]⁻¹).
Camera PinholeCamera(const PferdCamera& camera, int width, int height);

// The hSMAL fit of one trial at the motion-capture rate.
struct PferdMotion {
  Eigen::VectorXd betas;
  MatXd poses;   // (T, 3·J) axis-angle, joint 0 = global orientation
  MatX3d trans;  // (T, 3) metres
  std::set<int> missing;  // mocap frames without a fit (missing_frame)
};
PferdMotion ReadPferdMotion(const fs::path& path);

// Video frame i shows mocap frame i·interval, interval = mocap_rate / video_fps (an integer, as
// DESSIE's int(240 / videoFps)). Throws FormatError naming `context` when the rate is not an
// integer multiple or when ceil(mocap_frames / interval) differs from the video's frame count.
struct PferdFrameMap {
  int interval = 0;
  std::vector<int> mocap_frame;  // per video frame
  std::vector<int> missing;      // video frames whose mocap frame is in missing_frame
};
PferdFrameMap MapPferdFrames(int mocap_frames, double mocap_rate, double video_fps, int video_frames,
                             const std::set<int>& missing, const std::string& context);

// The paper's protocol: 26 of the videos found under `root` (sorted names) covering all five
// horses, chosen deterministically from `seed`: videos are ranked by SHA-256("<seed>:<name>") and
// taken round-robin over the horses (each horse's best-ranked remaining video in turn). Videos
// whose trial has missing hSMAL frames are skipped. Throws ValueError when fewer than `count`
// usable videos or fewer horses than `min_horses` are found.
std::vector<std::string> PferdProtocolVideos(const std::vector<std::string>& available, const fs::path& root,
                                             int count, int seed, int min_horses);
// Every "<trial>_<camcode>" with a video under ROOT/ID_<n>/VIDEO_DATA/<trial>/, sorted.
std::vector<std::string> ListPferdVideos(const fs::path& root);

// DESSIE's evaluation clips (Celiali/Dessie code/src/evaluate_pferd.py): video and [start, end)
// seconds.
struct PferdClip {
  std::string video;
  double start_s = 0, end_s = 0;
};
const std::vector<PferdClip>& DessieClips();

// Joint correspondence between two models of the SMAL family (e.g. a SMAL-35 prediction and
// PFERD's hSMAL-36 ground truth) from their rest poses: each model's rest joints are centred on
// its template's bounding-box centre and divided by the template's length along x (both are in
// the SMAL canonical frame, x forward, y left, z up); pairs are mutual nearest neighbours closer
// than `max_distance` (in body lengths). The result is a joint_map for a prediction manifest
// (docs/formats/prediction.md): (index in `from`, index in `to`).
std::vector<std::pair<int, int>> JointMapByRestPose(const MatX3d& from_joints, const MatX3d& from_vertices,
                                                    const MatX3d& to_joints, const MatX3d& to_vertices,
                                                    double max_distance = 0.05);

// Which videos ConvertPferd takes: kVideos = the --video names; kPaper = the seeded choice of
// --count videos (PferdProtocolVideos); kDessie = DESSIE's evaluation clips. Named "videos" |
// "paper" | "dessie" (the manifest's "protocol"; --protocol takes paper | dessie).
enum class PferdProtocol { kVideos, kPaper, kDessie };
const char* PferdProtocolName(PferdProtocol protocol);
PferdProtocol ParsePferdProtocol(const std::string& name);  // UsageError naming --protocol

struct PferdOptions {
  fs::path root;                    // PFERD folder holding ID_1 .. ID_5
  fs::path model;                   // converted hSMAL (scripts/convert_smal_pkl.py)
  fs::path out;                     // dataset folder
  std::vector<std::string> videos;  // explicit names; or:
  PferdProtocol protocol = PferdProtocol::kVideos;  // paper (26 seeded) | dessie (DESSIE's clips) | the videos
  int seed = 2024;
  int protocol_count = 26;
  bool undistort = true;
  bool allow_missing = false;  // keep videos whose fit has missing frames (flagged in meta.json)
  double mocap_rate = 240.0;
  int max_frames = -1;         // per video, from its start (after the clip window); -1 = all
  void Check() const;          // UsageError
};
struct PferdSummary {
  std::vector<std::string> sequences;
  int frames = 0;
};
// Writes OUT/manifest.json and one sequence per video (rgb, mask, mesh, cameras.json, joints.npy,
// meta.json). Every input is checked before anything is written; sequences are written into
// "<seq>.partial" and renamed, the manifest last.
PferdSummary ConvertPferd(const PferdOptions& options);

}  // namespace paw4d::io
