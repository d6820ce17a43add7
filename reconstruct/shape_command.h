#pragma once
// `paw4d-recon shape` (command line: cmd_shape.cc): the instance-specific shape stage of one sequence (docs/reconstruction.md,
// "Shape stage"): writes OUT/shape.npz, OUT/shape_report.json and OUT/refined.ply (the refined
// mesh in the reference geometry's frame: world for depth).
#include <string>

#include "core/fs.h"
#include "reconstruct/initialisation.h"
#include "reconstruct/shape_stage.h"

namespace paw4d::recon {

struct ShapeCommandOptions {
  fs::path seq;             // DATASET/SEQ (cameras.json, mask/, depth/, meta.json)
  fs::path out;             // output directory
  fs::path reference_mesh;  // optional imported mesh (scale-free); empty = back-projected depth
  fs::path model;           // model npz; empty = built-in quadruped
  ShapePreset preset;       // initial shape: preset name | auto (species) | mean
  int frame = -1;           // reference frame; -1 = automatic (ChooseReferenceFrame)
  int stride = 2;           // pixel stride of the back-projection
  int iterations = 200;     // model-fit Adam iterations
  int arap_iterations = 15; // ARAP local–global iterations (0 = no vertex refinement)
  int max_points = 4000;    // reference points used

  void Check() const;       // UsageError naming the option
};

// Runs the stage and writes the outputs; returns the result.
ShapeResult RunShapeCommand(const ShapeCommandOptions& options);

}  // namespace paw4d::recon
