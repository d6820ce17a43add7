#pragma once
// Hunyuan3D-2.x meshes come out in the *input view's* axes, not the animal's: glTF +Y is up, +Z
// points from the object towards the input camera, +X is the image's right. The animal's heading
// in that horizontal plane is whatever the photo showed (a side view puts its length along +X).
// This module finds the heading from the shape itself (docs/importers.md "Hunyuan3D").
#include <string>

#include "core/mesh.h"
#include "core/types.h"

namespace paw4d::io {

// A mesh's heading in a z-up frame, from the principal axes of its surface projected on the
// horizontal plane: the long axis is the body axis; of its two ends the one reaching higher is
// taken as the head end (head and neck stand above the tail base of a standing quadruped).
struct HeadingEstimate {
  double yaw = 0;           // radians: the head direction is (cos yaw, sin yaw, 0) in the input frame
  double elongation = 1;    // sqrt of the ratio of the horizontal principal variances (≥ 1)
  bool axis_ambiguous = false;  // elongation < kMinElongation: the body axis is not determined
  double head_end_margin = 0;   // (top of the head end − top of the other end) / height extent, ≥ 0
  bool head_end_uncertain = false;  // margin < kMinHeadMargin: the head/tail choice is a guess
  Mat3d rotation = Mat3d::Identity();  // rotation about z taking the head direction to +x

  static constexpr double kMinElongation = 1.2;
  static constexpr double kMinHeadMargin = 0.05;
};

// `mesh` in a z-up frame (any units). Throws ValueError for a mesh without area.
HeadingEstimate EstimateHeading(const Mesh& mesh);

// z-up frame of a view-axes (glTF) mesh: (x, y, z) = (glTF z, glTF x, glTF y), a rotation.
Mat3d ZUpFromViewAxes();

}  // namespace paw4d::io
