#pragma once
// What `paw4d-recon run` derives from one reference frame before the motion stage
// (docs/reconstruction.md, "Reference stage"): the instance-specific shape (shape_stage.h) and
// the features baked on the model for L_RSC (rsc.h).
//
// Reference geometry, in order of preference: the priors' reference mesh (e.g. Hunyuan3D,
// scale-free, with vertex colours; its metric scale then comes from a sim3 alignment of the
// fitted shape onto the reference frame's depth, or stays the model's own without depth) or the
// back-projected depth of the reference frame (the dataset's or the priors'). RSC features:
// per-frame descriptors are the built-in dense descriptor of each RGB frame at the fitting
// resolution; the vertices' features are baked from the reference frame with the model placed
// by the shape stage on that frame's depth (one real view), or, for a coloured reference mesh,
// from `bake_views` renders of it transferred to the model by nearest neighbour.
#include <memory>

#include "core/json_io.h"
#include "core/mesh.h"
#include "model/model.h"
#include "reconstruct/fitter.h"
#include "reconstruct/sequence_inputs.h"
#include "reconstruct/rsc.h"
#include "reconstruct/shape_stage.h"

namespace paw4d::recon {

struct ReferenceStageOptions {
  bool use_shape = true;     // fix betas + offsets from the shape stage (false: keep `betas`)
  bool use_rsc = true;       // bake features and build the L_RSC inputs
  int frame = -1;            // reference frame; -1 = ChooseReferenceFrame
  int stride = 1;            // depth back-projection stride at the fitting resolution
  int rsc_vertices = 400;    // sparse baked vertices kept for L_RSC
  int bake_views = 8;        // renders of a reference mesh (azimuths around it, 20° elevation)
  bool use_reference_mesh = true;  // use the priors' reference_mesh when there is one
  RscOptions rsc;
  double imported_tau = 0.005;  // τ with imported (smooth) feature maps: 0.02 biases their soft targets
  ShapeStageOptions shape;
  void Check() const;  // ValueError naming the field (also rsc's and shape's)
};

struct ReferenceStageResult {
  int frame = -1;                    // reference frame used (-1 when none)
  bool has_shape = false;            // betas / offsets / scale come from the shape stage
  Eigen::VectorXd betas;             // B (the input betas when !has_shape)
  MatX3d offsets;                    // V×3 rest-frame offsets or empty
  double scale = 1.0;                // model scale for the motion stage
  std::shared_ptr<const RscInput> rsc;  // null when RSC is off or impossible
  bool rsc_baked_on_frame = false;   // features baked from the reference frame (depth path)
  Json report = Json::object();      // what was done, with timings and Chamfer figures
};

// `betas` is the initial (preset) shape. Gives a warning and falls back (no shape / no RSC) when
// the inputs lack what a step needs (no depth and no reference mesh).
ReferenceStageResult RunReferenceStage(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                       const SequenceInputs& in, const ReferenceStageOptions& options);

// Feature baking from a coloured reference mesh (paper, "Feature baking"): `views` renders of
// the mesh (unlit vertex colours, linear RGB → sRGB, over grey) from azimuths evenly around its
// centroid at 20° elevation, each `intrinsics`-sized, framed to fit; the built-in descriptor of each
// render is back-projected onto the visible mesh vertices and averaged (FeatureBaker); each model
// vertex (`model_vertices`, aligned to the mesh: same frame and units) then takes the feature
// of its nearest seen mesh vertex when that is within `max_distance` (mesh units). Returns at most
// `max_vertices` model vertices.
FeatureBaker::Result BakeFromReferenceMesh(const Mesh& mesh, const MatX3d& model_vertices, const Intrinsics& intrinsics,
                                           int views, double max_distance, int max_vertices);

// Features of `rsc` baked again from reference frame `frame` with the model posed by `params`
// (world frame; `fit` gives the model, betas, scale, offsets and the frame's camera): after a
// first fit the frame's pose is better than the shape stage's placement. Same sparse budget.
std::shared_ptr<const RscInput> RebakeRscOnFrame(const RscInput& rsc, const SequenceFitInput& fit, int frame,
                                                 const FrameParams& params, int max_vertices);

// The built-in descriptor of every frame of `in` at its fitting resolution (RGB resized with
// area averaging), frames in parallel.
std::vector<DescriptorImage> ComputeFrameDescriptors(const SequenceInputs& in);

}  // namespace paw4d::recon
