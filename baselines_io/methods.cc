#include "baselines_io/methods.h"

#include <cmath>

#include <fmt/format.h>

#include "core/errors.h"
#include "core/log.h"
#include "core/npy.h"
#include "core/progress.h"
#include "core/version.h"
#include "formats/prediction.h"
#include "model/model.h"

namespace paw4d::io {

namespace {

// Frame count and image size from the options and the dataset; `seq_info` keeps the GT cameras.
struct Context {
  SequenceInfo info;
  FrameMatchOptions frames;
  int width = 0, height = 0;
};

Context MakeContext(const ImportOptions& o) {
  o.Check();  // the method's checks (virtual)
  CheckSequenceName(o.seq);
  Context c;
  c.frames = o.frames;
  if (!o.dataset.empty()) {
    c.info = ReadSequenceInfo(o.dataset, o.seq);
    if (c.frames.num_frames < 0) c.frames.num_frames = c.info.num_frames;
    else if (c.frames.num_frames != c.info.num_frames)
      throw UsageError("", fmt::format("--num-frames {} but the dataset's {} has {} frames", c.frames.num_frames, o.seq,
                                       c.info.num_frames));
    c.width = c.info.width;
    c.height = c.info.height;
  }
  if (o.width > 0 || o.height > 0) {
    if (o.width <= 0 || o.height <= 0) throw UsageError("", "give both --width and --height");
    if (c.width > 0 && (c.width != o.width || c.height != o.height))
      throw UsageError("", fmt::format("--width/--height {}x{} differ from the dataset's {}x{}", o.width, o.height,
                                       c.width, c.height));
    c.width = o.width;
    c.height = o.height;
  }
  if (o.gt_placement && !c.info.cameras)
    throw UsageError("", "--gt-placement needs --dataset with the sequence's cameras.json");
  return c;
}

void RequireImageSize(const Context& c, const std::string& method) {
  if (c.width <= 0 || c.height <= 0)
    throw UsageError("", fmt::format("{} import needs the full image size", method),
                     "pass --dataset DIR or --width W --height H");
}

Json BaseOptionsJson(const ImportOptions& o, const std::string& kind) {
  Json j;
  j["importer"] = kind;
  j["input"] = o.input.string();
  j["seq"] = o.seq;
  if (!o.dataset.empty()) j["dataset"] = o.dataset.string();
  if (o.width) j["width"] = o.width;
  if (o.height) j["height"] = o.height;
  if (!o.frames.pattern.empty()) {
    j["pattern"] = o.frames.pattern;
    j["first_frame"] = o.frames.first_frame;
  }
  if (o.frames.num_frames >= 0) j["num_frames"] = o.frames.num_frames;
  j["gt_placement"] = o.gt_placement;
  return j;
}

// Writes a camera-frame prediction: meshes in each frame's OpenCV camera, cameras with the
// given intrinsics and identity (or GT) world_from_camera.
void WriteCameraFrame(const ImportOptions& o, const Context& c, const std::string& default_name, Json options,
                      std::vector<Mesh>& meshes, const std::vector<Intrinsics>& intrinsics,
                      const std::vector<MatX3d>& joints, const std::vector<fs::path>& sources) {
  CameraSequence cams;
  for (size_t f = 0; f < meshes.size(); ++f) {
    Camera cam;
    cam.intrinsics = intrinsics[f];
    cam.intrinsics.Check(fmt::format("{} frame {}", o.seq, f));
    if (o.gt_placement) cam.world_from_camera = c.info.cameras->frames.at(f).world_from_camera;
    cams.frames.push_back(cam);
  }
  if (c.info.cameras && static_cast<int>(meshes.size()) != c.info.num_frames)
    throw ValueError(o.input.string(), fmt::format("{} frames imported, the dataset has {}", meshes.size(), c.info.num_frames));
  PredictionInfo info;
  info.method = o.method_name.empty() ? default_name : o.method_name;
  info.method_version = o.method_version;
  info.mesh_frame = "camera";
  info.uses_gt_cameras = o.gt_placement;
  info.appearance = "none";
  info.scale_free = true;
  info.places_in_world = false;  // single-image methods recover no world placement
  info.dataset = o.dataset;
  if (!joints.empty() && joints[0].rows() == model::kSmalNumJoints) info.joint_layout = "smal35";
  options["num_source_files"] = sources.size();
  info.options = options;
  PredictionWriter writer(o.out, info);
  std::vector<MatX3d> js = joints;
  if (!joints.empty() && joints[0].rows() != model::kSmalNumJoints) js.clear();
  writer.WriteSequence(o.seq, meshes, &cams, js);
}

Mesh TransformMesh(Mesh mesh, const Mat3d& R, const Vec3d& t) {
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    Vec3d v = mesh.vertices.row(i).transpose();
    mesh.vertices.row(i) = (R * v + t).transpose();
  }
  if (mesh.normals.rows() == mesh.vertices.rows()) {
    for (int i = 0; i < mesh.normals.rows(); ++i) mesh.normals.row(i) = (R * Vec3d(mesh.normals.row(i).transpose())).transpose();
  }
  return mesh;
}

const NpyArray& Member(const NpzArchive& npz, const std::string& key, const fs::path& file,
                       const std::string& hint = "see docs/importers.md for the keys the dump needs") {
  auto it = npz.find(key);
  if (it == npz.end()) {
    std::string keys;
    for (const auto& [k, v] : npz) keys += (keys.empty() ? "" : ", ") + k;
    throw FormatError(file.string(), fmt::format("no member '{}' (members: {})", key, keys), hint);
  }
  return it->second;
}

std::vector<double> Values(const NpzArchive& npz, const std::string& key, const fs::path& file, int64_t expected_size) {
  const NpyArray& a = Member(npz, key, file);
  if (expected_size >= 0 && a.size() != expected_size)
    throw FormatError(file.string(), fmt::format("member '{}' has {} values, expected {}", key, a.size(), expected_size));
  std::vector<double> v = a.ToDoubles();
  for (double x : v)
    if (!std::isfinite(x)) throw ValueError(file.string(), fmt::format("member '{}' has a non-finite value", key));
  return v;
}

std::vector<Mat3d> RotationsFrom(const std::vector<double>& v, const fs::path& file, const std::string& key) {
  std::vector<Mat3d> out;
  for (size_t k = 0; k + 9 <= v.size(); k += 9) {
    Mat3d R;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R(r, c) = v[k + 3 * r + c];
    if ((R.transpose() * R - Mat3d::Identity()).norm() > 1e-3 || R.determinant() < 0)
      throw ValueError(file.string(), fmt::format("'{}' entry {} is not a rotation matrix", key, k / 9),
                       "dump rotation matrices (AniMer's pred_smal_params), not axis-angle or 6D");
    out.push_back(R);
  }
  return out;
}

}  // namespace

// ---- AniMer ------------------------------------------------------------------------------

AnimerFrame ReadAnimerFrame(const fs::path& npz_path) {
  NpzArchive npz = ReadNpz(npz_path);
  AnimerFrame frame;
  std::vector<Mat3d> rots;
  if (npz.count("global_orient")) {
    auto g = RotationsFrom(Values(npz, "global_orient", npz_path, 9), npz_path, "global_orient");
    auto p = Values(npz, "pose", npz_path, -1);
    if (p.size() % 9 != 0) throw FormatError(npz_path.string(), "member 'pose' is not a stack of 3x3 matrices");
    auto pr = RotationsFrom(p, npz_path, "pose");
    rots = g;
    rots.insert(rots.end(), pr.begin(), pr.end());
  } else {
    auto p = Values(npz, "pose", npz_path, -1);
    if (p.size() % 9 != 0) throw FormatError(npz_path.string(), "member 'pose' is not a stack of 3x3 matrices");
    rots = RotationsFrom(p, npz_path, "pose");  // (35,3,3): global orientation first
  }
  if (rots.size() != static_cast<size_t>(model::kSmalNumJoints))
    throw FormatError(npz_path.string(),
                      fmt::format("{} joint rotations (global_orient + pose), expected {}", rots.size(), model::kSmalNumJoints),
                      "AniMer dumps global_orient (1,3,3) and pose (34,3,3)");
  frame.rotations = rots;
  auto betas = Values(npz, "betas", npz_path, -1);
  frame.betas = Eigen::Map<Eigen::VectorXd>(betas.data(), static_cast<Eigen::Index>(betas.size()));
  auto cam = Values(npz, "pred_cam", npz_path, 3);
  frame.pred_cam = Vec3d(cam[0], cam[1], cam[2]);
  auto bc = Values(npz, "box_center", npz_path, 2);
  frame.box_center = Vec2d(bc[0], bc[1]);
  frame.box_size = Values(npz, "box_size", npz_path, 1)[0];
  if (!(frame.box_size > 0)) throw ValueError(npz_path.string(), "box_size must be positive");
  if (!(frame.pred_cam[0] > 0))
    throw ValueError(npz_path.string(), fmt::format("pred_cam scale s = {} must be positive", frame.pred_cam[0]));
  if (npz.count("img_size")) {
    auto sz = Values(npz, "img_size", npz_path, 2);
    for (double v : sz)  // rounded to int below: a size outside int would convert out of range
      if (!(v >= 1 && v <= 1e6))
        throw ValueError(npz_path.string(), fmt::format("img_size {}x{} is not an image size in pixels", sz[0], sz[1]));
    frame.img_width = static_cast<int>(std::lround(sz[0]));
    frame.img_height = static_cast<int>(std::lround(sz[1]));
  }
  return frame;
}

Vec3d AnimerFullCameraTranslation(const AnimerFrame& fr, int W, int H, double crop_focal, double crop_size,
                                  Intrinsics* intrinsics) {
  const double f = crop_focal / crop_size * std::max(W, H);
  const double s = fr.pred_cam[0], tx = fr.pred_cam[1], ty = fr.pred_cam[2];
  const double bs = fr.box_size * s;
  Vec3d t(tx + 2 * (fr.box_center.x() - W / 2.0) / bs, ty + 2 * (fr.box_center.y() - H / 2.0) / bs, 2 * f / bs);
  if (intrinsics) {
    // Principal point W/2, H/2 in continuous coordinates = (W-1)/2, (H-1)/2 at pixel centres.
    *intrinsics = Intrinsics{f, f, CornerToCentre(W / 2.0), CornerToCentre(H / 2.0), W, H};
  }
  return t;
}

// ---- Option checks (UsageError naming the option) --------------------------------------------
namespace {
void RequirePositive(double value, const char* option) {
  if (!(value > 0) || !std::isfinite(value)) throw UsageError(option, "must be a positive number", "");
}
}  // namespace

void ImportOptions::Check() const { CheckSourceOptions(input, out, seq, width, height, frames); }

void AnimerOptions::Check() const {
  ImportOptions::Check();
  if (detection < 0) throw UsageError("--detection", "must be >= 0", "");
  if (!(focal_length >= 0) || !std::isfinite(focal_length))
    throw UsageError("--focal-length", "must be >= 0 (0 = 1000/256 x the longer image side)", "");
  RequirePositive(crop_focal, "--crop-focal");
  RequirePositive(crop_size, "--crop-size");
}

void GenzooOptions::Check() const {
  ImportOptions::Check();
  if (input_size < 0) throw UsageError("--input-size", "must be >= 0 (0 = estimated)", "");
  RequirePositive(ortho_distance_ratio, "--ortho-distance-ratio");
}

void FaunaOptions::Check() const {
  ImportOptions::Check();
  if (!(fov_deg > 0 && fov_deg < 180)) throw UsageError("--fov-deg", "must be in (0, 180) degrees", "");
  if (!std::isfinite(cam_z_offset)) throw UsageError("--cam-z-offset", "must be finite", "");
  RequirePositive(crop_size, "--crop-size");
}

void FourDFaunaOptions::Check() const {
  ImportOptions::Check();
  RequirePositive(max_fit_error_px, "--max-fit-error");
}

void ImportAnimer(const AnimerOptions& o) {
  Context c = MakeContext(o);
  const std::string name = o.plus ? "AniMer+" : "AniMer";
  Json options = BaseOptionsJson(o, o.plus ? "animer-plus" : "animer");
  std::vector<Mesh> meshes;
  std::vector<Intrinsics> intrinsics;
  std::vector<MatX3d> joints;
  std::vector<fs::path> files;
  if (o.model.empty()) {
    RequireImageSize(c, name);
    files = MatchFrameFiles(o.input, fmt::format(".*_{}\\.obj", o.detection), c.frames, name + " OBJ");
    double f = o.focal_length > 0 ? o.focal_length : 1000.0 / 256.0 * std::max(c.width, c.height);
    options["mode"] = "obj";
    options["detection"] = o.detection;
    options["focal_length"] = f;
    Progress progress("import " + name, files.size(), "frame");
    for (const auto& file : files) {
      meshes.push_back(TransformMesh(ReadMesh(file), OpenCvFromOpenGlCamera(), Vec3d::Zero()));
      intrinsics.push_back(Intrinsics{f, f, CornerToCentre(c.width / 2.0), CornerToCentre(c.height / 2.0), c.width, c.height});
      progress.Advance();
    }
  } else {
    model::ArticulatedModel model = model::LoadModel(o.model);
    if (model.num_joints() != model::kSmalNumJoints)
      throw ValueError(o.model.string(), fmt::format("model has {} joints; AniMer poses the 35-joint SMAL", model.num_joints()),
                       "convert my_smpl_00781_4_all.pkl (AniMer's SMAL) with scripts/convert_smal_pkl.py");
    files = MatchFrameFiles(o.input, ".*\\.npz", c.frames, name + " parameter dump");
    options["mode"] = "parameters";
    options["model"] = o.model.string();
    options["crop_focal"] = o.crop_focal;
    options["crop_size"] = o.crop_size;
    Progress progress("import " + name, files.size(), "frame");
    for (const auto& file : files) {
      AnimerFrame fr = ReadAnimerFrame(file);
      int W = c.width, H = c.height;
      if (fr.img_width > 0) {
        if (W > 0 && (W != fr.img_width || H != fr.img_height))
          throw ValueError(file.string(), fmt::format("img_size {}x{} differs from the image size {}x{}", fr.img_width,
                                                      fr.img_height, W, H));
        W = fr.img_width;
        H = fr.img_height;
      }
      if (W <= 0) RequireImageSize(c, name);
      if (fr.betas.size() > model.num_betas())
        throw ValueError(file.string(), fmt::format("{} betas, the model has {}", fr.betas.size(), model.num_betas()),
                         "use the SMAL file AniMer was trained with");
      model::ModelParams params = model::ModelParams::Zero(model);
      params.betas = fr.betas;
      for (int k = 0; k < model::kSmalNumJoints; ++k) params.pose.row(k) = model::MatrixToAxisAngle(fr.rotations[k]).transpose();
      Intrinsics K;
      params.translation = AnimerFullCameraTranslation(fr, W, H, o.crop_focal, o.crop_size, &K);
      model::ModelOutput out = model::Forward(model, params);
      Mesh mesh;
      mesh.vertices = out.vertices;
      mesh.faces = model.faces;
      meshes.push_back(std::move(mesh));
      joints.push_back(out.joints);
      intrinsics.push_back(K);
      progress.Advance();
    }
  }
  WriteCameraFrame(o, c, name, options, meshes, intrinsics, joints, files);
}

// ---- GenZoo ------------------------------------------------------------------------------

std::vector<CropBox> ReadCropBoxes(const fs::path& path, int num_frames, int* full_width, int* full_height) {
  std::vector<std::vector<double>> rows;
  if (fs::is_directory(path)) {
    FrameMatchOptions fm;
    fm.num_frames = num_frames;
    for (const auto& f : MatchFrameFiles(path, ".*_box\\.txt", fm, "crop box")) {
      auto r = ReadNumberRows(f, -1);
      if (r.size() != 1) throw FormatError(f.string(), fmt::format("{} rows, expected one box", r.size()));
      rows.push_back(r[0]);
    }
  } else {
    rows = ReadNumberRows(path, -1);
    if (num_frames >= 0 && static_cast<int>(rows.size()) != num_frames)
      throw ValueError(path.string(), fmt::format("{} crop boxes for {} frames", rows.size(), num_frames),
                       "one row per frame: x0 y0 w h");
  }
  std::vector<CropBox> boxes;
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    CropBox b;
    if (r.size() == 4) {
      b = {r[0], r[1], r[2], r[3]};
    } else if (r.size() >= 7) {
      b = {r[1], r[2], r[3], r[4]};
      int fw = static_cast<int>(std::lround(r[5])), fh = static_cast<int>(std::lround(r[6]));
      if (full_width) {
        if (*full_width > 0 && (*full_width != fw || *full_height != fh))
          throw ValueError(path.string(), fmt::format("box {} says the full frame is {}x{}, expected {}x{}", i, fw, fh,
                                                      *full_width, *full_height));
        *full_width = fw;
        *full_height = fh;
      }
    } else {
      throw FormatError(path.string(), fmt::format("box {} has {} numbers", i, r.size()),
                        "expected 'x0 y0 w h' or 3D-Fauna's 'frame x0 y0 w h full_w full_h sharpness'");
    }
    if (!(b.w > 0 && b.h > 0)) throw ValueError(path.string(), fmt::format("box {} has a non-positive size", i));
    boxes.push_back(b);
  }
  return boxes;
}

void ImportGenzoo(const GenzooOptions& o) {
  Context c = MakeContext(o);
  fs::path data_dir = fs::is_directory(o.input / "data") ? o.input / "data" : o.input;
  fs::path obj_dir = fs::is_directory(o.input / "obj") ? o.input / "obj" : data_dir;
  std::vector<fs::path> files = MatchFrameFiles(data_dir, ".*\\.npz", c.frames, "GenZoo npz");
  const int T = static_cast<int>(files.size());
  int fw = c.width, fh = c.height;
  std::vector<CropBox> boxes;
  if (!o.boxes.empty()) boxes = ReadCropBoxes(o.boxes, T, &fw, &fh);
  std::optional<model::ArticulatedModel> model;
  if (!o.model.empty()) model = model::LoadModel(o.model);
  Json options = BaseOptionsJson(o, "genzoo");
  options["ortho_distance_ratio"] = o.ortho_distance_ratio;
  if (!o.boxes.empty()) options["boxes"] = o.boxes.string();
  std::vector<Mesh> meshes;
  std::vector<Intrinsics> intrinsics;
  std::vector<fs::path> sources;
  Progress progress("import GenZoo", T, "frame");
  for (int f = 0; f < T; ++f) {
    const fs::path& file = files[f];
    sources.push_back(file);
    NpzArchive npz = ReadNpz(file);
    const NpyArray& va = Member(npz, "vertices_3d", file);
    if (va.ndim() != 2 || va.shape[1] != 3) throw FormatError(file.string(), "vertices_3d must be (V, 3)");
    MatX3d V = va.ToMatrix(file.string());
    const double s = Values(npz, "scale", file, 1)[0], tx = Values(npz, "tx", file, 1)[0], ty = Values(npz, "ty", file, 1)[0];
    if (!(s > 0)) throw ValueError(file.string(), fmt::format("scale = {} must be positive", s));
    // Input size S: from vertices_2d = (s·X + t + 0.5)·S when present (least squares).
    double S = o.input_size;
    if (npz.count("vertices_2d")) {
      MatXd v2 = npz.at("vertices_2d").ToMatrix(file.string());
      if (v2.rows() != V.rows() || v2.cols() != 2) throw FormatError(file.string(), "vertices_2d must be (V, 2) like vertices_3d");
      double num = 0, den = 0;
      for (int i = 0; i < V.rows(); ++i) {
        double ax = s * V(i, 0) + tx + 0.5, ay = s * V(i, 1) + ty + 0.5;
        num += ax * v2(i, 0) + ay * v2(i, 1);
        den += ax * ax + ay * ay;
      }
      double est = num / den;
      double worst = 0;
      for (int i = 0; i < V.rows(); ++i)
        worst = std::max(worst, std::hypot((s * V(i, 0) + tx + 0.5) * est - v2(i, 0), (s * V(i, 1) + ty + 0.5) * est - v2(i, 1)));
      if (worst > 1e-2 * est + 0.5)
        throw ValueError(file.string(),
                         fmt::format("vertices_2d do not follow u = (s*X + tx + 0.5)*S for any S (worst {:.2f} px)", worst),
                         "this is not a GenZoo orthographic output, or scale/tx/ty belong to another image");
      if (S > 0 && std::abs(est - S) > 1e-3 * S)
        throw ValueError(file.string(), fmt::format("--input-size {} but vertices_2d imply {:.2f}", S, est));
      S = est;
    }
    if (!(S > 0)) {
      if (!boxes.empty()) S = boxes[f].w;
      else if (c.width > 0) S = c.width;
      else throw UsageError("", "GenZoo input size unknown", "pass --input-size, --boxes or --width/--height");
    }
    // GenZoo's input image: the crop box (or the full frame, when known) resized to S pixels
    // wide. Its network sees the centred square of side max(width, height) of that image, zero
    // padded (inference_genzoo.py: bbox = whole image; vitdet_dataset.py /
    // generate_image_patch_cv2_resize), so s, tx, ty are relative to that square. GenZoo's own
    // vertices_2d scale by the image width alone, which is the same only for square inputs.
    const bool full_known = fw > 0 && fh > 0;
    CropBox box = !boxes.empty() ? boxes[f] : full_known ? CropBox{0, 0, double(fw), double(fh)} : CropBox{0, 0, S, S};
    int W = fw > 0 ? fw : static_cast<int>(std::lround(S)), H = fh > 0 ? fh : static_cast<int>(std::lround(S));
    const double k = box.w / S;                       // full-image pixels per input pixel
    const double in_h = box.h / k, side = std::max(S, in_h);  // input height, network square (input px)
    const CropBox square{box.x0 + k * (S - side) / 2, box.y0 + k * (in_h - side) / 2, k * side, k * side};
    // Faces.
    Mesh mesh;
    fs::path obj = obj_dir / (file.stem().string() + ".obj");
    if (fs::exists(obj)) {
      Mesh m = ReadMesh(obj);
      if (m.num_vertices() != V.rows())
        throw FormatError(obj.string(), fmt::format("{} vertices, the npz has {}", m.num_vertices(), V.rows()));
      mesh.faces = m.faces;
      sources.push_back(obj);
    } else if (model) {
      if (model->num_vertices() != V.rows())
        throw ValueError(o.model.string(), fmt::format("model has {} vertices, the npz {}", model->num_vertices(), V.rows()));
      mesh.faces = model->faces;
    } else {
      throw IoError(obj.string(), "no OBJ next to the GenZoo npz, and no --model for the faces",
                    "keep GenZoo's output/obj folder or pass --model smal_plus.npz");
    }
    // Far perspective camera: X' = X + tx/s, Y' = Y + ty/s, Z' = Z + D, f = s·B·D gives
    // u = f·X'/Z' + B/2 → (s·X + tx + 0.5)·B as Z/D → 0 in the network square of side B.
    Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
    double diag = (hi - lo).norm();
    if (!(diag > 0)) throw ValueError(file.string(), "vertices_3d are all equal");
    double D = o.ortho_distance_ratio * diag;
    mesh.vertices = V;
    for (int i = 0; i < V.rows(); ++i) {
      mesh.vertices(i, 0) += tx / s;
      mesh.vertices(i, 1) += ty / s;
      mesh.vertices(i, 2) += D;
    }
    double fcrop = s * side * D;
    intrinsics.push_back(FullImageIntrinsicsFromCrop(fcrop, side / 2, side / 2, side, square, W, H));
    meshes.push_back(std::move(mesh));
    progress.Advance();
  }
  Context cc = c;
  WriteCameraFrame(o, cc, "GenZoo", options, meshes, intrinsics, {}, sources);
}

// ---- 3D-Fauna ----------------------------------------------------------------------------

void Import3dFauna(const FaunaOptions& o) {
  Context c = MakeContext(o);
  std::vector<fs::path> files = MatchFrameFiles(o.input, ".*_mesh\\.obj", c.frames, "3D-Fauna mesh");
  const int T = static_cast<int>(files.size());
  int fw = c.width, fh = c.height;
  std::vector<CropBox> boxes;
  if (!o.boxes.empty()) boxes = ReadCropBoxes(o.boxes, T, &fw, &fh);
  if (fw <= 0 || fh <= 0)
    throw UsageError("", "3D-Fauna import needs the full image size",
                     "pass --dataset, --width/--height, or --boxes with 3D-Fauna's box files (they hold it)");
  Json options = BaseOptionsJson(o, "3dfauna");
  options["fov_deg"] = o.fov_deg;
  options["cam_z_offset"] = o.cam_z_offset;
  options["crop_size"] = o.crop_size;
  if (!o.boxes.empty()) options["boxes"] = o.boxes.string();
  const double S = o.crop_size;
  const double f_crop = S / 2 / std::tan(o.fov_deg * M_PI / 360.0);
  std::vector<Mesh> meshes;
  std::vector<Intrinsics> intrinsics;
  std::vector<fs::path> sources;
  Progress progress("import 3D-Fauna", T, "frame");
  for (int f = 0; f < T; ++f) {
    fs::path pose_file = SiblingWithSuffix(files[f], "_mesh.obj", "_pose.txt");
    auto pose = ReadNumbers(pose_file);
    if (pose.size() != 12)
      throw FormatError(pose_file.string(), fmt::format("{} numbers, expected 12 (3x3 rotation + translation)", pose.size()));
    Mat3d R;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) R(k, r) = pose[3 * r + k];  // R = reshape(pose[0:9], 3, 3)ᵀ
    if ((R.transpose() * R - Mat3d::Identity()).norm() > 1e-3 || R.determinant() < 0)
      throw ValueError(pose_file.string(), "the first 9 numbers are not a rotation matrix");
    Vec3d t(pose[9], pose[10], pose[11] - o.cam_z_offset);
    // OpenGL camera (w2c = [R | t]) → OpenCV camera: x_cv = diag(1,-1,-1)·x_gl.
    Mat3d G = OpenCvFromOpenGlCamera();
    Mesh mesh = TransformMesh(ReadMesh(files[f]), G * R, G * t);
    CropBox box = boxes.empty() ? CropBox{0, 0, static_cast<double>(fw), static_cast<double>(fh)} : boxes[f];
    intrinsics.push_back(FullImageIntrinsicsFromCrop(f_crop, S / 2, S / 2, S, box, fw, fh));
    meshes.push_back(std::move(mesh));
    sources.push_back(files[f]);
    sources.push_back(pose_file);
    progress.Advance();
  }
  WriteCameraFrame(o, c, "3D-Fauna", options, meshes, intrinsics, {}, sources);
}

// ---- 4D-Fauna ----------------------------------------------------------------------------

void Import4dFauna(const FourDFaunaOptions& o) {
  Context c = MakeContext(o);
  std::vector<fs::path> files = MatchFrameFiles(o.input, ".*_mesh_4dfauna\\.obj", c.frames, "4D-Fauna mesh");
  const int T = static_cast<int>(files.size());
  Json options = BaseOptionsJson(o, "4dfauna");
  options["max_fit_error_px"] = o.max_fit_error_px;
  fs::path meta_dir = o.metadata_dir.empty() ? o.input : o.metadata_dir;
  std::vector<Mesh> meshes;
  std::vector<Intrinsics> intrinsics;
  std::vector<fs::path> sources;
  double worst_rms = 0;
  Progress progress("import 4D-Fauna", T, "frame");
  for (int f = 0; f < T; ++f) {
    fs::path aux = SiblingWithSuffix(files[f], "_mesh_4dfauna.obj", "_eval_aux_4dfauna.txt");
    std::string id = files[f].filename().string();
    id = id.substr(0, id.size() - std::string("_mesh_4dfauna.obj").size());
    fs::path meta = meta_dir / (id + "_metadata.json");
    Mesh mesh = ReadMesh(files[f]);
    auto rows = ReadNumberRows(aux, -1);
    if (static_cast<int>(rows.size()) != mesh.num_vertices())
      throw FormatError(aux.string(), fmt::format("{} rows for {} mesh vertices", rows.size(), mesh.num_vertices()),
                        "eval_aux holds one row per vertex, in the mesh's vertex order");
    if (!rows.empty() && rows[0].size() < 2) throw FormatError(aux.string(), "rows need at least NDC x and y");
    Json mj = ReadJson(meta);
    auto xyxy = JsonGet<std::vector<double>>(mj, "crop_box_xyxy", meta.string());
    if (xyxy.size() != 4 || !(xyxy[2] > xyxy[0]) || !(xyxy[3] > xyxy[1]))
      throw ValueError(meta.string(), "crop_box_xyxy must be [x0, y0, x1, y1] with x1 > x0, y1 > y0");
    // frame_size_wh: the frame the crop box refers to. Without --width/--height/--dataset it is
    // the image size; otherwise a different size rescales the box to the image.
    if (mj.contains("frame_size_wh")) {
      auto wh = JsonGet<std::vector<double>>(mj, "frame_size_wh", meta.string());
      if (wh.size() != 2 || !(wh[0] > 0) || !(wh[1] > 0)) throw ValueError(meta.string(), "frame_size_wh must be [w, h] > 0");
      if (c.width <= 0) {
        c.width = static_cast<int>(std::lround(wh[0]));
        c.height = static_cast<int>(std::lround(wh[1]));
      } else if (std::abs(wh[0] - c.width) > 0.5 || std::abs(wh[1] - c.height) > 0.5) {
        const double sx = c.width / wh[0], sy = c.height / wh[1];
        xyxy = {xyxy[0] * sx, xyxy[1] * sy, xyxy[2] * sx, xyxy[3] * sy};
        if (f == 0) LogInfo("4D-Fauna: crop boxes rescaled from {}x{} to {}x{}", wh[0], wh[1], c.width, c.height);
      }
    }
    RequireImageSize(c, "4D-Fauna");
    // NDC (y down) → continuous full-image pixels → toolkit pixel centres.
    MatX2d px(rows.size(), 2);
    for (size_t i = 0; i < rows.size(); ++i) {
      px(i, 0) = CornerToCentre(xyxy[0] + (rows[i][0] + 1) / 2 * (xyxy[2] - xyxy[0]));
      px(i, 1) = CornerToCentre(xyxy[1] + (rows[i][1] + 1) / 2 * (xyxy[3] - xyxy[1]));
    }
    DltCamera cam = FitProjectionDlt(mesh.vertices, px, aux.string());
    if (cam.rms_px > o.max_fit_error_px)
      throw ValueError(aux.string(),
                       fmt::format("the fitted camera reprojects with RMS {:.3f} px (max {:.3f}), above --max-fit-error {}",
                                   cam.rms_px, cam.max_px, o.max_fit_error_px),
                       "check that the NDC file belongs to this mesh and the crop box to this frame");
    if (std::abs(cam.K(0, 1)) > 1e-3 * cam.K(0, 0))
      LogWarning("{}: fitted camera has skew {:.4g} (dropped)", aux.string(), cam.K(0, 1));
    worst_rms = std::max(worst_rms, cam.rms_px);
    intrinsics.push_back(Intrinsics{cam.K(0, 0), cam.K(1, 1), cam.K(0, 2), cam.K(1, 2), c.width, c.height});
    meshes.push_back(TransformMesh(mesh, cam.camera_from_object.linear(), cam.camera_from_object.translation()));
    sources.insert(sources.end(), {files[f], aux, meta});
    progress.Advance();
  }
  options["worst_fit_rms_px"] = worst_rms;
  WriteCameraFrame(o, c, "4D-Fauna", options, meshes, intrinsics, {}, sources);
}

// ---- ORMA --------------------------------------------------------------------------------

void ImportOrma(const ImportOptions& o) {
  o.Check();
  fs::path manifest_path = o.input / "manifest.json";
  // The one prediction reader: format, version, required keys and allowed values checked.
  const Json manifest = formats::ReadPredictionManifest(o.input).json;
  std::vector<std::string> seqs;
  if (!o.seq.empty()) {
    CheckSequenceName(o.seq);
    seqs.push_back(o.seq);
  } else {
    for (const auto& e : fs::directory_iterator(o.input))
      if (e.is_directory() && fs::is_directory(e.path() / "mesh")) seqs.push_back(e.path().filename().string());
    std::sort(seqs.begin(), seqs.end());
  }
  if (seqs.empty()) throw ValueError(o.input.string(), "no sequence folders with a mesh/ folder");
  if (fs::exists(o.out) && fs::equivalent(fs::absolute(o.out), fs::absolute(o.input)))
    throw UsageError("", "--out must differ from --input for an identity import");
  PredictionInfo info;
  info.method = o.method_name.empty() ? manifest["method"].get<std::string>() : o.method_name;
  info.method_version = manifest.value("method_version", std::string());
  if (!o.method_version.empty()) info.method_version = o.method_version;
  info.mesh_frame = manifest["mesh_frame"].get<std::string>();
  info.uses_gt_cameras = manifest["uses_gt_cameras"].get<bool>();
  info.appearance = manifest["appearance"].get<std::string>();
  if (manifest.contains("scale_free")) info.scale_free = manifest["scale_free"].get<bool>();
  // The source's format 1.1 flags travel unchanged (absent or null = not stated, kept so).
  auto optional_flag = [&](const char* key) -> std::optional<bool> {
    if (!manifest.contains(key) || manifest[key].is_null()) return std::nullopt;
    if (!manifest[key].is_boolean())
      throw FormatError(manifest_path.string(), fmt::format("'{}' is {}, expected true, false or null", key, manifest[key].dump()),
                        "see docs/formats/prediction.md");
    return manifest[key].get<bool>();
  };
  info.places_in_world = optional_flag("places_in_world");
  info.uses_gt_masks = optional_flag("uses_gt_masks");
  info.uses_gt_depth = optional_flag("uses_gt_depth");
  info.dataset = o.dataset;
  info.joint_layout = manifest.value("joint_layout", std::string());
  // What the joints and the trajectory mean travels with them (joint_layout "custom" is invalid
  // without its joint_map); the dataset the source was made for, unless --dataset names one.
  for (const char* key : {"joint_map", "joint_names", "joint_map_source", "joint_source", "trajectory_point",
                          "trajectory_source", "vertex_correspondence"})
    if (manifest.contains(key)) info.carried[key] = manifest[key];
  if (o.dataset.empty() && manifest.contains("dataset")) info.carried["dataset"] = manifest["dataset"];
  Json options = BaseOptionsJson(o, "orma");
  options["source_manifest_sha256"] = Sha256File(manifest_path);
  options["source_options"] = manifest.value("options", Json::object());
  info.options = options;
  PredictionWriter writer(o.out, info);
  for (const auto& seq : seqs) {
    fs::path src = ResolveInside(o.input, seq);
    FrameMatchOptions fm = o.frames;
    if (!o.dataset.empty()) fm.num_frames = ReadSequenceInfo(o.dataset, seq).num_frames;
    fm.pattern = "(\\d{6})\\.(ply|obj|off|glb|gltf|fbx)";
    auto files = MatchFrameFiles(src / "mesh", "", fm, seq + " mesh");
    std::vector<Mesh> meshes;
    for (const auto& f : files) meshes.push_back(ReadMesh(f));
    std::optional<CameraSequence> cams;
    if (fs::exists(src / "cameras.json")) {
      cams = ReadCameras(src / "cameras.json");
      if (cams->frames.size() != meshes.size())
        throw FormatError((src / "cameras.json").string(), fmt::format("{} cameras for {} meshes", cams->frames.size(), meshes.size()));
    }
    std::vector<MatX3d> joints;
    if (fs::exists(src / "joints.npy")) {
      NpyArray a = ReadNpy(src / "joints.npy");
      if (a.ndim() != 3 || a.shape[0] != static_cast<int64_t>(meshes.size()) || a.shape[2] != 3)
        throw FormatError((src / "joints.npy").string(), "joints.npy must be (T, J, 3) with T = number of meshes");
      auto v = a.ToDoubles();
      const int J = static_cast<int>(a.shape[1]);
      for (size_t t = 0; t < meshes.size(); ++t) {
        MatX3d j(J, 3);
        for (int r = 0; r < J; ++r)
          for (int k = 0; k < 3; ++k) j(r, k) = v[(t * J + r) * 3 + k];
        joints.push_back(j);
      }
    }
    writer.WriteSequence(seq, meshes, cams ? &*cams : nullptr, joints);
    // Optional per-sequence files copied as they are.
    if (fs::exists(src / "trajectory.npy")) WriteNpy(o.out / seq / "trajectory.npy", ReadNpy(src / "trajectory.npy"));
    if (fs::is_directory(src / "render"))
      for (const auto& png : ListFiles(src / "render", {".png"}))
        WriteFileAtomic(o.out / seq / "render" / png.filename(), ReadFileBytes(png));
  }
}

}  // namespace paw4d::io
