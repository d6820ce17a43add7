// `paw4d-recon shape` (see shape_command.h).
#include "reconstruct/shape_command.h"

#include <memory>

#include <fmt/format.h>

#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/mesh.h"
#include "model/model.h"

namespace paw4d::recon {

ShapeResult RunShapeCommand(const ShapeCommandOptions& o) {
  if (o.seq.empty() || !fs::is_directory(o.seq))
    throw UsageError(o.seq.string(), "--seq must be an existing sequence folder DATASET/SEQ", "see docs/formats/dataset.md");
  if (o.out.empty()) throw UsageError("", "--out is required", "give the output directory");
  const model::ArticulatedModel model = o.model.empty() ? model::BuildQuadrupedModel() : model::LoadModel(o.model);
  std::string species;
  if (fs::exists(o.seq / "meta.json")) species = ReadJson(o.seq / "meta.json").value("species", std::string());
  model::ModelParams init = model::ModelParams::Zero(model);
  std::string shape_source = "model mean";
  if (o.preset == "auto") {
    if (model.presets.count(species)) init.betas = model.presets.at(species), shape_source = "preset " + species;
  } else if (o.preset != "mean") {
    init.betas = model.Preset(o.preset), shape_source = "preset " + o.preset;
  }

  ShapeStageOptions so;
  so.max_points = o.max_points;
  so.fit.iterations = o.iterations;
  so.arap.iterations = o.arap_iterations;
  so.refine = o.arap_iterations > 0;
  ShapeResult r;
  Json source;
  if (!o.reference_mesh.empty()) {
    const Mesh mesh = ReadMesh(o.reference_mesh);
    so.align_scale = true;  // imported meshes are scale-free
    source = {{"kind", "reference_mesh"}, {"file", o.reference_mesh.string()}};
    // Initial placement: mean pose, model centroid on the reference centroid (the multi-start
    // alignment chooses the heading).
    const MatX3d v0 = model::Forward(model, init).vertices;
    init.translation = (mesh.vertices.colwise().mean() - v0.colwise().mean()).transpose();
    r = RunShapeStage(model, init, mesh.vertices, so);
  } else {
    const CameraSequence cams = ReadCameras(o.seq / "cameras.json");
    const int n = static_cast<int>(cams.frames.size());
    if (n == 0) throw FormatError((o.seq / "cameras.json").string(), "no cameras", "regenerate the sequence");
    int frame = o.frame;
    if (frame < 0) {
      std::vector<cv::Mat> masks;
      for (int t = 0; t < n; ++t) masks.push_back(ReadMask(o.seq / "mask" / FrameFileName(t, ".png")));
      frame = ChooseReferenceFrame(masks);
    }
    if (frame >= n)
      throw UsageError("--frame", fmt::format("frame {} is outside [0, {})", frame, n), "pick an existing frame");
    const fs::path depth_file = o.seq / "depth" / FrameFileName(frame, ".exr");
    const cv::Mat depth = ReadExrChannel(depth_file, "Z");
    const cv::Mat mask = ReadMask(o.seq / "mask" / FrameFileName(frame, ".png"));
    source = {{"kind", "depth"}, {"frame", frame}, {"file", depth_file.string()}, {"stride", o.stride}};
    r = RunShapeStageOnDepth(model, init.betas, depth, mask, cams.frames[frame], o.stride, so, depth_file.string());
  }
  r.report["reference"] = source;
  r.report["initial_shape"] = shape_source;
  r.report["sequence"] = o.seq.filename().string();
  WriteShapeResult(o.out, r);
  Mesh refined;  // the refined mesh in the reference geometry's frame (world for depth)
  refined.vertices = r.refined_vertices;
  refined.faces = model.faces;
  WritePly(o.out / "refined.ply", refined);
  LogInfo("wrote {} and {}", (o.out / "shape.npz").string(), (o.out / "shape_report.json").string());
  return r;
}

void AddShapeCommand(CLI::App& app) {
  auto opts = std::make_shared<ShapeCommandOptions>();
  CLI::App* cmd = app.add_subcommand("shape", "Instance-specific shape stage: fit betas and per-vertex offsets to a reference frame's depth or a reference mesh (docs/reconstruction.md, 'Shape stage').");
  cmd->add_option("--seq", opts->seq, "sequence folder DATASET/SEQ (cameras.json, mask/, depth/, meta.json)")->required();
  cmd->add_option("--out", opts->out, "output directory for shape.npz and shape_report.json")->required();
  cmd->add_option("--reference-mesh", opts->reference_mesh, "imported reference mesh (.ply/.obj/.glb, scale-free; docs/formats/priors.md); default: back-projected depth of the reference frame");
  cmd->add_option("--model", opts->model, "articulated model .npz (docs/formats/model.md); default: the built-in quadruped");
  cmd->add_option("--preset", opts->preset, "initial shape: a preset name of the model, 'auto' (species of meta.json) or 'mean'")->default_val("auto");
  cmd->add_option("--frame", opts->frame, "reference frame (0-based); -1 = first frame with the mask away from the border and a large area")->default_val(-1);
  cmd->add_option("--stride", opts->stride, "pixel stride of the depth back-projection (>= 1)")->default_val(2)->check(CLI::PositiveNumber);
  cmd->add_option("--iterations", opts->iterations, "model-fit Adam iterations (>= 0)")->default_val(200)->check(CLI::NonNegativeNumber);
  cmd->add_option("--arap-iterations", opts->arap_iterations, "ARAP local-global iterations (0 = no vertex refinement)")->default_val(15)->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-points", opts->max_points, "reference points used (evenly subsampled, >= 50)")->default_val(4000)->check(CLI::Range(50, 1000000));
  cmd->callback([opts]() { RunShapeCommand(*opts); });
}

}  // namespace paw4d::recon
