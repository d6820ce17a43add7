#include "formats/prediction.h"

#include <set>

#include "core/errors.h"
#include "core/image.h"
#include "core/limits.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/version.h"
#include "formats/dataset_layout.h"
#include "formats/manifest_file.h"

namespace paw4d::formats {

namespace {

const std::vector<std::string> kMeshExtensions = {".ply", ".obj", ".off", ".glb", ".gltf", ".fbx"};

std::string OneOf(const Json& json, const char* key, const std::vector<std::string>& allowed, const std::string& file,
                  std::optional<std::string> fallback = std::nullopt) {
  if (!json.contains(key)) {
    if (fallback) return *fallback;
    ThrowJsonKeyError(file, key, "missing");
  }
  const std::string value = JsonGet<std::string>(json, key, file);
  for (const auto& a : allowed)
    if (value == a) return value;
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
  throw FormatError(file, fmt::format("\"{}\" is \"{}\"", key, value), "allowed values: " + list);
}

}  // namespace

PredictionManifest ReadPredictionManifest(const fs::path& pred_dir) {
  return ReadPredictionManifest(pred_dir, layout::kManifestFile);
}

PredictionManifest ReadPredictionManifest(const fs::path& pred_dir, const std::string& manifest_name) {
  RequireDirectory(pred_dir, "prediction directory");
  ManifestFile f = ReadManifestFile(ResolveInside(pred_dir, manifest_name), "prediction manifest", kPredictionFormat,
                                    kPredictionFormatVersion);
  const std::string& file = f.file;
  PredictionManifest m;
  m.root = pred_dir;
  m.sha256 = f.sha256;
  m.format_version = f.format_version;
  m.json = std::move(f.json);
  m.method = JsonGet<std::string>(m.json, "method", file);
  if (m.method.empty()) throw FormatError(file, "\"method\" is empty", "name the method that made the predictions");
  m.method_version = m.json.contains("method_version") ? JsonGet<std::string>(m.json, "method_version", file) : "";
  m.mesh_frame = OneOf(m.json, "mesh_frame", {"world", "camera"}, file);
  m.uses_gt_cameras = JsonGet<bool>(m.json, "uses_gt_cameras", file);
  m.appearance = OneOf(m.json, "appearance", {"renders", "vertex_colors", "none"}, file);
  m.scale_free = m.json.contains("scale_free") ? JsonGet<bool>(m.json, "scale_free", file) : m.mesh_frame == "camera";
  m.vertex_correspondence = OneOf(m.json, "vertex_correspondence", {"none", "gt"}, file, "none");
  if (m.json.contains("joint_layout")) m.joint_layout = OneOf(m.json, "joint_layout", {"smal35", "custom"}, file);
  if (m.json.contains("joint_map")) {
    const Json& map = m.json["joint_map"];
    if (!map.is_array()) ThrowJsonKeyError(file, "joint_map", "must be a list of [pred_index, gt_index] pairs");
    for (const Json& pair : map) {
      if (!pair.is_array() || pair.size() != 2 || !pair[0].is_number_integer() || !pair[1].is_number_integer() ||
          !JsonIntegerFits<int>(pair[0]) || !JsonIntegerFits<int>(pair[1]) || pair[0].get<int>() < 0 ||
          pair[1].get<int>() < 0)
        ThrowJsonKeyError(file, "joint_map", "every entry must be [pred_index, gt_index] with indices >= 0");
      m.joint_map.emplace_back(pair[0].get<int>(), pair[1].get<int>());
    }
  }
  if (m.joint_layout == "custom" && m.joint_map.empty())
    ThrowJsonKeyError(file, "joint_map", "required (non-empty) when joint_layout is \"custom\"");
  m.trajectory_point = OneOf(m.json, "trajectory_point", {"root_joint", "centroid"}, file, "root_joint");
  // Format 1.1.0 fields; each is optional so that 1.0.0 manifests keep their meaning.
  auto optional_bool = [&](const char* key) -> std::optional<bool> {
    if (!m.json.contains(key) || m.json[key].is_null()) return std::nullopt;
    return JsonGet<bool>(m.json, key, file);
  };
  m.places_in_world = optional_bool("places_in_world");
  m.uses_gt_masks = optional_bool("uses_gt_masks");
  m.uses_gt_depth = optional_bool("uses_gt_depth");
  if (m.json.contains("dataset") && !m.json["dataset"].is_null()) {
    const Json& d = m.json["dataset"];
    if (!d.is_object()) ThrowJsonKeyError(file, "dataset", "must be {\"path\": ..., \"manifest_sha256\": ...}");
    m.dataset_path = JsonGet<std::string>(d, "path", file);
    m.dataset_sha256 = d.contains("manifest_sha256") ? JsonGet<std::string>(d, "manifest_sha256", file) : "";
    if (m.dataset_path.empty()) ThrowJsonKeyError(file, "dataset.path", "is empty");
  }
  return m;
}

namespace {

void RequireAllowed(const char* key, const std::string& value, std::initializer_list<const char*> allowed) {
  for (const char* a : allowed)
    if (value == a) return;
  throw InternalError("", fmt::format("prediction manifest: \"{}\" = \"{}\" is not a value of the format", key, value));
}

}  // namespace

void RecordDataset(const fs::path& dataset_dir, PredictionManifestFields* fields) {
  fields->dataset_path = fs::absolute(dataset_dir).lexically_normal();
  const fs::path manifest = dataset_dir / layout::kManifestFile;
  fields->dataset_sha256 = fs::is_regular_file(manifest) ? Sha256File(manifest) : std::string();
}

Json PredictionManifestJson(std::string_view tool, const Json& options, const PredictionManifestFields& f) {
  RequireAllowed("mesh_frame", f.mesh_frame, {"world", "camera"});
  RequireAllowed("appearance", f.appearance, {"renders", "vertex_colors", "none"});
  if (!f.vertex_correspondence.empty()) RequireAllowed("vertex_correspondence", f.vertex_correspondence, {"none", "gt"});
  if (!f.joint_layout.empty()) RequireAllowed("joint_layout", f.joint_layout, {"smal35", "custom"});
  if (!f.trajectory_point.empty()) RequireAllowed("trajectory_point", f.trajectory_point, {"root_joint", "centroid"});
  if (f.method.empty()) throw InternalError("", "prediction manifest: empty method name");

  Json m = MakeManifest(kPredictionFormat, kPredictionFormatVersion, tool, options);
  m["method"] = f.method;
  m["method_version"] = f.method_version;
  m["mesh_frame"] = f.mesh_frame;
  m["uses_gt_cameras"] = f.uses_gt_cameras;
  if (f.uses_gt_masks) m["uses_gt_masks"] = *f.uses_gt_masks;
  if (f.uses_gt_depth) m["uses_gt_depth"] = *f.uses_gt_depth;
  if (f.places_in_world) m["places_in_world"] = *f.places_in_world;
  if (!f.dataset_path.empty()) {
    m["dataset"] = {{"path", f.dataset_path.string()}};
    if (!f.dataset_sha256.empty()) m["dataset"]["manifest_sha256"] = f.dataset_sha256;
  }
  m["appearance"] = f.appearance;
  if (f.scale_free) m["scale_free"] = *f.scale_free;
  if (!f.vertex_correspondence.empty()) m["vertex_correspondence"] = f.vertex_correspondence;
  if (!f.joint_layout.empty()) m["joint_layout"] = f.joint_layout;
  if (!f.joint_names.empty()) m["joint_names"] = f.joint_names;
  if (!f.joint_map.empty()) {
    Json pairs = Json::array();
    for (auto [pred, gt] : f.joint_map) pairs.push_back({pred, gt});
    m["joint_map"] = pairs;
  }
  if (!f.trajectory_point.empty()) m["trajectory_point"] = f.trajectory_point;
  m["sequences"] = f.sequences;
  for (const auto& [key, value] : f.extra.items()) m[key] = value;
  return m;
}

void WritePredictionManifest(const fs::path& pred_dir, std::string_view tool, const Json& options,
                             const PredictionManifestFields& fields) {
  WriteJson(pred_dir / layout::kManifestFile, PredictionManifestJson(tool, options, fields));
}


Camera EvaluationCamera(const Camera& gt_camera, const std::string& mesh_frame, const Camera* own_camera) {
  if (mesh_frame == "camera") {
    Camera camera = gt_camera;
    if (own_camera) camera.intrinsics = own_camera->intrinsics;
    camera.world_from_camera = Isometry3d::Identity();
    return camera;
  }
  return own_camera ? *own_camera : gt_camera;
}

std::optional<fs::path> FindPredictionFile(const fs::path& pred_dir, const std::string& relative) {
  const fs::path path = ResolveInside(pred_dir, relative);
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  if (!fs::is_regular_file(path, ec))
    throw IoError(path.string(), "is not a regular file", "replace it with the file the format describes");
  return path;
}

void RequireOwnCamerasWhereNeeded(const PredictionManifest& manifest, const std::string& sequence) {
  if (manifest.mesh_frame != "world" || manifest.uses_gt_cameras) return;
  if (FindPredictionFile(manifest.root, sequence + "/" + layout::kCamerasFile)) return;
  throw FormatError((manifest.root / sequence / layout::kCamerasFile).string(),
                    "missing: a world-frame prediction with uses_gt_cameras false must ship the cameras it used",
                    "write the method's per-frame cameras there (docs/formats/prediction.md), or set "
                    "uses_gt_cameras true if it used the dataset's cameras");
}

std::optional<fs::path> FindPredictionMesh(const fs::path& pred_dir, const std::string& sequence, int frame) {
  std::optional<fs::path> found;
  for (const auto& ext : kMeshExtensions) {
    auto p = FindPredictionFile(pred_dir, sequence + "/" + layout::kMeshDir + "/" + FrameFileName(frame, ext));
    if (!p) continue;
    if (found)
      throw FormatError(p->string(), fmt::format("frame {} has meshes {} and {}", frame, found->filename().string(),
                                                 p->filename().string()),
                        "keep exactly one mesh file per frame");
    found = p;
  }
  return found;
}

std::vector<std::string> CheckPrediction(const fs::path& pred_dir, const std::optional<fs::path>& dataset_dir, Split split) {
  std::vector<std::string> problems;
  auto guard = [&](const std::function<void()>& body) {
    try {
      body();
    } catch (const Error& e) {
      problems.push_back(e.OneLine());
    } catch (const std::exception& e) {
      problems.push_back(e.what());
    }
  };
  PredictionManifest manifest;
  bool ok = false;
  guard([&] {
    manifest = ReadPredictionManifest(pred_dir);
    ok = true;
  });
  if (!ok) return problems;

  // Sequences: folders of PRED, or the dataset's sequences.
  std::vector<std::pair<std::string, int>> sequences;  // name, expected frames (-1 unknown)
  std::optional<DatasetManifest> dataset;
  if (dataset_dir) guard([&] { dataset = ReadDatasetManifest(*dataset_dir); });
  if (dataset) {
    for (const auto& s : dataset->sequences) {
      std::error_code ec;
      if (fs::is_directory(pred_dir / s.name, ec)) sequences.emplace_back(s.name, s.num_frames);
    }
    if (sequences.empty()) problems.push_back(pred_dir.string() + ": no folder matches a dataset sequence name");
    // Coverage of the split: a missing sequence is a problem (paw4d-eval would refuse it too).
    for (const auto& s : dataset->InSplit(split)) {
      std::error_code ec;
      if (!fs::is_directory(pred_dir / s.name, ec))
        problems.push_back(fmt::format("{}: sequence '{}' of the dataset's '{}' split has no folder", pred_dir.string(),
                                       s.name, SplitName(split)));
    }
  } else {
    for (const auto& entry : fs::directory_iterator(pred_dir))
      if (entry.is_directory()) sequences.emplace_back(entry.path().filename().string(), -1);
    std::sort(sequences.begin(), sequences.end());
  }
  if (manifest.json.contains("sequences") && manifest.json["sequences"].is_array()) {
    std::set<std::string> listed;
    for (const auto& s : manifest.json["sequences"])
      if (s.is_string()) listed.insert(s.get<std::string>());
    for (const auto& [name, n] : sequences)
      if (!listed.count(name)) problems.push_back(fmt::format("{}: folder '{}' is not in \"sequences\"", (pred_dir / layout::kManifestFile).string(), name));
  }
  for (const auto& [name, expected] : sequences) {
    guard([&, name = name, expected = expected] {
      const fs::path mesh_dir = ResolveInside(pred_dir, name + "/" + layout::kMeshDir);
      RequireDirectory(mesh_dir, "mesh folder");
      const auto files = ListFiles(mesh_dir, kMeshExtensions);
      const int count = static_cast<int>(files.size());
      const int frames = expected >= 0 ? expected : count;
      if (expected >= 0 && count != expected)
        problems.push_back(fmt::format("{}: {} mesh files, the dataset has {} frames", mesh_dir.string(), count, expected));
      for (int t = 0; t < frames; ++t) {
        guard([&] {
          auto p = FindPredictionMesh(pred_dir, name, t);
          if (!p) {
            problems.push_back(fmt::format("{}: frame {} has no mesh ({})", mesh_dir.string(), t, FrameFileName(t, ".ply")));
            return;
          }
          const Mesh mesh = ReadMesh(*p);
          if (manifest.appearance == "vertex_colors" && mesh.colors.rows() != mesh.vertices.rows())
            problems.push_back(p->string() + ": appearance is vertex_colors but the mesh has no vertex colours");
        });
      }
      guard([&] { RequireOwnCamerasWhereNeeded(manifest, name); });
      if (auto cams = FindPredictionFile(pred_dir, name + "/" + layout::kCamerasFile)) {
        const CameraSequence c = ReadCameras(*cams);
        if (static_cast<int>(c.frames.size()) != frames)
          problems.push_back(fmt::format("{}: {} cameras for {} frames", cams->string(), c.frames.size(), frames));
      }
      for (const char* what : {layout::kJointsFile, layout::kTrajectoryFile}) {
        if (auto p = FindPredictionFile(pred_dir, name + "/" + what)) {
          const NpyArray a = ReadNpy(*p);
          const bool joints = std::string(what) == layout::kJointsFile;
          if ((joints && (a.ndim() != 3 || a.shape[2] != 3)) || (!joints && (a.ndim() != 2 || a.shape[1] != 3)) ||
              a.shape[0] != frames)
            problems.push_back(fmt::format("{}: shape ({}) does not match {} for {} frames", p->string(),
                                           fmt::join(a.shape, ", "), joints ? "(T, J, 3)" : "(T, 3)", frames));
        }
      }
      if (manifest.appearance == "renders") {
        for (int t = 0; t < frames; ++t) {
          auto p = FindPredictionFile(pred_dir,
                                      name + "/" + layout::kRenderDir + "/" + FrameFileName(t, layout::kRenderExtension));
          if (!p) {
            problems.push_back(fmt::format("{}/render: frame {} has no render (appearance is \"renders\")",
                                           (pred_dir / name).string(), t));
            continue;
          }
          if (dataset_dir) {
            const cv::Mat r = ReadImage(*p);
            const cv::Mat g = ReadImage(SequenceAt(*dataset_dir, name).Rgb(t));
            if (r.size() != g.size())
              problems.push_back(fmt::format("{}: {}x{} render for a {}x{} dataset frame", p->string(), r.cols, r.rows,
                                             g.cols, g.rows));
          }
        }
      }
    });
  }
  return problems;
}

}  // namespace paw4d::formats
