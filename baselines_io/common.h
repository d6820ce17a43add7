#pragma once
// Shared pieces of the importers (paw4d::io): matching source files to frames, reading small
// text files, pixel-convention helpers, the prediction-directory writer
// (docs/formats/prediction.md) and the priors-manifest merge (docs/formats/priors.md).
//
// Pixel conventions. The toolkit uses integer pixel centres (pixel (0,0) is centred at (0,0)).
// Most external methods use continuous coordinates with pixel corners at integers (a full-image
// principal point at W/2, NDC −1 at the image border): a point at continuous coordinate x is at
// toolkit coordinate x − 0.5. `CornerToCentre` is that shift, applied once, where a method's
// pixels enter the toolkit.
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/staged_dir.h"
#include "core/types.h"

namespace paw4d::io {

inline double CornerToCentre(double x) { return x - 0.5; }

// ---- Frame matching ---------------------------------------------------------------------

// How source files are assigned to frames 0..T-1.
struct FrameMatchOptions {
  // Empty: every file matching the importer's default regex, in natural order (numbers inside
  // names compared by value), file k = frame k. Otherwise an ECMAScript regex that must match
  // the whole file name, whose first capture group is the frame number.
  std::string pattern;
  int first_frame = 0;  // with `pattern`: the number in the name of frame 0
  int num_frames = -1;  // expected frame count; -1 = as many as found (pattern: 0..max)
  // With `pattern`: a missing frame gets an empty path instead of an error (for priors that
  // mark frames without a detection as invalid).
  bool allow_missing = false;
  void Check() const;  // ValueError naming the option (--pattern, --first-frame, --frames)
};

// Files in `dir` for frames 0..T-1. `default_regex` (whole-name match) selects candidate files
// when no pattern is given; `what` names them in errors ("AniMer OBJ"). Throws ValueError naming
// the missing / duplicate / extra frames and the directory.
std::vector<fs::path> MatchFrameFiles(const fs::path& dir, const std::string& default_regex,
                                      const FrameMatchOptions& options, const std::string& what);

// Natural order: "f2" < "f10".
bool NaturalLess(const std::string& a, const std::string& b);

// Replaces the suffix `from` of `path`'s file name with `to` ("x_mesh.obj" → "x_pose.txt");
// throws ValueError when the name does not end with `from`.
fs::path SiblingWithSuffix(const fs::path& path, const std::string& from, const std::string& to);

// ---- Small text files -------------------------------------------------------------------

// All numbers of a text file (separators: whitespace, commas, semicolons, brackets). Throws
// FormatError naming the file and the line of a token that is not a number.
std::vector<double> ReadNumbers(const fs::path& path);
// Rows of numbers, one per non-empty line (same separators; lines starting with '#' skipped),
// all of `columns` entries (-1: any count, but the same on every line; -2: any). Throws
// FormatError otherwise.
std::vector<std::vector<double>> ReadNumberRows(const fs::path& path, int columns = -1);

// ---- Dataset information ----------------------------------------------------------------

// What an importer needs from the dataset (when --dataset is given).
struct SequenceInfo {
  int num_frames = -1;
  int width = 0, height = 0;
  std::optional<CameraSequence> cameras;  // GT cameras, when read
};
// Reads DATASET/manifest.json and DATASET/<seq>/cameras.json (image size, frame count).
// Throws ValueError when `seq` is not in the dataset.
SequenceInfo ReadSequenceInfo(const fs::path& dataset, const std::string& seq);

// ---- Crop boxes -------------------------------------------------------------------------

// A crop of the full image in continuous pixel coordinates (corners at integers): the crop's
// pixel rectangle [x0, x0+w) × [y0, y0+h) was resized to the network input.
struct CropBox {
  double x0 = 0, y0 = 0, w = 0, h = 0;
};
// Full-image intrinsics (integer pixel centres) of a camera whose projection into the crop
// resized to crop_size × crop_size is u_c = f·x/z + c (continuous crop coordinates, c = crop
// centre offset `crop_cx`, `crop_cy`).
Intrinsics FullImageIntrinsicsFromCrop(double f_crop, double crop_cx, double crop_cy, double crop_size,
                                       const CropBox& box, int full_width, int full_height);

// ---- Projective fit ---------------------------------------------------------------------

// Camera recovered from 3D–2D correspondences by the normalised DLT (Hartley), decomposed as
// P = K [R | t] with det R = +1, positive focal lengths and the points in front (z > 0).
struct DltCamera {
  Mat3d K = Mat3d::Identity();  // may carry a small skew K(0,1)
  Isometry3d camera_from_object = Isometry3d::Identity();
  double rms_px = 0, max_px = 0;  // reprojection residuals of the decomposed camera
};
// `points` N×3 (any frame), `pixels` N×2 (the same convention as the result's K). N ≥ 6,
// non-coplanar. Throws ValueError for degenerate input.
DltCamera FitProjectionDlt(const MatX3d& points, const MatX2d& pixels, const std::string& context);

// ---- Source-file provenance -------------------------------------------------------------

// [{"path": as given, "sha256": ...}, ...] for the files read.
Json SourceFilesJson(const std::vector<fs::path>& files);

// ---- Prediction directory writer -------------------------------------------------------

struct PredictionInfo {
  std::string method;          // "AniMer"
  std::string method_version;  // "" if unknown
  std::string mesh_frame = "camera";  // "camera" | "world"
  bool uses_gt_cameras = false;
  // Format 1.1.0: whether the method used the GT masks / depth; unset = not stated (not written).
  std::optional<bool> uses_gt_masks, uses_gt_depth;
  std::string appearance = "none";  // "renders" | "vertex_colors" | "none"
  std::optional<bool> scale_free;   // written when set
  std::string joint_layout;         // "smal35" when joints are written, else ""
  // Format 1.1.0: false for methods that recover no world placement (single-image methods:
  // their cameras.json poses are identities or the GT's); unset = not written.
  std::optional<bool> places_in_world;
  fs::path dataset;                 // the dataset the prediction was made for ("" = unknown):
                                    //   written as "dataset": {"path", "manifest_sha256"}
  Json options = Json::object();
  // Manifest fields written verbatim (the ORMA identity import carries the source's joint_map,
  // joint_names, trajectory_point, ...); they override the fields above of the same name.
  Json carried = Json::object();
};

// Writes PRED/<seq>/mesh/000000.ply ..., cameras.json, joints.npy and merges PRED/manifest.json.
// An existing manifest must describe the same method, mesh frame and appearance (ValueError
// otherwise: import different methods into different directories). Files are written
// atomically; the sequence folder's old meshes are replaced.
class PredictionWriter {
 public:
  PredictionWriter(fs::path out_dir, PredictionInfo info);
  // All frames of one sequence. `cameras` empty = no cameras.json; `joints` (T×J×3 flattened
  // per frame as J×3 matrices) empty = no joints.npy.
  void WriteSequence(const std::string& seq, const std::vector<Mesh>& meshes, const CameraSequence* cameras,
                     const std::vector<MatX3d>& joints = {});
  const fs::path& out_dir() const { return out_dir_; }

 private:
  fs::path out_dir_;
  PredictionInfo info_;
};

// Throws UsageError when `out` exists and is the folder `input` (an import onto its own source).
void RequireOutputDiffersFromInput(const fs::path& input, const fs::path& out);

// Runs an importer so that its --out folder appears whole or not at all (docs/importers.md
// "Atomic outputs"): `import` gets a copy of `options` whose `out` is a staging folder next to
// `options.out` (starting as a hard-linked copy of an existing output, so sequences merge), and
// the folder replaces `options.out` in one rename only when `import` returns. A failing import
// leaves `options.out` as it was (absent, or the previous prediction / priors directory) and its
// error names `options.out`, not the staging folder. UsageError when --out is --input.
template <class Options>
void ImportAtomically(const Options& options, void (*import)(const Options&)) {
  RequireOutputDiffersFromInput(options.input, options.out);
  WriteDirectoryAtomic(options.out, /*start_from_target=*/true, [&](const fs::path& staging) {
    Options staged = options;
    staged.out = staging;
    import(staged);
  });
}

// Throws UsageError unless `name` is a usable sequence folder name (no '/', not "." / "..").
void CheckSequenceName(const std::string& name);

// The checks of the options every importer shares (--input, --out, --seq when given,
// --width/--height, --first-frame, --num-frames): UsageError naming the option.
void CheckSourceOptions(const fs::path& input, const fs::path& out, const std::string& seq, int width, int height,
                        const FrameMatchOptions& frames);

// ---- Priors manifest ---------------------------------------------------------------------

// Throws ValueError when PRIORS/manifest.json already holds `seq` with another frame count or
// image size (values ≤ 0 are not checked): importers call it before writing any file.
void CheckPriorsCompatible(const fs::path& priors_dir, const std::string& seq, int num_frames, int image_width,
                           int image_height, const std::string& kind);

// Merges one kind's entry into PRIORS/manifest.json (creating it), after checking num_frames
// and image size against what the manifest already holds for the sequence (ValueError on a
// mismatch). `entry` gets "tool" and "options" added. Returns the manifest written.
Json MergePriorsManifest(const fs::path& priors_dir, const std::string& seq, int num_frames, int image_width,
                         int image_height, const std::string& kind, Json entry, const Json& options);

}  // namespace paw4d::io
