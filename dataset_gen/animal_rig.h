#pragma once
// The built-in procedural animals (docs/animals.md): species, body proportions, the 35-joint
// SMAL-layout skeleton, and a skinned closed mesh per identity.
//
// Frame of a rest-pose animal: metres, x forward (towards the nose), y left, z up, standing on
// the ground plane z = 0 with the hip joint (joint 0, "root") at x = y = 0. Every rest joint has
// the identity orientation, so a joint's rest transform is a pure translation.
//
// The mesh is NOT a shape of the built-in model (model/model.h): it is the zero level set of a
// signed distance field of smoothly blended primitives (geometry/sdf.h: ellipsoids, tapered and
// flattened round cones) placed along the animal's own skeleton, sampled into an OpenVDB level
// set, meshed with volumeToMesh, simplified with CGAL to the target vertex count and projected
// onto the level set (geometry/meshing.h). It therefore has its own topology and vertex count,
// plus species detail a linear shape space cannot express (mane, bushy tail, ear shape, snout
// taper, paws vs hooves, shoulder hump).
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/types.h"

namespace paw4d::gen {

enum class Species { kDog, kFox, kPuma, kBear, kHorse };
inline constexpr int kNumSpecies = 5;

// "dog", "fox", "puma", "bear", "horse" (the model's preset names).
const char* SpeciesName(Species species);
// The DeformingThings4D-style objectID word: "doggie", "fox", "puma", "bear", "horse".
const char* SpeciesObjectWord(Species species);
// Parses a species name (as SpeciesName, case-insensitive); throws ValueError listing the names.
Species ParseSpecies(std::string_view name);
std::vector<Species> AllSpecies();

inline constexpr int kAnimalNumJoints = 35;
// SMAL 35-joint parents (parents[0] = -1, parents[k] < k); equal to model::Smal35Parents().
const std::array<int, kAnimalNumJoints>& AnimalJointParents();
// Foot order used everywhere in this module: LF, RF, LH, RH; chains {leg1, leg2, leg3, foot}.
inline constexpr int kAnimalLegChains[4][4] = {{7, 8, 9, 10}, {11, 12, 13, 14}, {17, 18, 19, 20}, {21, 22, 23, 24}};
inline constexpr const char* kAnimalFootNames[4] = {"left_front", "right_front", "left_hind", "right_hind"};

// Adult size ranges in metres (shared/reference/animals.md), used for sampling and in tests.
struct SpeciesSizeRange {
  double shoulder_min, shoulder_max;  // ground to withers (top of the shoulders)
  double length_min, length_max;      // head-body length, nose tip to tail base
  double tail_min, tail_max;          // tail length (hair for the horse)
};
SpeciesSizeRange SizeRange(Species species);

// Sizes chosen for one identity (metres).
struct AnimalSizes {
  double shoulder_height = 0;  // withers above the ground
  double head_body_length = 0; // nose tip to tail base along x
  double tail_length = 0;      // along the tail joints
};

struct AnimalBuildOptions {
  int target_vertices = 9000;  // exact: CGAL simplifies the level-set mesh down to it
  void Check() const;          // ValueError naming --vertices
};

// One procedural animal identity in its rest pose.
struct Animal {
  Species species = Species::kDog;
  uint64_t seed = 0;
  std::string object_id;   // e.g. "doggieQ7"
  AnimalSizes sizes;       // what the builder aimed for
  MatX3d rest_joints;      // 35×3, metres, rest frame
  MatX3d rest_vertices;    // V×3, metres, rest frame, standing on z = 0
  MatX3i faces;            // F×3, counter-clockwise seen from outside, closed surface
  MatX3d colors;           // V×3 linear RGB in [0, 1] (for previews)
  // Skinning: up to 4 influences per vertex (unused slots have weight 0, joint 0); rows sum to 1.
  Eigen::Matrix<int32_t, Eigen::Dynamic, 4, Eigen::RowMajor> skin_joints;
  Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> skin_weights;
  // Vertices of each paw / hoof (LF, RF, LH, RH): dominant influence is that leg's foot joint.
  std::array<std::vector<int>, 4> paw_vertices;
  double grid_spacing = 0;  // metres, voxel size of the OpenVDB level set

  int num_vertices() const { return static_cast<int>(rest_vertices.rows()); }
};

// objectID for a species and seed: species word + upper-case letter + digit, e.g. "foxK2".
std::string MakeObjectId(Species species, uint64_t seed, int identity_index = 0);

// Builds one identity; deterministic for (species, seed, identity_index, options) whatever the
// thread count. Sizes are drawn inside SizeRange(species) around the typical adult.
Animal BuildAnimal(Species species, uint64_t seed, int identity_index = 0, const AnimalBuildOptions& options = {});

// Mesh measurements used by the docs and tests (metres, rest pose).
struct AnimalMeasurements {
  double withers_height = 0;    // max z of torso/front-leg vertices within ±3 cm of the withers x
  double head_body_length = 0;  // max x of the mesh minus the tail-base joint x
  double min_z = 0;             // lowest vertex
};
AnimalMeasurements MeasureAnimal(const Animal& animal);

}  // namespace paw4d::gen
