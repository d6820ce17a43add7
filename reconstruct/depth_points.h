#pragma once
// L_pts, the per-frame 3-D depth term (docs/reconstruction.md, loss table): the frame's observed
// depth inside the mask, back-projected with the frame's camera into fit-world points, each
// penalised by the robust distance to its nearest posed model vertex (data → model only, so that
// model parts no pixel sees are not pulled). Unlike L_surf, which compares depths only where the
// render and the mask overlap, every observed point pulls, also where the render does not cover
// the mask (the far end of a body seen along the view ray).
#include <cstdint>
#include <vector>

#include "core/camera.h"
#include "core/types.h"
#include "geometry/kdtree.h"  // PointGrid3
#include "reconstruct/losses.h"

namespace paw4d::recon {

// At most this many observed points per frame (the smallest pixel stride that keeps the count
// at or below it; a fixed rule, so the subsample is deterministic).
constexpr int kDepthPointsPerFrame = 1000;

// The observed depth of one frame as fit-world points.
struct ObservedDepthPoints {
  MatX3d points;          // #N×3, world (fit world) coordinates
  double mean_depth = 0;  // z̄: mean observed planar depth over every masked pixel with depth (all, not only the subsample)
  int stride = 1;         // pixel stride of the subsample (pixels u, v with u % stride == v % stride == 0)
};

// Pixels with mask != 0 and a finite depth > 0 (`depth`: planar depth, 0 = unknown; row-major at
// the camera's width × height; pixel centres at integer coordinates, as Camera::Unproject and the
// soft rasteriser use), every `stride`-th pixel in u and v, the smallest stride ≥ 1 that gives at
// most `max_points`. Empty points when the frame has no depth.
ObservedDepthPoints BackProjectObservedDepth(const Camera& camera, const Image& depth, const std::vector<uint8_t>& mask,
                                             int max_points = kDepthPointsPerFrame);

// L_pts = (1/N) Σ_i ρ_β(‖p_i − c_i‖ / z̄), ρ_β the Smooth-L1 of losses.h, c_i the closest point to
// p_i on the faces around p_i's nearest vertex (geometry::PointGrid3 over `vertices`, exact, ties to the lower index;
// `vertices` the posed model in the frame of `points`, `faces` its triangles). Why faces and not
// the nearest vertex alone: the distance to the nearest vertex is ~half a vertex spacing even on
// the surface, and it grows when the mesh is stretched, which biased the fit towards short bodies.
// Returns the unweighted loss; when `grad_vertices` is given (V×3) adds scale × dL/dx to it:
// dρ/dx_k = ρ'(r) b_k (c_i − p_i) / (‖p_i − c_i‖ z̄) with c_i = Σ b_k x_k (exact for the chosen
// face: the barycentrics b minimise the distance). 0 when there are no points or no faces.
double DepthPointsLoss(const MatX3d& points, double mean_depth, const MatX3d& vertices, const MatX3i& faces, double beta,
                       double scale, MatX3d* grad_vertices);

// The model of the observed depth's error that L_pts fits with the animal (docs/reconstruction.md,
// "L_pts with estimated depth"). An estimated depth is right up to a per-frame scale about the
// camera and wrong at a few points (the mask's edge, where it mixes animal and background):
// - the frame's points are taken at e^a times their observed depth: p_i(a) = C + e^a (p_i − C),
//   C the camera centre (a point slides along its viewing ray; z̄ stays the observed mean depth,
//   so that a larger scale cannot shrink the relative residuals);
// - with robust_k = κ > 0 each point's ρ_i = ρ_β(r_i) is passed through the Cauchy robustifier
//   A·log(1 + ρ_i / A), A = ρ_β(κ · max(m, kDepthPointsMedianFloor · β)), m the frame's median
//   residual (lower median): a point κ times the median residual away weighs 1/2 of its pull, a
//   point much further away pulls with a force that falls off as 1/r_i. m is a scale estimate
//   held fixed while the points' residuals are differentiated (as in iteratively reweighted least
//   squares): differentiated, the far points' loss would fall by tightening m, a pull on the one
//   median point proportional to the number of far points.
struct DepthPointsErrorModel {
  double log_scale = 0;                  // a (0: the observed depth as it is)
  Vec3d camera_centre = Vec3d::Zero();   // C, in the frame of the points
  double robust_k = 0;                   // κ; 0 = no robustifier (every point pulls with ρ_β)
  double robust_median = -1;             // m (relative residual) for A; < 0: this evaluation's median
};
// The median's floor in units of β: keeps A > 0 when the model fits the points exactly.
constexpr double kDepthPointsMedianFloor = 0.1;

// What DepthPointsLoss builds at every call, kept between the calls of one frame of a fit: the
// faces around each vertex (rebuilt only when the faces or the vertex count change) and the
// nearest-vertex grid's buffers (the grid is rebuilt over the new vertices in place). The
// results are the same as without a workspace. One workspace per frame; not shared by threads.
class DepthPointsWorkspace {
 public:
  // The faces around each vertex of the last Prepare (CSR: vertex v's faces are
  // ids()[start()[v] .. start()[v + 1]), in increasing face order).
  void Prepare(const MatX3i& faces, int num_vertices);
  const std::vector<int32_t>& start() const { return start_; }
  const std::vector<int32_t>& ids() const { return ids_; }
  geometry::PointGrid3& grid() { return grid_; }
  // Per observed point of the last evaluation: its closest point on the model (buffers reused).
  struct Match {
    Vec3d point, closest, bary;  // p_i(a), c_i and c_i's barycentrics on `face`
    int nearest = 0, face = -1;  // nearest vertex; face -1 = c_i is that vertex
    double distance = 0;         // ‖p_i(a) − c_i‖
  };
  std::vector<Match>& matches() { return matches_; }
  std::vector<double>& residuals() { return residuals_; }  // scratch for the median

 private:
  MatX3i faces_;  // the faces `start_` / `ids_` describe
  int num_vertices_ = -1;
  std::vector<int32_t> start_, ids_;
  geometry::PointGrid3 grid_;
  std::vector<Match> matches_;
  std::vector<double> residuals_;
};

// Same as above, with the per-call structures of `workspace` (results identical).
double DepthPointsLoss(const MatX3d& points, double mean_depth, const MatX3d& vertices, const MatX3i& faces, double beta,
                       double scale, MatX3d* grad_vertices, DepthPointsWorkspace* workspace);

// L_pts with the depth-error model `error` (see DepthPointsErrorModel): without the robustifier
// (1/N) Σ_i ρ_β(r_i), with it (1/N) Σ_i A log(1 + ρ_β(r_i)/A), r_i = ‖p_i(a) − c_i‖ / z̄. Adds
// scale × dL/dx to `grad_vertices` and scale × dL/da to `grad_log_scale` when given, with m held
// fixed (exact for a given robust_median). `median` (optional) receives this evaluation's median
// residual m (relative; 0 without points). error = {} gives the results of the overload above.
double DepthPointsLoss(const MatX3d& points, double mean_depth, const MatX3d& vertices, const MatX3i& faces, double beta,
                       const DepthPointsErrorModel& error, double scale, MatX3d* grad_vertices, double* grad_log_scale,
                       DepthPointsWorkspace* workspace, double* median = nullptr);

}  // namespace paw4d::recon
