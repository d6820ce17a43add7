#pragma once
// CPU rasteriser: hard z-buffer of a triangle mesh under a core Camera. Outputs planar depth
// (camera z, metres; 0 = background), the mask, the face id (-1 = background) and perspective-
// correct barycentrics per pixel; vertex attributes can then be interpolated.
//
// Sampling follows docs/conventions.md: pixel (u, v) is sampled at its centre, the integer
// coordinate (u, v). Coverage uses exact integer edge functions on vertices snapped to 1/256
// pixel with a top-left fill rule, so triangles sharing an edge cover every pixel exactly once
// and a closed mesh leaves no cracks. Depth and barycentrics are computed in double precision
// from the unsnapped vertices. Triangles are clipped against the near plane.
// Multithreaded with TBB over image tiles; the result is identical for any thread count.
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/types.h"

namespace paw4d {

struct RasterOptions {
  bool cull_backfaces = false;  // drop faces whose vertices appear clockwise in the image
  double near = 1e-3;           // near plane (metres)
  int num_threads = 0;          // 0 = TBB's default
  void Check() const;           // ValueError naming the field (core/option_checks.h)
};

struct RasterResult {
  cv::Mat depth;    // CV_32FC1, planar z in metres, 0 where no face
  cv::Mat face_id;  // CV_32SC1, index into faces, -1 where no face
  cv::Mat bary;     // CV_32FC3, perspective-correct barycentrics (b0, b1, b2) of the face's vertices
  cv::Mat Mask() const;  // CV_8UC1, 255 where face_id >= 0
};

// `vertices_in_world` #V×3 in the world frame, `faces` #F×3. Throws ValueError on bad indices.
RasterResult Rasterize(const Camera& camera, const MatX3d& vertices_in_world, const MatX3i& faces,
                       const RasterOptions& options = {});

// Same, drawing into `result`, whose buffers are reused when they already have the right size and
// type (saves the page faults of fresh 5 MB outputs per call in loops over frames). Like
// cv::Mat::create, this overwrites the old pixels, also in any cv::Mat that shares them.
void RasterizeInto(const Camera& camera, const MatX3d& vertices_in_world, const MatX3i& faces,
                   const RasterOptions& options, RasterResult& result);

// Interpolates per-vertex attributes (#V×C, C ≤ 4) with the barycentrics: CV_32FC(C), 0 where
// no face.
cv::Mat InterpolateVertexAttribute(const RasterResult& raster, const MatX3i& faces, const MatXd& attribute);

// Simple two-sided Lambert shading for looking at meshes: a fixed light from the upper left behind
// the viewer (direction towards the light in camera axes: (-0.3, -0.5, -1)), interpolated vertex
// normals, per-vertex colours (or grey when empty), over `background` (BGR 0..255). Returns CV_8UC3.
cv::Mat ShadeMesh(const Camera& camera, const MatX3d& vertices_in_world, const MatX3i& faces,
                  const MatX3d& vertex_colors = {}, const cv::Scalar& background = cv::Scalar(255, 255, 255));

}  // namespace paw4d
