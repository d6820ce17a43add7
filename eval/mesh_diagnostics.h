#pragma once
// Evaluator diagnostics on predicted meshes: the CGAL Polygon_mesh_processing checks of
// geometry/mesh_checks.h per scored frame (on the prediction as scored, after alignment),
// reduced per sequence into results.json "diagnostics" (docs/formats/results.md). Reported
// only: a prediction that fails them is scored like any other (IoU3D then takes the
// winding-number path, docs/metrics.md).
#include <vector>

#include "core/json_io.h"
#include "core/types.h"

namespace paw4d::eval {

struct PredictionMeshCheck {
  bool manifold = false;           // a valid polygon mesh (oriented 2-manifold, maybe open)
  bool closed = false;             // manifold without boundary
  bool outward = false;            // closed, normals outwards
  bool self_intersecting = false;  // some faces cut each other
};

// Throws ValueError for non-finite vertices or out-of-range face indices.
PredictionMeshCheck CheckPredictionMesh(const MatX3d& vertices, const MatX3i& faces);

// Adds pred_manifold_fraction, pred_closed_fraction, pred_outward_fraction and
// pred_self_intersecting_fraction (fractions of `frames`; null when there is none).
void AddPredictionMeshDiagnostics(const std::vector<PredictionMeshCheck>& frames, Json* diagnostics);

}  // namespace paw4d::eval
