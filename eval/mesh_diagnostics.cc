// Per-frame CGAL checks of predicted meshes, reduced per sequence. See eval/mesh_diagnostics.h.
#include "eval/mesh_diagnostics.h"

#include "geometry/mesh_checks.h"

namespace paw4d::eval {

PredictionMeshCheck CheckPredictionMesh(const MatX3d& vertices, const MatX3i& faces) {
  const geometry::MeshCheckReport r = geometry::CheckMeshGeometry(vertices, faces);
  return {r.manifold, r.closed, r.outward, r.self_intersections > 0};
}

void AddPredictionMeshDiagnostics(const std::vector<PredictionMeshCheck>& frames, Json* diagnostics) {
  double manifold = 0, closed = 0, outward = 0, intersecting = 0;
  for (const PredictionMeshCheck& f : frames) {
    manifold += f.manifold;
    closed += f.closed;
    outward += f.outward;
    intersecting += f.self_intersecting;
  }
  const double n = static_cast<double>(frames.size());
  auto fraction = [&](double count) { return n > 0 ? Json(count / n) : Json(nullptr); };
  (*diagnostics)["pred_manifold_fraction"] = fraction(manifold);
  (*diagnostics)["pred_closed_fraction"] = fraction(closed);
  (*diagnostics)["pred_outward_fraction"] = fraction(outward);
  (*diagnostics)["pred_self_intersecting_fraction"] = fraction(intersecting);
}

}  // namespace paw4d::eval
