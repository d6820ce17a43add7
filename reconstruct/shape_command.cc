// `paw4d-recon shape` (see shape_command.h).
#include "reconstruct/shape_command.h"

#include <fmt/format.h>

#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/json_io.h"
#include "core/log.h"
#include "core/mesh.h"
#include "core/option_checks.h"
#include "formats/dataset.h"
#include "formats/dataset_layout.h"
#include "model/model.h"

namespace paw4d::recon {
namespace {

// The shape stage's options that the command's flags set (--max-points, --iterations, --arap-iterations).
ShapeStageOptions StageOptionsOf(const ShapeCommandOptions& o) {
  ShapeStageOptions so;
  so.max_points = o.max_points;
  so.fit.iterations = o.iterations;
  so.arap.iterations = o.arap_iterations;
  so.refine = o.arap_iterations > 0;
  return so;
}

}  // namespace

void ShapeCommandOptions::Check() const {
  if (seq.empty() || !fs::is_directory(seq))
    throw UsageError(seq.string(), "--seq must be an existing sequence folder DATASET/SEQ", "see docs/formats/dataset.md");
  if (out.empty()) throw UsageError("", "--out is required", "give the output directory");
  if (stride < 1) throw UsageError("--stride", "must be >= 1", "");
  if (iterations < 0 || arap_iterations < 0) throw UsageError("--iterations", "iteration counts must be >= 0", "");
  if (max_points < 50) throw UsageError("--max-points", "must be >= 50", "");
  RethrowAsUsage([&] { StageOptionsOf(*this).Check(); });
}

ShapeResult RunShapeCommand(const ShapeCommandOptions& o) {
  o.Check();
  const model::ArticulatedModel model = o.model.empty() ? model::BuildQuadrupedModel() : model::LoadModel(o.model);
  std::string species;
  if (fs::exists(formats::SequenceLayout{o.seq}.Meta())) species = formats::ReadSequenceMeta(o.seq).sequence.species;
  model::ModelParams init = model::ModelParams::Zero(model);
  std::string shape_source;
  init.betas = InitialBetas(model, o.preset, species, Eigen::VectorXd(), &shape_source);

  ShapeStageOptions so = StageOptionsOf(o);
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
    const cv::Mat depth = ReadExr(depth_file);  // channel "Y" (dataset 1.1) or "Z" (1.0)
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

}  // namespace paw4d::recon
