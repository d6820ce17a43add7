#pragma once
// Differentiable rendering on the CPU for the fitting engine (docs/reconstruction.md):
//
// - a SoftRas-style soft silhouette: for pixel q and face f, d = distance in pixels from q to the
//   nearest edge of the projected triangle, s = +1 inside and -1 outside,
//   D_f(q) = sigmoid(s · d² / σ) with σ in squared pixels, and A(q) = 1 − Π_f (1 − D̃_f(q)) where
//   D̃ = max(0, (D − ε)/(1 − ε)) fades a face out continuously at its cut-off radius; or, with
//   SoftRasterOptions::Union::kNearest (the fit's default), A from the nearest silhouette edge
//   only, signed by the hard coverage (0.5 exactly on the outline);
// - a hard z-buffer giving per-pixel planar depth (camera z, metres), the visible face, and the
//   hard coverage;
// - analytic backward passes: dL/dA and dL/d(depth) per pixel → dL/d(vertex) in the camera frame.
//
// Speed: the soft term is evaluated only in a band of ceil(r) + 1 pixels around the changes of
// the hard coverage, where r = sqrt(σ · ln(1/ε − 1)) is the distance beyond which a face
// contributes less than ε (elsewhere A equals the hard coverage), faces are binned to 16×16
// tiles by their r-grown bounding boxes, and back faces of the closed model mesh are skipped
// (their union is the front faces' union). Tiles run in parallel with TBB; every reduction has a
// fixed order, so results are bit-identical for any thread count.
//
// Conventions: OpenCV camera frame (x right, y down, z forward), pixel (u, v) sampled at its
// centre, the integer coordinate (docs/conventions.md). Faces crossing the near plane are
// dropped (the animal is in front of the camera).
#include <cstdint>
#include <vector>

#include "core/camera.h"
#include "core/types.h"
#include "reconstruct/pixel_rect.h"

namespace paw4d::recon {

struct SoftRasterOptions {
  double sigma_px2 = 1.5;       // σ of the sigmoid, squared pixels (SoftRas σ 1e-4 at 256² ≈ 1.64)
  double prob_eps = 1e-4;       // a face whose D_f < ε at a pixel is skipped there
  bool band = true;             // soft evaluation only near the hard silhouette (false: everywhere)
  bool cull_backfaces = true;   // skip back faces in the soft term (closed, outward-oriented mesh)
  // Distances only to contour edges (edges between a front and a back face, or open edges):
  // interior edges then leave no seam (SoftRas gives A ≈ 0.5–0.9 inside a finely tessellated
  // silhouette, which biases the fit), and faces without a contour edge are hard (A = 1
  // inside, no gradient). false = classic SoftRas over all three edges.
  bool contour_edges = true;
  // How the soft silhouette A is formed near the outline:
  // kProduct: SoftRas's union 1 − Π_f (1 − D̃_f) over the faces with contour edges (A = 1 inside
  //   a face without). It counts the short contour segments of one tessellated outline as
  //   independent faces, and the inside of the outline is hard where the faces without contour
  //   edges begin, so A's 0.5 level lies outside the hard silhouette: a fit of A to a mask
  //   shrinks the model (by ≈ 0.2–0.4 px at σ = 0.15–0.4 px²).
  // kNearest: A = sigmoid(s·d²/σ) with d the distance to the nearest *silhouette* edge (a contour
  //   edge with uncovered pixels beyond it) and s = +1 on the hard coverage, −1 off it: exactly
  //   0.5 on the outline and the same ramp on both sides (docs/reconstruction.md "Soft union").
  enum class Union { kProduct, kNearest };
  Union soft_union = Union::kProduct;
  double near = 1e-3;           // near plane, metres
  int tile_size = 16;           // pixels
  void Check() const;           // ValueError naming the field (SoftRenderer calls it)

  // Influence radius r in pixels.
  double InfluenceRadius() const;
};

// One (band pixel, face) pair of the soft pass where the face counts (D_f > ε), with what the
// backward pass needs: the sigmoid and the nearest point on the face's contour edges (kNearest:
// on its silhouette edges, with s and D taken by the pixel's hard coverage).
struct SoftPair {
  int32_t pixel = 0;   // v·width + u
  uint8_t edge = 0;    // the nearest edge i (vertex i → vertex (i + 1) % 3)
  bool inside = false; // s = +1: the pixel centre is inside the triangle (kNearest: the pixel is covered)
  bool nearest = false; // kNearest: this pair's face gives the pixel's A (the max); only it has a gradient
  double d = 0;        // D_f = sigmoid(s·dist² / σ)
  double t = 0;        // the nearest point's parameter on the edge, in [0, 1]
  double rx = 0, ry = 0;  // pixel centre − nearest point (pixels)
};

// Everything one render produces, plus what the backward pass needs. Images are row-major,
// index v * width + u.
struct RenderBuffers {
  int width = 0, height = 0;
  std::vector<double> silhouette;   // A in [0, 1]
  std::vector<double> depth;        // planar camera z of the visible surface, metres; 0 = none
  std::vector<int32_t> face_id;     // visible face, -1 = none
  std::vector<uint8_t> coverage;    // hard coverage 0/1
  std::vector<uint8_t> band;        // 1 where A was evaluated softly
  // 1 where the pixel centre is inside a face without contour edges that the soft term counts
  // (a front face, or any valid face without culling): A = 1 there (set by the hard pass).
  std::vector<uint8_t> hard_inside;
  PixelRect cover_rect;             // holds every covered pixel (union of the valid faces' pixel boxes)
  PixelRect band_rect;              // bounding rectangle of the band pixels
  MatX2d projected;                 // #V×2 pixel positions of the vertices
  std::vector<uint8_t> vertex_valid;  // 1 if the vertex is finite and in front of the near plane
  std::vector<uint8_t> face_valid;  // 1 if all three vertices are (vertex_valid)
  std::vector<uint8_t> face_front;  // 1 if the face is front-facing (and valid)
  std::vector<uint8_t> face_edges;  // bit i: edge i (vertex i → i+1) is used by the soft distance
  std::vector<PixelRect> face_box;  // the pixels of each valid face's projected bounding box (empty: not valid)
  // The hard pass's faces per strip of 2 · tile_size image rows (strip-major, face order).
  std::vector<int32_t> strip_offsets, strip_faces;
  std::vector<uint8_t> band_scratch;  // the band's edge pixels and their row dilation

  // Soft-evaluation bins: the faces with contour edges listed per tile (tile-major, fixed order).
  int tiles_x = 0, tiles_y = 0;
  std::vector<int32_t> tile_offsets;  // tiles_x * tiles_y + 1
  std::vector<int32_t> tile_faces;
  std::vector<uint8_t> tile_hard;     // per tile: a counted face without contour edges reaches it
  // The soft pass's pairs of faces with a contour edge, per tile in bin order; pair_end[i] is
  // the end of bin entry i's pairs in its tile's list (they start where entry i − 1's end, or at
  // 0 for a tile's first entry). soft_sigma_px2 is the σ they were evaluated with.
  std::vector<std::vector<SoftPair>> tile_pairs;
  std::vector<int32_t> pair_end;
  double soft_sigma_px2 = 0;
  SoftRasterOptions::Union soft_union = SoftRasterOptions::Union::kProduct;  // ... and the union

  // Statistics of the last render.
  int64_t num_band_pixels = 0;
  int64_t num_pairs = 0;  // (band pixel, face with contour edges) pairs evaluated (A < 1 there)

  double Coverage(int u, int v) const { return coverage[static_cast<size_t>(v) * width + u]; }
};

class SoftRenderer {
 public:
  // `faces` #F×3 indices into the vertex arrays given later; throws ValueError on bad options.
  SoftRenderer(const Intrinsics& intrinsics, MatX3i faces, SoftRasterOptions options = {});

  const Intrinsics& intrinsics() const { return intrinsics_; }
  const MatX3i& faces() const { return faces_; }
  const SoftRasterOptions& options() const { return options_; }
  void set_sigma_px2(double sigma_px2);

  // Renders `vertices_in_camera` (#V×3, OpenCV camera frame, metres). Throws ValueError on a
  // face index outside [0, #V).
  void Render(const MatX3d& vertices_in_camera, RenderBuffers* out) const;

  // Backward pass of the last Render of the same vertices: adds dL/dV (camera frame) given
  // dL/dA (`grad_silhouette`, H·W or empty) and dL/d(depth) (`grad_depth`, H·W or empty) to
  // `grad_vertices` (#V×3, resized and zeroed when its size differs).
  // The depth gradient holds the visible face fixed (hard z-buffer, barycentric interpolation).
  void Backward(const MatX3d& vertices_in_camera, const RenderBuffers& buffers,
                const std::vector<double>& grad_silhouette, const std::vector<double>& grad_depth,
                MatX3d* grad_vertices) const;

 private:
  void HardPass(const MatX3d& vertices, RenderBuffers* out) const;
  void ComputeBand(RenderBuffers* out) const;
  void BinFaces(RenderBuffers* out) const;
  void SoftPass(RenderBuffers* out) const;
  std::vector<uint8_t> SilhouetteEdges(const RenderBuffers& buf) const;

  Intrinsics intrinsics_;
  MatX3i faces_;
  SoftRasterOptions options_;
  std::vector<int32_t> neighbors_;  // 3·F: face across edge i, -1 = open edge, -2 = non-manifold
  int min_face_index_ = 0, max_face_index_ = -1;  // of faces_ (checked against each render's vertex count)
};

// Planar depth z at pixel (u, v) of the plane through camera-frame points x0, x1, x2 (the ray
// through the pixel centre intersected with the triangle's plane), and optionally its gradient
// with respect to the three points. Returns 0 when the ray is parallel to the plane.
double PlaneDepthAtPixel(const Intrinsics& k, double u, double v, const Vec3d& x0, const Vec3d& x1,
                         const Vec3d& x2, Vec3d* dz_dx0 = nullptr, Vec3d* dz_dx1 = nullptr,
                         Vec3d* dz_dx2 = nullptr);

// Signed squared distance s·d² (pixels²) from q to the triangle (p0, p1, p2) boundary, positive
// inside, and its gradient with respect to the three 2D vertices (`grad` = 6 values
// d/dp0x, d/dp0y, d/dp1x, ...; may be null). Exposed for tests.
double SignedSquaredEdgeDistance(const Vec2d& q, const Vec2d& p0, const Vec2d& p1, const Vec2d& p2,
                                 double* grad);

}  // namespace paw4d::recon
