#pragma once
// ORMA instance-specific shape stage (docs/reconstruction.md, "Shape stage"; issue 8).
//
// 1. Reference geometry: the back-projected depth of one reference frame (a partial point
//    cloud in the world frame, metres) or an imported reference mesh (scale-free).
// 2. Multi-start similarity ICP of the posed initial model onto the reference geometry
//    (geometry::AlignSimilarityIcp: 24 cube rotations incl. head↔tail flips, ranked by the
//    symmetric mean distance), folded exactly into the model's global orientation,
//    translation and scale.
// 3. Model fit: betas, pose, translation and scale by Adam on a bidirectional trimmed Chamfer
//    (exact gradients through model::Backward) plus Gaussian priors on betas and on the pose
//    change.
// 4. Vertex refinement: local–global ARAP with a soft data term (closest target points),
//    (L + λI) factorised once with Eigen SimplicialLDLT; the result is stored as per-vertex
//    offsets in the model's rest frame (exact inverse of the per-vertex LBS linear part).
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "core/types.h"
#include "model/model.h"

namespace paw4d::geometry {
class KdTree3;
}

namespace paw4d::recon {

// ---- Reference geometry ------------------------------------------------------------------
// World points (metres) of the pixels with mask > 127 and finite depth > 0; every `stride`-th
// pixel in both directions. `depth` CV_32F planar z (metres), `mask` CV_8U, same size as the
// camera's intrinsics.
MatX3d BackProjectDepth(const cv::Mat& depth, const cv::Mat& mask, const Camera& camera, int stride = 1);

// The reference frame: the first frame whose mask keeps `border_px` pixels away from the image
// border and whose area is at least `min_area_fraction` of the largest mask area; when none
// qualifies, the frame with the largest area. Throws ValueError when every mask is empty.
int ChooseReferenceFrame(const std::vector<cv::Mat>& masks, int border_px = 4, double min_area_fraction = 0.6);

// Throws ValueError (naming `context`, with a hint) when `points` has fewer than `min_points`
// rows, non-finite values, or an RMS radius below `min_radius` metres.
void CheckReferenceGeometry(const MatX3d& points, const std::string& context, int min_points = 50,
                            double min_radius = 1e-3);

// Deterministic subsample to at most `max_points` rows (evenly strided).
MatX3d SubsamplePoints(const MatX3d& points, int max_points);

// Bidirectional trimmed Chamfer (metres): mean nearest distance a→b over the `keep` fraction
// of smallest distances, plus the same b→a, divided by 2. keep = 1 is the plain symmetric mean.
double TrimmedChamfer(const MatX3d& a, const MatX3d& b, double keep = 0.9);

// ---- Rigid alignment ---------------------------------------------------------------------
// Applies the similarity x ↦ s·R·x + t to the posed model of `params` by changing its global
// orientation (pose row 0), translation and scale: Forward(model, result).vertices ==
// s·R·Forward(model, params).vertices + t exactly.
model::ModelParams ApplySimilarityToParams(const model::ArticulatedModel& model, const model::ModelParams& params,
                                           double s, const Mat3d& R, const Vec3d& t);

// Multi-start similarity ICP of `source` onto `target` (geometry::AlignSimilarityIcp: 24 cube
// rotations, identity first; the 180° head↔tail flip is among them), target ≈ s·R·source + t.
struct RigidAlignment {
  double scale = 1;
  Mat3d rotation = Mat3d::Identity();
  Vec3d translation = Vec3d::Zero();
  int best_start = 0;           // index into the 24 cube rotations
  double residual = 0;          // ICP symmetric mean distance (metres)
  double trimmed_chamfer = 0;   // TrimmedChamfer(aligned source, target, keep)
};
RigidAlignment AlignMultiStart(const MatX3d& source, const MatX3d& target, bool with_scale = true,
                               int coarse_points = 1000, double keep = 0.9);

// ---- Model fit ---------------------------------------------------------------------------
struct ShapeFitOptions {
  int iterations = 200;
  double learning_rate = 0.01;       // Adam step for betas / pose (radians)
  double translation_rate = 0.005;   // Adam step for translation (model units)
  double scale_rate = 0.002;         // Adam step for scale
  double keep = 0.9;                 // trimmed-Chamfer kept fraction per direction
  double beta_prior = 1e-4;          // weight of ‖β‖² (Chamfer is in m²)
  double pose_prior = 1e-3;          // weight of ‖θ_k − θ⁰_k‖², k ≥ 1
  bool fit_betas = true, fit_pose = true, fit_global = true, fit_scale = true;
  // Model→target direction only for vertices whose normal faces this camera centre (partial
  // reference geometry from one view); empty = all vertices.
  bool use_view = false;
  Vec3d view_center = Vec3d::Zero();  // world camera centre when use_view
  void Check() const;  // ValueError naming the field
};
// The data term of FitModelToPoints on a fixed target point set (metres), with the target's
// nearest-neighbour tree built once: ½·(mean over the kept model vertices of the squared distance
// to the nearest target point) + ½·(mean over the kept target points of the squared distance to
// the nearest model vertex), each direction keeping the `keep` fraction of smallest distances;
// the model→target direction only over the vertices facing `view_center` when `use_view`.
class ChamferTarget {
 public:
  explicit ChamferTarget(const MatX3d& points);  // CheckReferenceGeometry(points, ..., 3, 0)
  ~ChamferTarget();
  ChamferTarget(ChamferTarget&&) noexcept;
  ChamferTarget& operator=(ChamferTarget&&) noexcept;

  const MatX3d& points() const { return points_; }
  // The loss (m²) at posed `vertices` (mesh `faces`, for the view test); adds dL/dvertices to
  // `*d_vertices` (sized like `vertices`).
  double LossAndGradient(const MatX3d& vertices, const MatX3i& faces, const ShapeFitOptions& options,
                         MatX3d* d_vertices) const;

 private:
  MatX3d points_;
  std::unique_ptr<geometry::KdTree3> tree_;
};

struct ShapeFitResult {
  model::ModelParams params;
  double chamfer_before = 0, chamfer_after = 0;  // TrimmedChamfer(vertices, target, keep)
  int iterations = 0;
};
ShapeFitResult FitModelToPoints(const model::ArticulatedModel& model, const model::ModelParams& init,
                                const MatX3d& target, const ShapeFitOptions& options = {});

// ---- ARAP refinement ---------------------------------------------------------------------
struct ArapOptions {
  int iterations = 15;
  double data_weight = 0.05;   // final λ relative to the mean vertex degree (uniform edge weights)
  // Coarse-to-fine stiffness: λ starts at data_weight / 2^(levels − 1) and doubles per level
  // over the first half of the iterations (ArapDataLevel); 1 = constant λ.
  int data_weight_levels = 4;
  double max_distance = 0.05;  // closest points further than this (metres) are not data
  bool use_view = false;       // as ShapeFitOptions::use_view
  Vec3d view_center = Vec3d::Zero();
  void Check() const;          // ValueError naming the field
};
// Deforms `vertices` (mesh with `faces`) towards `target` points; returns the new vertices.
// Energy Σ_ij ‖(x_i − x_j) − R_i(p_i − p_j)‖² + λ Σ_i ‖x_i − c_i‖² (uniform weights over mesh
// edges), c_i = closest target point (or x_i itself when it is not a data vertex).
// A strong pull from the start snaps vertices to wrong closest points wherever the mesh is still
// further from the target than the target's point spacing (a flat patch then slides by one
// spacing and stays there); the weak first levels move the mesh nearly rigidly onto the target,
// the later ones fit the detail.
MatX3d ArapRefine(const MatX3d& vertices, const MatX3i& faces, const MatX3d& target, const ArapOptions& options = {});
// The stiffness level (0 … levels − 1) of iteration `iteration` of `iterations`: the first half
// of the iterations is split evenly over levels 0 … levels − 2, the second half is the last level.
int ArapDataLevel(int iteration, int iterations, int levels);

// Linear part of vertex i's LBS map in `forward` (rest offset → posed offset): s·Σ_k w_ik·Rg_k.
Mat3d VertexLinearPart(const model::ArticulatedModel& model, const model::ModelOutput& forward, int i);

// Per-vertex offsets in the rest frame (model units, before scale) such that adding them to
// v_shaped moves the posed vertices of `forward` onto `refined`: exact for LBS without
// posedirs (the posed vertex is affine in the rest vertex, linear part s·Σ_k w_ik·Rg_k).
MatX3d RestOffsetsFromPosed(const model::ArticulatedModel& model, const model::ModelOutput& forward,
                            const MatX3d& refined);
// Posed vertices of `params` with rest-frame `offsets` added to v_shaped.
MatX3d PosedWithOffsets(const model::ArticulatedModel& model, const model::ModelParams& params, const MatX3d& offsets);

// ---- The stage ---------------------------------------------------------------------------
struct ShapeStageOptions {
  int max_points = 4000;        // reference points used (subsampled)
  int icp_points = 1000;        // ICP coarse subsample
  bool align_scale = true;      // sim3 alignment (false: se3, for metric depth)
  ShapeFitOptions fit;
  ArapOptions arap;
  bool refine = true;           // run ARAP
  void Check() const;           // ValueError naming the field (also fit's and arap's)
};
struct ShapeResult {
  Eigen::VectorXd betas;        // B
  MatX3d offsets;               // V×3 rest-frame offsets (model units)
  model::ModelParams params;    // fitted params placing the model on the reference geometry
  MatX3d refined_vertices;      // V×3 posed refined mesh (reference geometry frame)
  Json report = Json::object(); // chamfer before/after each step, chosen start, timings
};
// `reference` points (reference frame, metres), `init` the posed initial model.
ShapeResult RunShapeStage(const model::ArticulatedModel& model, const model::ModelParams& init,
                          const MatX3d& reference, const ShapeStageOptions& options = {});

// The built-in path: the reference geometry is the back-projected `depth` (CV_32F planar metres)
// of one frame under `mask` (CV_8U) and `camera` (world frame, metric): rigid alignment without
// scale, the model→data Chamfer direction only for vertices facing the camera (one side is
// seen), and the model scale fixed when the model is metric (`units` "metres": its betas carry
// the size; a free scale drifts with one partial view). `betas` is the initial shape (mean pose, centroid placed on the reference centroid;
// the multi-start alignment chooses the heading). Throws ValueError for bad reference geometry.
ShapeResult RunShapeStageOnDepth(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, const cv::Mat& depth,
                                 const cv::Mat& mask, const Camera& camera, int stride, ShapeStageOptions options,
                                 const std::string& context);

// Writes DIR/shape.npz (betas (B,), offsets (V,3), scale (1,), pose (J,3), translation (3,))
// and DIR/shape_report.json.
void WriteShapeResult(const fs::path& dir, const ShapeResult& result);

// Reads DIR/shape.npz (or a path to the npz itself) written by WriteShapeResult; checks the
// betas against the model's B and the offsets against its V (FormatError naming the file).
struct ShapeFile {
  Eigen::VectorXd betas;  // B
  MatX3d offsets;         // V×3 rest-frame offsets (model units)
  double scale = 1.0;     // model scale of the fit
};
ShapeFile ReadShapeFile(const fs::path& path, const model::ArticulatedModel& model);

}  // namespace paw4d::recon
