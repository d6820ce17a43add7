#pragma once
// Importers of other methods' outputs into a prediction directory (docs/formats/prediction.md).
// Conventions of each method: docs/importers.md and shared/reference/external-formats.md.
//
// Every importer reads one sequence's files from `input`, matches them to frames 0..T-1
// (core of baselines_io/common.h) and writes PRED/<seq>/mesh/000000.ply ... with, for
// camera-frame methods, cameras.json holding the full-image intrinsics the mesh projects with
// (OpenCV axes, integer pixel centres) and world_from_camera = identity, or the GT camera's
// world_from_camera with `gt_placement` (then manifest uses_gt_cameras = true).
#include <string>
#include <vector>

#include "baselines_io/common.h"
#include "core/camera.h"
#include "core/mesh.h"

namespace paw4d::io {

// Options every method importer shares.
struct ImportOptions {
  fs::path input;                // the method's output folder for one sequence
  fs::path out;                  // prediction directory (created or merged)
  std::string seq;               // dataset sequence name
  fs::path dataset;              // optional: dataset directory (frame count, image size, GT cameras)
  int width = 0, height = 0;     // full image size in pixels (0: from the dataset or the input)
  FrameMatchOptions frames;      // file-to-frame matching
  std::string method_name;       // empty: the importer's default ("AniMer", "GenZoo", ...)
  std::string method_version;    // free text for the manifest
  bool gt_placement = false;     // place camera-frame meshes in the world with GT world_from_camera

  virtual ~ImportOptions() = default;
  // UsageError naming the option; each importer calls it first (its method's Check, virtual).
  virtual void Check() const;
};

// ---- AniMer / AniMer+ --------------------------------------------------------------------

// OBJ mode (no `model`): per-frame `{img}_{detection}.obj` from AniMer's demo --save_mesh, in
// the full-image OpenGL camera frame; converted with x_cv = diag(1,-1,-1)·x_gl and
// K = [[f,0,(W-1)/2],[0,f,(H-1)/2]], f = focal_length or 1000/256·max(W,H).
// Parameter mode (`model` set): per-frame .npz dumps (docs/importers.md: global_orient (1,3,3),
// pose (34,3,3), betas, pred_cam [s,tx,ty], box_center (2,), box_size, img_size [W,H]) posed
// with the converted SMAL model and placed with the crop→full-image camera.
struct AnimerOptions : ImportOptions {
  bool plus = false;          // AniMer+ (method name "AniMer+")
  int detection = 0;          // OBJ mode: which detection's OBJ ({img}_{n}.obj) per frame
  double focal_length = 0;    // pixels in the full image; 0 = 1000/256·max(W, H)
  double crop_focal = 1000;   // parameter mode: focal length of the 256-pixel crop camera
  double crop_size = 256;     // parameter mode: network input size in pixels
  fs::path model;             // converted SMAL npz (docs/formats/model.md); empty = OBJ mode
  void Check() const override;
};
void ImportAnimer(const AnimerOptions& options);

// Parsed per-frame parameter dump of AniMer / AniMer+ (shared with the pose-prior importer).
struct AnimerFrame {
  std::vector<Mat3d> rotations;  // 35: global orientation first, then the 34 joints
  Eigen::VectorXd betas;
  Vec3d pred_cam = Vec3d::Zero();  // [s, tx, ty]
  Vec2d box_center = Vec2d::Zero();  // crop centre, continuous full-image pixels
  double box_size = 0;               // crop side in pixels
  int img_width = 0, img_height = 0;  // 0 when the dump has no img_size
};
AnimerFrame ReadAnimerFrame(const fs::path& npz);
// Full-image camera translation (OpenCV camera frame) and intrinsics of AniMer's crop camera:
// f = crop_focal/crop_size·max(W,H); tz = 2f/(b·s); tx' = tx + 2(cx − W/2)/(b·s);
// ty' = ty + 2(cy − H/2)/(b·s); principal point W/2, H/2 in continuous coordinates.
Vec3d AnimerFullCameraTranslation(const AnimerFrame& frame, int width, int height, double crop_focal,
                                  double crop_size, Intrinsics* intrinsics);

// ---- GenZoo ------------------------------------------------------------------------------

// Per-image `{stem}.npz` (pose, beta, scale, tx, ty, vertices_3d, vertices_2d, ...) under
// input/ or input/data/, faces from `{stem}.obj` (input/obj/ or next to the npz) or `model`.
// GenZoo's camera is orthographic (u = (s·X + tx + 0.5)·S on its S×S input, continuous
// coordinates); it is replaced by a far perspective camera whose projection differs from the
// orthographic one by < (depth extent / distance), distance = ortho_distance_ratio × the mesh's
// bounding-box diagonal. `boxes` maps GenZoo's input crop back to the full frame.
struct GenzooOptions : ImportOptions {
  fs::path model;                     // optional: faces when no OBJ is present
  fs::path boxes;                     // optional crop boxes (file or folder, see ReadCropBoxes)
  int input_size = 0;                 // S; 0 = estimated from vertices_2d (or the crop width)
  double ortho_distance_ratio = 1000;  // camera distance / mesh size
  void Check() const override;
};
void ImportGenzoo(const GenzooOptions& options);

// ---- 3D-Fauna / 4D-Fauna -----------------------------------------------------------------

// Crop boxes, one per frame: a text file with one row per frame or a folder of `*_box.txt`
// files (one row each). A row is `x0 y0 w h` or 3D-Fauna's `frame x0 y0 w h full_w full_h
// sharpness` (commas or spaces). `full_size` receives full_w, full_h when the rows have them.
std::vector<CropBox> ReadCropBoxes(const fs::path& path, int num_frames, int* full_width, int* full_height);

// `{prefix}_mesh.obj` + `{prefix}_pose.txt` per frame; R = reshape(pose[0:9],3,3)ᵀ,
// t = pose[9:12] + (0, 0, −cam_z_offset), OpenGL camera with vertical fov `fov_deg` on a square
// crop_size crop with NDC y pointing down; crop boxes back to the full frame.
struct FaunaOptions : ImportOptions {
  fs::path boxes;             // optional; without: the crop is the whole image
  double fov_deg = 25;        // crop camera field of view (3D-Fauna: 25°)
  double cam_z_offset = 10;   // 3D-Fauna's cam_pos_z_offset
  double crop_size = 256;     // network crop size in pixels
  void Check() const override;
};
void Import3dFauna(const FaunaOptions& options);

// `{id}_mesh_4dfauna.obj` + `{id}_eval_aux_4dfauna.txt` (V rows: NDC x, y, ..., NDC y down) +
// `{id}_metadata.json` (crop_box_xyxy) per frame; the camera is fitted by DLT.
struct FourDFaunaOptions : ImportOptions {
  fs::path metadata_dir;        // where `{id}_metadata.json` live; empty = input
  double max_fit_error_px = 1.0;  // refuse frames whose fitted camera reprojects worse (RMS)
  void Check() const override;
};
void Import4dFauna(const FourDFaunaOptions& options);

// ---- ORMA (this toolkit) ------------------------------------------------------------------

// Identity import of a prediction directory written by paw4d-recon: validates the manifest and
// every mesh, then copies the sequence(s) (all when seq is empty) to `out`.
void ImportOrma(const ImportOptions& options);

}  // namespace paw4d::io
