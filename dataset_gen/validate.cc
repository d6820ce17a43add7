#include "dataset_gen/validate.h"

#include <algorithm>

#include <fmt/ranges.h>
#include <mutex>
#include <set>

#include <opencv2/core.hpp>
#include <tbb/parallel_for.h>

#include "core/camera.h"
#include "core/errors.h"
#include "core/fs.h"
#include "core/image.h"
#include "core/log.h"
#include "core/mesh.h"
#include "geometry/mesh_checks.h"
#include "core/progress.h"
#include "core/raster.h"
#include "formats/dataset.h"
#include "formats/dataset_layout.h"

namespace paw4d::gen {

void ValidateOptions::Check() const {
  if (dataset.empty()) throw UsageError("", "the DATASET folder is required", "paw4d-gen validate DATASET");
  if (!(min_iou >= 0 && min_iou <= 1)) throw UsageError("", "--min-iou must be in [0, 1]", "");
  if (!(min_iou_real >= 0 && min_iou_real <= 1)) throw UsageError("", "--min-iou-real must be in [0, 1]", "");
  if (!(max_depth_rel_error >= 0)) throw UsageError("", "--max-depth-error must be >= 0", "");
  if (frame_step < 1) throw UsageError("", "--frame-step must be >= 1", "");
}

Json ValidateReport::ToJson() const {
  Json bad = Json::array();
  for (const auto& f : bad_frames)
    bad.push_back(Json{{"sequence", f.sequence},
                       {"frame", f.frame},
                       {"iou", f.iou},
                       {"depth_median_rel_error", f.depth_median_rel},
                       {"problem", f.problem}});
  return Json{{"ok", ok()},
              {"sequences", sequences},
              {"frames_checked", frames_checked},
              {"min_iou", min_iou},
              {"max_depth_median_rel_error", max_depth_median_rel},
              {"gt_meshes_self_intersecting", gt_meshes_self_intersecting},
              {"gt_mesh_self_intersections", gt_mesh_self_intersections},
              {"problems", problems},
              {"bad_frames", bad}};
}

std::string ValidateReport::Text(int max_listed) const {
  std::string s = fmt::format("validate: {} sequences, {} frames checked; worst mask IoU {:.5f}, worst median relative "
                              "depth error {:.2e}\n",
                              sequences, frames_checked, min_iou, max_depth_median_rel);
  s += fmt::format("validate: GT meshes (CGAL): {} of {} checked frames self-intersect ({} face pairs)\n",
                   gt_meshes_self_intersecting, frames_checked, gt_mesh_self_intersections);
  for (size_t i = 0; i < problems.size() && static_cast<int>(i) < max_listed; ++i) s += "  problem: " + problems[i] + "\n";
  if (static_cast<int>(problems.size()) > max_listed) s += fmt::format("  ... {} more problems\n", problems.size() - max_listed);
  for (size_t i = 0; i < bad_frames.size() && static_cast<int>(i) < max_listed; ++i) {
    const auto& f = bad_frames[i];
    s += fmt::format("  bad frame: {} {:06d}: IoU {:.5f}, depth error {:.2e}: {}\n", f.sequence, f.frame, f.iou,
                     f.depth_median_rel, f.problem);
  }
  if (static_cast<int>(bad_frames.size()) > max_listed)
    s += fmt::format("  ... {} more bad frames\n", bad_frames.size() - max_listed);
  s += ok() ? "validate: OK\n" : fmt::format("validate: FAILED ({} problems, {} bad frames)\n", problems.size(), bad_frames.size());
  return s;
}

FrameCheck CompareFrame(const cv::Mat& blender_mask, const cv::Mat& blender_depth, const cv::Mat& raster_mask,
                        const cv::Mat& raster_depth) {
  FrameCheck c;
  if (blender_mask.size() != raster_mask.size() || blender_depth.size() != raster_mask.size()) {
    c.problem = fmt::format("size mismatch: mask {}x{}, depth {}x{}, camera {}x{}", blender_mask.cols, blender_mask.rows,
                            blender_depth.cols, blender_depth.rows, raster_mask.cols, raster_mask.rows);
    return c;
  }
  int inter = 0, uni = 0;
  std::vector<double> rel;
  for (int v = 0; v < raster_mask.rows; ++v)
    for (int u = 0; u < raster_mask.cols; ++u) {
      bool b = blender_mask.at<uint8_t>(v, u) > 0, r = raster_mask.at<uint8_t>(v, u) > 0;
      c.mask_pixels += b;
      inter += b && r;
      uni += b || r;
      if (b && r) {
        double zb = blender_depth.at<float>(v, u), zr = raster_depth.at<float>(v, u);
        if (zr > 0) rel.push_back(std::abs(zb - zr) / zr);
      }
    }
  c.iou = uni > 0 ? static_cast<double>(inter) / uni : 0.0;
  if (c.mask_pixels == 0) c.problem = "Blender mask is empty";
  if (rel.empty()) {
    c.depth_median_rel = 1.0;
    if (c.problem.empty()) c.problem = "masks do not overlap";
  } else {
    auto mid = rel.begin() + static_cast<long>(rel.size() / 2);
    std::nth_element(rel.begin(), mid, rel.end());
    c.depth_median_rel = *mid;
  }
  return c;
}

std::string DepthChannelProblem(const std::vector<std::string>& channels, const std::string& dataset_version) {
  const SemVer v = ParseSemVer(dataset_version);
  const bool legacy = v.major == 1 && v.minor == 0;  // 1.0 datasets name the channel "Z"
  const std::string expected = legacy ? kLegacyDepthExrChannel : kDepthExrChannel;
  if (channels.size() == 1 && channels[0] == expected) return {};
  return fmt::format("depth EXR has channels [{}], expected exactly one channel \"{}\" (dataset format {}{})",
                     fmt::join(channels, ", "), expected, dataset_version,
                     legacy ? "" : "; OpenCV reads only Y/RGB(A) channels of an EXR");
}

namespace {

int CountFiles(const fs::path& dir, const std::string& ext) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return 0;
  return static_cast<int>(ListFiles(dir, {ext}).size());
}

}  // namespace

ValidateReport ValidateDataset(const ValidateOptions& options) {
  options.Check();
  RequireDirectory(options.dataset, "dataset");
  const fs::path manifest_path = options.dataset / "manifest.json";
  if (!fs::exists(manifest_path))
    throw IoError(manifest_path.string(), "missing",
                  "the dataset is not complete: finish paw4d-gen render (finished jobs are skipped on rerun)");
  const formats::DatasetManifest dm = formats::ReadDatasetManifest(options.dataset);
  const Json& manifest = dm.json;
  const std::string dataset_version = dm.format_version;
  ValidateReport report;
  std::mutex mutex;
  auto problem = [&](std::string p) {
    std::lock_guard lock(mutex);
    report.problems.push_back(std::move(p));
  };

  Json files = manifest.value("files", Json::object());
  const std::vector<formats::DatasetSequence>& sequences = dm.sequences;
  if (sequences.empty()) problem("manifest.json lists no sequences");
  if (manifest.contains("num_sequences") && manifest["num_sequences"].get<size_t>() != sequences.size())
    problem(fmt::format("manifest num_sequences {} but {} sequences listed", manifest["num_sequences"].get<size_t>(),
                        sequences.size()));
  for (auto it = files.begin(); it != files.end(); ++it) {
    fs::path p;
    try {
      p = ResolveInside(options.dataset, it.key());
    } catch (const Error& e) {
      problem("manifest file entry " + it.key() + ": " + e.problem());
      continue;
    }
    if (!fs::exists(p))
      problem("missing file " + it.key() + " (listed in manifest.json)");
    else if (options.check_hashes && Sha256File(p) != it.value().get<std::string>())
      problem("SHA-256 mismatch: " + it.key());
  }
  std::set<std::string> wanted(options.sequences.begin(), options.sequences.end());
  std::vector<formats::DatasetSequence> selected;
  for (const auto& s : sequences)
    if (wanted.empty() || wanted.count(s.name)) selected.push_back(s);
  for (const auto& w : wanted)
    if (!dm.Find(w)) problem("sequence " + w + " is not in manifest.json");

  size_t total_frames = 0;
  for (const auto& s : selected) total_frames += s.num_frames;
  Progress progress("validate", total_frames, "frame");
  for (const auto& s : selected) {
    const std::string name = s.name;
    const int n = s.num_frames;
    ++report.sequences;
    fs::path dir;
    try {
      dir = ResolveInside(options.dataset, name);
    } catch (const Error& e) {
      problem("sequence name " + name + ": " + e.problem());
      continue;
    }
    const formats::SequenceLayout seq{dir};
    const fs::path meta_path = seq.Meta();
    if (!fs::exists(meta_path)) {
      problem(name + ": meta.json missing (unfinished job)");
      progress.Advance(n);
      continue;
    }
    formats::SequenceMeta meta;
    try {
      meta = formats::ReadSequenceMeta(dir);
      if (meta.sequence.num_frames != n) problem(name + ": meta.json num_frames differs from manifest.json");
      Json mfiles = JsonGet<Json>(meta.records, "files", meta_path.string());
      for (auto it = mfiles.begin(); it != mfiles.end(); ++it) {
        fs::path p = ResolveInside(dir, it.key());
        if (!fs::exists(p))
          problem(name + ": missing file " + it.key());
        else if (options.check_hashes && Sha256File(p) != it.value().get<std::string>())
          problem(name + ": SHA-256 mismatch: " + it.key());
      }
    } catch (const Error& e) {
      problem(name + ": " + e.OneLine());
      progress.Advance(n);
      continue;
    }
    // Captured (real) sequences, e.g. PFERD: no depth, and the GT mesh is a fit that a real
    // silhouette matches only roughly; frames without a fit are listed and not compared.
    const Json capture = meta.Record("capture");
    const bool real = meta.IsCaptured();
    std::set<int> unfitted;
    for (const auto& f : capture.value("missing_frames", Json::array())) unfitted.insert(f.get<int>());
    namespace layout = formats::layout;
    std::vector<std::pair<std::string, std::string>> per_frame = {{layout::kRgbDir, layout::kRgbExtension},
                                                                  {layout::kMaskDir, layout::kMaskExtension},
                                                                  {layout::kMeshDir, layout::kMeshExtension}};
    if (!real) per_frame.emplace_back(layout::kDepthDir, layout::kDepthExtension);
    for (const auto& [sub, ext] : per_frame) {
      int count = CountFiles(dir / sub, ext);
      if (count != n) problem(fmt::format("{}: {}/ holds {} {} files, expected {}", name, sub, count, ext, n));
    }
    CameraSequence cameras;
    try {
      cameras = ReadCameras(seq.Cameras());
    } catch (const Error& e) {
      problem(name + ": " + e.OneLine());
      progress.Advance(n);
      continue;
    }
    if (static_cast<int>(cameras.frames.size()) != n) {
      problem(fmt::format("{}: cameras.json has {} cameras for {} frames", name, cameras.frames.size(), n));
      progress.Advance(n);
      continue;
    }
    std::vector<FrameCheck> checks(n);
    tbb::parallel_for(0, n, [&](int f) {
      FrameCheck& c = checks[f];
      c.sequence = name;
      c.frame = f;
      if (f % options.frame_step != 0 || unfitted.count(f)) return;
      try {
        const Camera& cam = cameras.frames[f];
        Mesh mesh = ReadMesh(seq.Mesh(f));
        cv::Mat mask = ReadMask(seq.Mask(f));
        RasterOptions ro;
        ro.num_threads = 1;
        RasterResult r = Rasterize(cam, mesh.vertices, mesh.faces, ro);
        if (real) {
          // No depth to compare: the rasterised depth stands in, so only the mask IoU counts.
          FrameCheck cmp = CompareFrame(mask, r.depth, r.Mask(), r.depth);
          c.iou = cmp.iou;
          c.mask_pixels = cmp.mask_pixels;
          c.problem = cmp.problem;
          if (c.problem.empty() && c.iou < options.min_iou_real)
            c.problem = fmt::format("mask IoU {:.5f} < {} (captured sequence)", c.iou, options.min_iou_real);
          progress.Advance();
          return;
        }
        const std::string channel_problem = DepthChannelProblem(ExrChannelNames(seq.Depth(f)), dataset_version);
        cv::Mat depth = ReadExr(seq.Depth(f));
        cv::Mat rgb = ReadImage(seq.Rgb(f));
        FrameCheck cmp = CompareFrame(mask, depth, r.Mask(), r.depth);
        c.iou = cmp.iou;
        c.depth_median_rel = cmp.depth_median_rel;
        c.mask_pixels = cmp.mask_pixels;
        c.problem = cmp.problem;
        if (c.problem.empty()) c.problem = channel_problem;
        const geometry::MeshCheckReport geo = geometry::CheckMeshGeometry(mesh.vertices, mesh.faces);
        c.mesh_closed_manifold = geo.manifold && geo.closed;
        c.mesh_outward = geo.outward;
        c.mesh_self_intersections = geo.self_intersections;
        if (c.problem.empty() && !(geo.closed && geo.outward))
          c.problem = "GT mesh: " + geo.Summary() + " (expected a closed outward manifold)";
        if (rgb.cols != cam.intrinsics.width || rgb.rows != cam.intrinsics.height)
          c.problem = fmt::format("rgb is {}x{}, camera {}x{}", rgb.cols, rgb.rows, cam.intrinsics.width,
                                  cam.intrinsics.height);
        if (c.problem.empty() && c.iou < options.min_iou)
          c.problem = fmt::format("mask IoU {:.5f} < {}", c.iou, options.min_iou);
        if (c.problem.empty() && c.depth_median_rel > options.max_depth_rel_error)
          c.problem = fmt::format("median relative depth error {:.2e} > {:.0e}", c.depth_median_rel,
                                  options.max_depth_rel_error);
      } catch (const Error& e) {
        c.problem = e.OneLine();
      }
      progress.Advance();
    });
    for (const auto& c : checks) {
      if (c.frame % options.frame_step != 0 || unfitted.count(c.frame)) continue;
      ++report.frames_checked;
      report.min_iou = std::min(report.min_iou, c.iou);
      report.max_depth_median_rel = std::max(report.max_depth_median_rel, c.depth_median_rel);
      report.gt_meshes_self_intersecting += c.mesh_self_intersections > 0;
      report.gt_mesh_self_intersections += c.mesh_self_intersections;
      if (!c.problem.empty()) report.bad_frames.push_back(c);
    }
  }
  progress.Finish();
  return report;
}

}  // namespace paw4d::gen
