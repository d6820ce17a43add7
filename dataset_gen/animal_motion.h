#pragma once
// Procedural animation of the built-in animals (docs/animals.md): gait cycles with footfall
// phases, planted stance feet through 2-bone leg IK, root motion over the ground, spine flex,
// head bob, tail and ear motion; linear blend skinning of the animal's own mesh.
//
// World frame: metres, right-handed, z up, ground z = 0. At t = 0 the animal faces +x; walk,
// trot and gallop move along +x and pass x = 0 (body centre) at mid-clip.
#include <array>
#include <string_view>
#include <vector>

#include "core/types.h"
#include "dataset_gen/animal_rig.h"

namespace paw4d::gen {

enum class Action { kWalk, kTrot, kGallop, kIdle, kTurn };
inline constexpr int kNumActions = 5;
const char* ActionName(Action action);  // "walk", "trot", "gallop", "idle", "turn"
// Parses an action name (case-insensitive); throws ValueError listing the names.
Action ParseAction(std::string_view name);
std::vector<Action> AllActions();

struct AnimationOptions {
  int num_frames = 60;  // ≥ 2
  double fps = 30.0;    // frames per second, > 0
  uint64_t seed = 0;    // phase offsets, turn direction, idle head turns
  void Check() const;   // ValueError naming --frames / --fps
};

// Footfall pattern of one action for one animal.
struct GaitPattern {
  double frequency = 0;       // strides per second (0: no stepping)
  double duty = 1;            // fraction of the stride each foot is in stance
  std::array<double, 4> phase{};  // touchdown phase per foot (LF, RF, LH, RH), LH = 0
  double speed = 0;           // forward ground speed of the body centre (m/s)
  double lift = 0;            // swing foot clearance (m)
};
GaitPattern GaitFor(const Animal& animal, Action action);

struct AnimalClip {
  Action action = Action::kWalk;
  double fps = 30;
  GaitPattern gait;
  std::vector<MatX3d> vertices;  // per frame V×3 world positions (metres)
  std::vector<MatX3d> joints;    // per frame 35×3 world joint positions (SMAL 35 layout)
  std::vector<std::array<bool, 4>> contact;   // per frame stance flags (LF, RF, LH, RH)
  std::vector<std::array<Vec3d, 4>> foot_targets;  // per frame wanted foot joint positions
  int num_frames() const { return static_cast<int>(vertices.size()); }
};

// Deterministic for (animal, action, options). Throws ValueError for bad options.
AnimalClip AnimateAnimal(const Animal& animal, Action action, const AnimationOptions& options = {});

// Linear blend skinning of the animal's rest mesh with world joint rotations and positions
// (rest joints have identity orientation): v = Σ_k w_k (R_k (v_rest − J_k) + t_k).
MatX3d SkinAnimal(const Animal& animal, const std::vector<Mat3d>& rotations, const std::vector<Vec3d>& positions);

// Two-bone IK (exposed for tests). Rest bone vectors a = J2 − J1, b = J3 − J2 (rest frame);
// `p1` the world position of J1, `parent_rotation` the world rotation of J1's parent, `target`
// the wanted world position of J3. Returns the world rotations of bone 1 and bone 2, bending in
// the plane of the rest pose (knees stay on their rest side). Unreachable targets are clamped
// to 0.9999 of the reach along the same direction.
void TwoBoneIk(const Vec3d& a, const Vec3d& b, const Vec3d& p1, const Mat3d& parent_rotation, const Vec3d& target,
               Mat3d* world_rotation1, Mat3d* world_rotation2);

}  // namespace paw4d::gen
