// The toolkit's own readers and writers of the files of a dataset / prediction directory
// (docs/formats/), so that Python code reads exactly what paw4d-eval reads (e.g. depth EXRs
// that OpenCV's imread returns as zeros). Files are read and written with the GIL released.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <map>
#include <optional>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/format_versions.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/raster.h"
#include "core/version.h"
#include "formats/dataset.h"
#include "formats/prediction.h"
#include "python/src/bindings.h"
#include "python/src/convert.h"

namespace paw4d::python {

namespace py = pybind11;

namespace {

using py::arg;
using Release = py::gil_scoped_release;

py::tuple ReadMeshArrays(const fs::path& path) {
  Mesh mesh;
  {
    Release release;
    mesh = ReadMesh(path);
  }
  return py::make_tuple(FromPoints(mesh.vertices), FromFaces(mesh.faces));
}

void WriteMeshArrays(const fs::path& path, const py::handle& vertices, const py::handle& faces,
                     const py::handle& colors) {
  Mesh mesh;
  mesh.vertices = ToPoints(vertices, "vertices");
  mesh.faces = ToFaces(faces, "faces", mesh.vertices.rows());
  if (!colors.is_none()) {
    mesh.colors = ToPoints(colors, "colors");
    if (mesh.colors.rows() != mesh.vertices.rows() || mesh.colors.minCoeff() < 0 || mesh.colors.maxCoeff() > 1)
      throw ValueError("", "colors: expected (V, 3) RGB in [0, 1], one row per vertex", "");
  }
  Release release;
  WriteMesh(path, mesh);
}

py::array ReadImageRgb(const fs::path& path) {
  cv::Mat bgr;
  {
    Release release;
    bgr = ReadImage(path);
  }
  return FromImageBgr(bgr);
}

py::array ReadMaskArray(const fs::path& path) {
  cv::Mat mask;
  {
    Release release;
    mask = ReadMask(path);
  }
  return FromMat(mask);
}

py::array ReadDepthArray(const fs::path& path) {
  cv::Mat depth;
  {
    Release release;
    depth = ReadExr(path);
  }
  return FromMat(depth);
}

void WritePngArray(const fs::path& path, const py::handle& image) {
  const py::array a = py::array::ensure(image);
  cv::Mat bgr;
  if (a && a.ndim() == 3 && a.shape(2) == 4 && a.dtype().kind() == 'u' && a.dtype().itemsize() == 1) {
    const auto c = py::array_t<uint8_t, py::array::c_style>::ensure(a);
    const cv::Mat view(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC4,
                       const_cast<uint8_t*>(c.data()));
    cv::cvtColor(view, bgr, cv::COLOR_RGBA2BGRA);
  } else {
    bgr = ToImage8(image, "image");
  }
  Release release;
  WritePng(path, bgr);
}

cv::Mat ToFloatPlane(const py::handle& object, const std::string& name) {
  const py::array a = py::array::ensure(object);
  if (!a || a.ndim() != 2) throw ValueError("", fmt::format("{}: expected an (H, W) array", name), "");
  const auto f = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
  cv::Mat mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_32FC1);
  std::copy(f.data(), f.data() + f.size(), mat.ptr<float>());
  return mat;
}

void WriteDepthArray(const fs::path& path, const py::handle& depth) {
  const cv::Mat mat = ToFloatPlane(depth, "depth");
  if (!cv::checkRange(mat)) throw ValueError("", "depth: contains NaN or infinity", "use 0 for pixels with no depth");
  Release release;
  WriteExrDepth(path, mat);
}

void WriteExrChannels(const fs::path& path, const py::dict& channels) {
  std::map<std::string, cv::Mat> planes;
  for (const auto& [name, array] : channels) {
    const std::string channel = py::str(name);
    planes[channel] = ToFloatPlane(array, "channel " + channel);
    if (planes[channel].size() != planes.begin()->second.size())
      throw ValueError("", "write_exr: channels differ in size", "pass (H, W) arrays of one size");
  }
  if (planes.empty()) throw ValueError("", "write_exr: no channels", "pass {name: (H, W) array}");
  py::gil_scoped_release release;
  WriteExr(path, planes);
}

py::dict ReadExrChannels(const fs::path& path) {
  std::vector<std::string> names;
  {
    py::gil_scoped_release release;
    names = ExrChannelNames(path);
  }
  py::dict out;
  for (const auto& name : names) {
    cv::Mat plane;
    {
      py::gil_scoped_release release;
      plane = ReadExrChannel(path, name);
    }
    out[py::str(name)] = FromMat(plane);
  }
  return out;
}

Camera CameraFromArrays(const py::handle& K, const py::handle& world_from_camera, int width, int height,
                        const std::string& which) {
  Camera camera;
  camera.intrinsics = Intrinsics::FromK(ToMat3(K, "K" + which), width, height);
  camera.intrinsics.Check("K" + which);
  camera.world_from_camera = ToRigid(world_from_camera, "world_from_camera" + which);
  return camera;
}

py::dict CamerasToArrays(const CameraSequence& cameras, const std::string& file) {
  const auto n = static_cast<py::ssize_t>(cameras.frames.size());
  py::array_t<double> K({n, py::ssize_t{3}, py::ssize_t{3}}), w({n, py::ssize_t{4}, py::ssize_t{4}});
  py::array_t<int32_t> size({n, py::ssize_t{2}});
  for (py::ssize_t t = 0; t < n; ++t) {
    const Camera& c = cameras.frames[t];
    const Mat3d k = c.intrinsics.K();
    const Mat4d m = c.world_from_camera.matrix();
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) K.mutable_at(t, r, col) = k(r, col);
    for (int r = 0; r < 4; ++r)
      for (int col = 0; col < 4; ++col) w.mutable_at(t, r, col) = m(r, col);
    size.mutable_at(t, 0) = c.intrinsics.width;
    size.mutable_at(t, 1) = c.intrinsics.height;
  }
  py::dict d;
  d["K"] = K;
  d["world_from_camera"] = w;
  d["image_size"] = size;
  d["file"] = file;
  return d;
}

py::dict ReadCamerasArrays(const fs::path& path) {
  CameraSequence cameras;
  {
    Release release;
    cameras = ReadCameras(path);
  }
  return CamerasToArrays(cameras, path.string());
}

void WriteCamerasArrays(const fs::path& path, const py::handle& K, const py::handle& world_from_camera, int width,
                        int height) {
  const py::array k = py::array::ensure(K), w = py::array::ensure(world_from_camera);
  if (!k || !w || k.ndim() != 3 || w.ndim() != 3 || k.shape(0) != w.shape(0))
    throw ValueError("", "cameras: K must be (T, 3, 3) and world_from_camera (T, 4, 4) with the same T", "");
  CameraSequence cameras;
  for (py::ssize_t t = 0; t < k.shape(0); ++t)
    cameras.frames.push_back(CameraFromArrays(k[py::int_(t)], w[py::int_(t)], width, height,
                                              fmt::format("[{}]", t)));
  Release release;
  WriteCameras(path, cameras);
}

py::tuple RasterizeArrays(const py::handle& K, const py::handle& world_from_camera, int width, int height,
                          const py::handle& vertices, const py::handle& faces) {
  const Camera camera = CameraFromArrays(K, world_from_camera, width, height, "");
  const MatX3d v = ToPoints(vertices, "vertices");
  const MatX3i f = ToFaces(faces, "faces", v.rows());
  RasterResult r;
  {
    Release release;
    r = Rasterize(camera, v, f);
  }
  return py::make_tuple(FromMat(r.depth), FromMat(r.face_id));
}

py::dict DatasetManifestDict(const fs::path& dataset_dir) {
  formats::DatasetManifest d;
  {
    Release release;
    d = formats::ReadDatasetManifest(dataset_dir);
  }
  py::list sequences;
  for (const auto& s : d.sequences) {
    py::dict e;
    e["name"] = s.name;
    e["species"] = s.species;
    e["camera_mode"] = s.camera_mode;
    e["split"] = s.split;
    e["num_frames"] = s.num_frames;
    e["fps"] = s.fps;
    sequences.append(e);
  }
  py::dict out;
  out["root"] = d.root.string();
  out["sha256"] = d.sha256;
  out["format_version"] = d.format_version;
  out["sequences"] = sequences;
  return out;
}

// DATASET/<seq>/meta.json as JSON text, read and checked by the one meta.json reader
// (formats::ReadSequenceMeta); the file's own format_version is kept.
std::string SequenceMetaText(const fs::path& seq_dir) {
  formats::SequenceMeta meta;
  {
    Release release;
    meta = formats::ReadSequenceMeta(seq_dir);
  }
  Json json = formats::SequenceMetaJson(meta);
  json["format_version"] = meta.format_version;
  return json.dump();
}

Json ParseOptions(const std::string& options_json) {
  try {
    return Json::parse(options_json);
  } catch (const nlohmann::json::exception& e) {
    throw ValueError("", std::string("options: not JSON: ") + e.what(), "");
  }
}

std::string MakeManifestText(const std::string& format, const std::string& version, const std::string& tool,
                             const std::string& options_json) {
  return MakeManifest(format, version, tool, ParseOptions(options_json)).dump();
}

// PRED/manifest.json text from paw4d.PredictionWriter's fields, by the one prediction manifest
// writer of the C++ tools (formats::PredictionManifestJson); None = not written.
std::string PredictionManifestText(const std::string& tool, const std::string& options_json, const std::string& method,
                                   const std::string& method_version, const std::string& mesh_frame,
                                   bool uses_gt_cameras, std::optional<bool> uses_gt_masks,
                                   std::optional<bool> uses_gt_depth, std::optional<bool> places_in_world,
                                   const std::string& dataset_path, const std::string& dataset_sha256,
                                   const std::string& appearance, std::optional<bool> scale_free,
                                   const std::string& vertex_correspondence, const std::string& joint_layout,
                                   const std::vector<std::pair<int, int>>& joint_map,
                                   const std::string& trajectory_point, const std::vector<std::string>& sequences) {
  formats::PredictionManifestFields f;
  f.method = method;
  f.method_version = method_version;
  f.mesh_frame = mesh_frame;
  f.uses_gt_cameras = uses_gt_cameras;
  f.uses_gt_masks = uses_gt_masks;
  f.uses_gt_depth = uses_gt_depth;
  f.places_in_world = places_in_world;
  f.dataset_path = dataset_path;
  f.dataset_sha256 = dataset_sha256;
  f.appearance = appearance;
  f.scale_free = scale_free;
  f.vertex_correspondence = vertex_correspondence;
  f.joint_layout = joint_layout;
  f.joint_map = joint_map;
  f.trajectory_point = trajectory_point;
  f.sequences = sequences;
  return formats::PredictionManifestJson(tool, ParseOptions(options_json), f).dump();
}

}  // namespace

void RegisterIo(py::module_& m) {
  m.attr("__version__") = ToolkitVersion();
  m.attr("git_hash") = GitHash();
  py::dict versions;  // the formats --version prints
  for (const FormatVersion& f : FormatVersions()) versions[f.key] = f.version;
  m.attr("format_versions") = versions;

  m.def("read_mesh", &ReadMeshArrays, arg("path"),
        "Reads a mesh (.ply .obj .off .glb .gltf .fbx) as the evaluator does: returns (vertices (V, 3) float64 in\n"
        "the file's units (metres), faces (F, 3) int32 0-based). Polygons are fan-triangulated.");
  m.def("write_mesh", &WriteMeshArrays, arg("path"), arg("vertices"), arg("faces"), arg("colors") = py::none(),
        "Writes a mesh by extension (.ply: binary little-endian float32, .obj), atomically. vertices (V, 3) metres,\n"
        "faces (F, 3) 0-based ints, colors optional (V, 3) RGB in [0, 1].");
  m.def("read_image", &ReadImageRgb, arg("path"),
        "Reads a PNG/JPEG as stored: (H, W, 3) RGB / (H, W, 4) RGBA / (H, W) grey, H x W pixels, values uint8 "
        "0..255 (or uint16 for 16-bit files).");
  m.def("read_mask", &ReadMaskArray, arg("path"),
        "Reads a mask PNG: (H, W) uint8, one value per pixel in {0, 255} (255 = animal; other values thresholded\n"
        "at 128).");
  m.def("read_depth", &ReadDepthArray, arg("path"),
        "Reads a depth EXR with the toolkit's reader (every channel layout the generator writes): (H, W) float32,\n"
        "planar camera z in metres, 0 = no surface.");
  m.def("write_png", &WritePngArray, arg("path"), arg("image"),
        "Writes a uint8 (H, W, 3) RGB, (H, W, 4) RGBA or (H, W) grey image of H x W pixels (values 0..255) as PNG,\n"
        "atomically.");
  m.def("write_depth", &WriteDepthArray, arg("path"), arg("depth"),
        "Writes (H, W) planar depth in metres (float32, 0 = no surface) as a one-channel EXR, atomically.");
  m.def("read_exr", &ReadExrChannels, arg("path"),
        "Reads every channel of an EXR file: dict channel name -> (H, W) float32 (half and uint channels converted).");
  m.def("write_exr", &WriteExrChannels, arg("path"), arg("channels"),
        "Writes float32 channels {name: (H, W) array} (one size, H x W pixels; values in the caller's units, e.g.\n"
        "metres for depth) as a ZIP-compressed EXR, atomically.");
  m.def("read_cameras", &ReadCamerasArrays, arg("path"),
        "Reads cameras.json (docs/formats/cameras.md): dict with K (T, 3, 3) float64 [px], world_from_camera\n"
        "(T, 4, 4) float64 (camera-to-world, OpenCV axes x right y down z forward, metres), image_size (T, 2)\n"
        "int32 (width, height) [px], file.");
  m.def("write_cameras", &WriteCamerasArrays, arg("path"), arg("K"), arg("world_from_camera"), arg("width"),
        arg("height"),
        "Writes cameras.json from K (T, 3, 3) [px] and world_from_camera (T, 4, 4) (rigid, metres, OpenCV axes)\n"
        "for images of width x height pixels, atomically.");
  m.def("rasterize", &RasterizeArrays, arg("K"), arg("world_from_camera"), arg("width"), arg("height"),
        arg("vertices"), arg("faces"),
        "Renders a mesh given in world coordinates (metres) with the toolkit's CPU rasteriser (pixel centres at\n"
        "integer coordinates, as the evaluator renders predictions). Returns (depth (H, W) float32 planar z in\n"
        "metres, 0 = background; face_id (H, W) int32, -1 = background).");
  m.def("_read_dataset_manifest", &DatasetManifestDict, arg("dataset_dir"));
  m.def("_read_sequence_meta", &SequenceMetaText, arg("seq_dir"));
  m.def("_make_manifest", &MakeManifestText, arg("format"), arg("format_version"), arg("tool"), arg("options_json"));
  m.def("_prediction_manifest", &PredictionManifestText, arg("tool"), arg("options_json"), arg("method"),
        arg("method_version"), arg("mesh_frame"), arg("uses_gt_cameras"), arg("uses_gt_masks"), arg("uses_gt_depth"),
        arg("places_in_world"), arg("dataset_path"), arg("dataset_sha256"), arg("appearance"), arg("scale_free"),
        arg("vertex_correspondence"), arg("joint_layout"), arg("joint_map"), arg("trajectory_point"),
        arg("sequences"));
}

}  // namespace paw4d::python
