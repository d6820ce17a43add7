// The built-in procedural animals: species proportions, skeleton, SDF mesh, skinning.
// See animal_rig.h for the frame conventions and docs/animals.md for the chosen sizes.
#include "dataset_gen/animal_rig.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <vector>

#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "core/mesh.h"
#include "core/option_checks.h"
#include "core/random.h"
#include "geometry/meshing.h"
#include "geometry/sdf.h"

namespace paw4d::gen {
namespace {

double Deg(double degrees) { return degrees * std::numbers::pi / 180.0; }

using Rng = SplitMix64;  // portable (std distributions differ between libraries)

uint64_t IdentitySeed(Species species, uint64_t seed, int identity_index) {
  Rng rng(seed * 0x100000001B3ull + static_cast<uint64_t>(species) * 7919u + static_cast<uint64_t>(identity_index) * 104729u);
  rng.Next();
  return rng.Next();
}

enum class TailKind { kTaper, kBushy, kHair, kStub };

// Proportions of one species. Lengths are in units of the shoulder height H unless stated.
struct SpeciesParams {
  double H, length, tail;  // typical shoulder height, head-body length, tail length (metres)
  // Torso: spine joint heights at hip and shoulder, rump (hip joint to tail base, x).
  double hip_z, shoulder_z, rump;
  double pelvis_rz, pelvis_ry, pelvis_dz;  // ellipsoid radii and centre offset below the spine
  double belly_rz, belly_ry, belly_dz;
  double chest_rz, chest_ry, chest_dz;
  double torso_rx;
  double hump;  // shoulder hump height above the back (0 = none)
  // Front leg joints: x relative to the shoulder spine joint, y lateral, z absolute.
  Vec3d f1, f2, f3;
  double f4x;                     // foot x relative to the wrist
  double fr1, fr2, fr3, fr4;      // limb radii at leg1, elbow, wrist, foot
  Vec3d h1, h2, h3;               // hind leg joints, x relative to the hip joint
  double h4x;
  double hr1, hr2, hr3, hr4;
  bool hooves;
  double paw_rx, paw_ry, paw_rz;      // paw ellipsoid radii (hoof: top radius, bottom radius, height)
  double hind_paw_rx;                 // plantigrade hind feet are longer
  // Neck and head.
  double neck_dx, neck_z, neck_len, neck_angle, neck_r0, neck_r1;
  double skull_rx, skull_ry, skull_rz, head_pitch;  // snout direction below horizontal (deg)
  double snout_len, snout_r0, snout_r1, jaw_r;
  double ear_len, ear_w, ear_t;
  bool ear_pointed;
  double ear_back, ear_out;  // degrees
  bool mane;
  TailKind tail_kind;
  double tail_z, tail_r0, tail_r1, tail_rmax, tail_angle0;  // angle below horizontal (deg)
  double tail_curve[7];                                     // per-segment bend (deg, + = down)
  Vec3d body, light, dark, accent;                          // linear RGB
  bool light_chest, light_belly, dark_socks, light_face;
};

SpeciesParams ParamsFor(Species species) {
  SpeciesParams p{};
  switch (species) {
    case Species::kDog:  // a husky-like medium dog
      p.H = 0.60; p.length = 0.95; p.tail = 0.33;
      p.hip_z = 0.78; p.shoulder_z = 0.84; p.rump = 0.14;
      p.pelvis_rz = 0.15; p.pelvis_ry = 0.14; p.pelvis_dz = 0.02;
      p.belly_rz = 0.18; p.belly_ry = 0.14; p.belly_dz = -0.05;
      p.chest_rz = 0.25; p.chest_ry = 0.15; p.chest_dz = -0.09;
      p.torso_rx = 0.18; p.hump = 0;
      p.f1 = {0.0, 0.10, 0.84}; p.f2 = {-0.17, 0.12, 0.46}; p.f3 = {-0.12, 0.11, 0.13}; p.f4x = 0.03;
      p.fr1 = 0.09; p.fr2 = 0.055; p.fr3 = 0.04; p.fr4 = 0.036;
      p.h1 = {0.0, 0.10, 0.78}; p.h2 = {0.14, 0.12, 0.48}; p.h3 = {-0.08, 0.11, 0.22}; p.h4x = 0.04;
      p.hr1 = 0.12; p.hr2 = 0.06; p.hr3 = 0.04; p.hr4 = 0.036;
      p.hooves = false; p.paw_rx = 0.065; p.paw_ry = 0.05; p.paw_rz = 0.045; p.hind_paw_rx = 0.065;
      p.neck_dx = 0.10; p.neck_z = 0.92; p.neck_len = 0.28; p.neck_angle = 40; p.neck_r0 = 0.15; p.neck_r1 = 0.09;
      p.skull_rx = 0.12; p.skull_ry = 0.095; p.skull_rz = 0.09; p.head_pitch = 15;
      p.snout_len = 0.22; p.snout_r0 = 0.07; p.snout_r1 = 0.036; p.jaw_r = 0.035;
      p.ear_len = 0.15; p.ear_w = 0.06; p.ear_t = 0.035; p.ear_pointed = true; p.ear_back = 12; p.ear_out = 22;
      p.mane = false;
      p.tail_kind = TailKind::kTaper; p.tail_z = 0.90; p.tail_r0 = 0.055; p.tail_r1 = 0.03; p.tail_rmax = 0.06;
      p.tail_angle0 = 25;
      { const double c[7] = {-6, -6, -6, -6, -6, -6, -6}; std::copy(c, c + 7, p.tail_curve); }  // sabre
      p.body = {0.22, 0.22, 0.25}; p.light = {0.80, 0.80, 0.80}; p.dark = {0.02, 0.02, 0.02}; p.accent = p.light;
      p.light_chest = true; p.light_belly = true; p.dark_socks = false; p.light_face = true;
      break;
    case Species::kFox:
      p.H = 0.40; p.length = 0.66; p.tail = 0.40;
      p.hip_z = 0.78; p.shoulder_z = 0.82; p.rump = 0.12;
      p.pelvis_rz = 0.14; p.pelvis_ry = 0.11; p.pelvis_dz = 0.02;
      p.belly_rz = 0.14; p.belly_ry = 0.10; p.belly_dz = -0.02;
      p.chest_rz = 0.20; p.chest_ry = 0.12; p.chest_dz = -0.02;
      p.torso_rx = 0.18; p.hump = 0;
      p.f1 = {0.0, 0.08, 0.82}; p.f2 = {-0.17, 0.10, 0.45}; p.f3 = {-0.12, 0.09, 0.12}; p.f4x = 0.03;
      p.fr1 = 0.075; p.fr2 = 0.045; p.fr3 = 0.032; p.fr4 = 0.03;
      p.h1 = {0.0, 0.08, 0.78}; p.h2 = {0.14, 0.10, 0.48}; p.h3 = {-0.08, 0.09, 0.21}; p.h4x = 0.04;
      p.hr1 = 0.10; p.hr2 = 0.05; p.hr3 = 0.034; p.hr4 = 0.03;
      p.hooves = false; p.paw_rx = 0.055; p.paw_ry = 0.042; p.paw_rz = 0.036; p.hind_paw_rx = 0.055;
      p.neck_dx = 0.10; p.neck_z = 0.88; p.neck_len = 0.26; p.neck_angle = 35; p.neck_r0 = 0.13; p.neck_r1 = 0.08;
      p.skull_rx = 0.12; p.skull_ry = 0.10; p.skull_rz = 0.085; p.head_pitch = 10;
      p.snout_len = 0.25; p.snout_r0 = 0.06; p.snout_r1 = 0.024; p.jaw_r = 0.03;
      p.ear_len = 0.21; p.ear_w = 0.075; p.ear_t = 0.045; p.ear_pointed = true; p.ear_back = 10; p.ear_out = 25;
      p.mane = false;
      p.tail_kind = TailKind::kBushy; p.tail_z = 0.86; p.tail_r0 = 0.06; p.tail_r1 = 0.05; p.tail_rmax = 0.15;
      p.tail_angle0 = 22;
      { const double c[7] = {2, 0, -2, -4, -5, -6, -6}; std::copy(c, c + 7, p.tail_curve); }
      p.body = {0.60, 0.20, 0.04}; p.light = {0.90, 0.88, 0.84}; p.dark = {0.04, 0.03, 0.03}; p.accent = p.dark;
      p.light_chest = true; p.light_belly = true; p.dark_socks = true; p.light_face = false;
      break;
    case Species::kPuma:
      p.H = 0.70; p.length = 1.20; p.tail = 0.72;
      p.hip_z = 0.80; p.shoulder_z = 0.80; p.rump = 0.12;
      p.pelvis_rz = 0.16; p.pelvis_ry = 0.14; p.pelvis_dz = 0.02;
      p.belly_rz = 0.17; p.belly_ry = 0.14; p.belly_dz = -0.06;
      p.chest_rz = 0.21; p.chest_ry = 0.14; p.chest_dz = -0.01;
      p.torso_rx = 0.20; p.hump = 0;
      p.f1 = {0.0, 0.10, 0.80}; p.f2 = {-0.16, 0.12, 0.44}; p.f3 = {-0.10, 0.11, 0.13}; p.f4x = 0.035;
      p.fr1 = 0.10; p.fr2 = 0.065; p.fr3 = 0.05; p.fr4 = 0.046;
      p.h1 = {0.0, 0.10, 0.80}; p.h2 = {0.15, 0.12, 0.48}; p.h3 = {-0.09, 0.11, 0.22}; p.h4x = 0.045;
      p.hr1 = 0.13; p.hr2 = 0.07; p.hr3 = 0.05; p.hr4 = 0.046;
      p.hooves = false; p.paw_rx = 0.08; p.paw_ry = 0.065; p.paw_rz = 0.05; p.hind_paw_rx = 0.08;
      p.neck_dx = 0.10; p.neck_z = 0.84; p.neck_len = 0.20; p.neck_angle = 20; p.neck_r0 = 0.15; p.neck_r1 = 0.11;
      p.skull_rx = 0.11; p.skull_ry = 0.10; p.skull_rz = 0.095; p.head_pitch = 8;
      p.snout_len = 0.09; p.snout_r0 = 0.075; p.snout_r1 = 0.055; p.jaw_r = 0.045;
      p.ear_len = 0.08; p.ear_w = 0.05; p.ear_t = 0.03; p.ear_pointed = false; p.ear_back = 15; p.ear_out = 30;
      p.mane = false;
      p.tail_kind = TailKind::kTaper; p.tail_z = 0.86; p.tail_r0 = 0.065; p.tail_r1 = 0.05; p.tail_rmax = 0.065;
      p.tail_angle0 = 30;
      { const double c[7] = {6, 6, 0, -8, -14, -18, -18}; std::copy(c, c + 7, p.tail_curve); }  // J curve
      p.body = {0.52, 0.34, 0.18}; p.light = {0.85, 0.76, 0.62}; p.dark = {0.08, 0.06, 0.05}; p.accent = p.body;
      p.light_chest = true; p.light_belly = true; p.dark_socks = false; p.light_face = true;
      break;
    case Species::kBear:  // brown bear; H includes the hump
      p.H = 1.00; p.length = 1.75; p.tail = 0.12;
      p.hip_z = 0.66; p.shoulder_z = 0.64; p.rump = 0.16;
      p.pelvis_rz = 0.24; p.pelvis_ry = 0.24; p.pelvis_dz = 0.02;
      p.belly_rz = 0.27; p.belly_ry = 0.27; p.belly_dz = -0.03;
      p.chest_rz = 0.28; p.chest_ry = 0.25; p.chest_dz = -0.02;
      p.torso_rx = 0.26; p.hump = 0.10;
      p.f1 = {0.0, 0.16, 0.70}; p.f2 = {-0.15, 0.19, 0.36}; p.f3 = {-0.06, 0.18, 0.10}; p.f4x = 0.05;
      p.fr1 = 0.15; p.fr2 = 0.11; p.fr3 = 0.09; p.fr4 = 0.085;
      p.h1 = {0.0, 0.16, 0.66}; p.h2 = {0.12, 0.18, 0.38}; p.h3 = {-0.08, 0.17, 0.12}; p.h4x = 0.10;
      p.hr1 = 0.17; p.hr2 = 0.12; p.hr3 = 0.09; p.hr4 = 0.085;
      p.hooves = false; p.paw_rx = 0.11; p.paw_ry = 0.09; p.paw_rz = 0.06; p.hind_paw_rx = 0.16;
      p.neck_dx = 0.08; p.neck_z = 0.66; p.neck_len = 0.25; p.neck_angle = 10; p.neck_r0 = 0.22; p.neck_r1 = 0.16;
      p.skull_rx = 0.15; p.skull_ry = 0.13; p.skull_rz = 0.12; p.head_pitch = 14;
      p.snout_len = 0.17; p.snout_r0 = 0.095; p.snout_r1 = 0.06; p.jaw_r = 0.06;
      p.ear_len = 0.08; p.ear_w = 0.06; p.ear_t = 0.035; p.ear_pointed = false; p.ear_back = 10; p.ear_out = 35;
      p.mane = false;
      p.tail_kind = TailKind::kStub; p.tail_z = 0.80; p.tail_r0 = 0.06; p.tail_r1 = 0.04; p.tail_rmax = 0.06;
      p.tail_angle0 = 40;
      { const double c[7] = {0, 0, 0, 0, 0, 0, 0}; std::copy(c, c + 7, p.tail_curve); }
      p.body = {0.20, 0.11, 0.05}; p.light = {0.36, 0.23, 0.12}; p.dark = {0.04, 0.03, 0.02}; p.accent = p.body;
      p.light_chest = false; p.light_belly = false; p.dark_socks = true; p.light_face = true;
      break;
    case Species::kHorse:
      p.H = 1.60; p.length = 2.30; p.tail = 0.60;
      p.hip_z = 0.86; p.shoulder_z = 0.88; p.rump = 0.10;
      p.pelvis_rz = 0.17; p.pelvis_ry = 0.17; p.pelvis_dz = 0.0;
      p.belly_rz = 0.21; p.belly_ry = 0.19; p.belly_dz = -0.08;
      p.chest_rz = 0.24; p.chest_ry = 0.15; p.chest_dz = -0.12;
      p.torso_rx = 0.17; p.hump = 0;
      p.f1 = {0.0, 0.09, 0.88}; p.f2 = {-0.15, 0.10, 0.56}; p.f3 = {-0.12, 0.09, 0.30}; p.f4x = 0.03;
      p.fr1 = 0.09; p.fr2 = 0.055; p.fr3 = 0.038; p.fr4 = 0.03;
      p.h1 = {0.0, 0.09, 0.86}; p.h2 = {0.12, 0.11, 0.60}; p.h3 = {-0.10, 0.09, 0.34}; p.h4x = 0.04;
      p.hr1 = 0.12; p.hr2 = 0.06; p.hr3 = 0.038; p.hr4 = 0.03;
      p.hooves = true; p.paw_rx = 0.032; p.paw_ry = 0.04; p.paw_rz = 0.05; p.hind_paw_rx = 0.028;
      p.neck_dx = 0.07; p.neck_z = 0.86; p.neck_len = 0.42; p.neck_angle = 55; p.neck_r0 = 0.15; p.neck_r1 = 0.065;
      p.skull_rx = 0.10; p.skull_ry = 0.062; p.skull_rz = 0.075; p.head_pitch = 50;
      p.snout_len = 0.26; p.snout_r0 = 0.075; p.snout_r1 = 0.055; p.jaw_r = 0.065;
      p.ear_len = 0.085; p.ear_w = 0.028; p.ear_t = 0.02; p.ear_pointed = true; p.ear_back = 5; p.ear_out = 15;
      p.mane = true;
      p.tail_kind = TailKind::kHair; p.tail_z = 0.97; p.tail_r0 = 0.04; p.tail_r1 = 0.06; p.tail_rmax = 0.07;
      p.tail_angle0 = 55;
      { const double c[7] = {8, 6, 4, 0, -2, -2, -2}; std::copy(c, c + 7, p.tail_curve); }
      p.body = {0.36, 0.15, 0.06}; p.light = {0.60, 0.42, 0.28}; p.dark = {0.03, 0.025, 0.02};
      p.accent = {0.08, 0.05, 0.035};
      p.light_chest = false; p.light_belly = false; p.dark_socks = true; p.light_face = false;
      break;
  }
  return p;
}

// ---- primitives and skeleton of one identity ----------------------------------------------------

// The body of one identity: the SDF union (geometry/sdf.h; a primitive's tag is the joint that
// moves it), a preview colour per primitive, and what the builder needs besides.
struct Built {
  MatX3d joints = MatX3d::Zero(kAnimalNumJoints, 3);  // 35×3 (units of H until ScaleToMetres)
  geometry::SdfUnion body;
  std::vector<Vec3d> colors;  // per primitive, linear RGB
  std::vector<Vec3d> eyes;    // eye centres (colouring only)
  double eye_r = 0;
  double nose_x = 0;
};

// Colours of one identity.
struct Palette {
  Vec3d body, light, dark;
};

Vec3d Mirror(const Vec3d& v) { return {v.x(), -v.y(), v.z()}; }

void AddEllipsoid(Built* out, const Vec3d& centre, const Vec3d& radii, int owner, const Vec3d& color, double blend,
                  const Mat3d& frame = Mat3d::Identity()) {
  out->body.Add(geometry::SdfPrimitive::Ellipsoid(centre, radii, blend, owner, frame));
  out->colors.push_back(color);
}

// Round cone from a (radius ra) to b (radius rb), squashed by `squash` along the axes of
// geometry::FrameAlong(b − a, squash_hint) about a; the end points stay at a and b.
void AddCone(Built* out, const Vec3d& a, const Vec3d& b, double ra, double rb, int owner, const Vec3d& color,
             double blend, const Vec3d& squash = Vec3d::Ones(), const Vec3d& squash_hint = Vec3d::UnitY()) {
  // Keep the cone well-defined: |ra − rb| must stay below the length.
  const double len = (b - a).norm();
  const double rb_clamped = std::clamp(rb, ra - 0.95 * len, ra + 0.95 * len);
  const Mat3d frame = geometry::FrameAlong(b - a, squash_hint);
  // Unsquashed end such that the squash carries it onto b (squash.x() = 1: b itself).
  const Vec3d end = a + frame * (frame.transpose() * (b - a)).cwiseQuotient(squash);
  geometry::SdfPrimitive cone = geometry::SdfPrimitive::RoundCone(a, end, ra, rb_clamped, blend, owner);
  for (int axis = 0; axis < 3; ++axis)
    if (squash[axis] != 1.0) cone.Squash(frame.col(axis), squash[axis]);
  out->body.Add(cone);
  out->colors.push_back(color);
}

// Spine joints 0..6 from the hip (x = 0) to the shoulder (x = torso), the torso volumes along
// them, rump, brisket and the bear's hump. Units of H.
void AssembleTorso(const SpeciesParams& p, double torso, const Palette& c, Built* out) {
  const double kt = 0.06;  // torso blend radius (units of H)
  const double spine_frac[7] = {0.0, 0.13, 0.30, 0.45, 0.60, 0.80, 1.0};
  for (int j = 0; j < 7; ++j) {
    const double f = spine_frac[j];
    out->joints.row(j) = Vec3d(torso * f, 0, p.hip_z + (p.shoulder_z - p.hip_z) * f).transpose();
  }
  auto lerp3 = [](double a, double b, double cc, double f) {  // pelvis (0) → belly (0.5) → chest (1)
    return f < 0.5 ? a + (b - a) * f / 0.5 : b + (cc - b) * (f - 0.5) / 0.5;
  };
  for (int j = 0; j < 7; ++j) {
    const double f = spine_frac[j];
    const double rz = lerp3(p.pelvis_rz, p.belly_rz, p.chest_rz, f);
    const double ry = lerp3(p.pelvis_ry, p.belly_ry, p.chest_ry, f);
    const double dz = lerp3(p.pelvis_dz, p.belly_dz, p.chest_dz, f);
    const Vec3d centre = Vec3d(out->joints.row(j)) + Vec3d(0, 0, dz);
    AddEllipsoid(out, centre, Vec3d(p.torso_rx, ry, rz), j, c.body, kt);
  }
  // Rump behind the hip, brisket in front of the chest.
  AddEllipsoid(out, Vec3d(-0.06, 0, p.hip_z + p.pelvis_dz + 0.01), Vec3d(0.12, p.pelvis_ry * 0.9, p.pelvis_rz * 0.9), 0,
               c.body, kt);
  const Vec3d brisket = Vec3d(torso + 0.07, 0, p.shoulder_z + p.chest_dz - 0.02);
  AddEllipsoid(out, brisket, Vec3d(0.09, p.chest_ry * 0.7, p.chest_rz * 0.6), 6, p.light_chest ? c.light : c.body, kt);
  if (p.hump > 0) {
    const Vec3d top = Vec3d(torso - 0.06, 0, p.shoulder_z + p.chest_dz + p.chest_rz + p.hump - 0.14);
    AddEllipsoid(out, top, Vec3d(0.24, p.chest_ry * 0.7, 0.14), 6, c.body, kt);
    AddEllipsoid(out, top + Vec3d(-0.2, 0, -0.05), Vec3d(0.2, p.chest_ry * 0.75, 0.12), 5, c.body, kt);
  }
}

// A paw (ellipsoid and two toes) or a hoof (cone to the ground) at the foot joint.
void AssembleFoot(const SpeciesParams& p, const Vec3d& foot, bool front, int owner, const Vec3d& color,
                  const Palette& c, Built* out) {
  if (p.hooves) {
    // Hoof: a cone widening to the ground, flat sole (ground clip), dark horn.
    AddCone(out, foot + Vec3d(0, 0, 0.01), Vec3d(foot.x() + 0.012, foot.y(), -0.01), p.paw_rx, p.paw_ry, owner, c.dark,
            0.008);
    return;
  }
  const double rx = front ? p.paw_rx : p.hind_paw_rx;
  const Vec3d centre = foot + Vec3d(front ? 0.02 : (rx - p.paw_rx) * 0.7 + 0.02, 0, -0.15 * p.paw_rz);
  AddEllipsoid(out, centre, Vec3d(rx, p.paw_ry, p.paw_rz), owner, color, 0.025);
  // Toes: two small bumps at the front of the paw.
  for (int toe = -1; toe <= 1; toe += 2) {
    const Vec3d tc = centre + Vec3d(rx * 0.7, toe * p.paw_ry * 0.4, -0.2 * p.paw_rz);
    AddEllipsoid(out, tc, Vec3d(rx * 0.35, p.paw_ry * 0.42, p.paw_rz * 0.7), owner, color, 0.012);
  }
}

// Front and hind leg of one side (0 = left, 1 = right): joints, limb cones, shoulder / haunch
// volumes, feet.
void AssembleLegs(const SpeciesParams& p, double torso, int side, const Palette& c, Built* out) {
  auto S = [&](const Vec3d& v) { return side == 0 ? v : Mirror(v); };
  const Vec3d lower_c = p.dark_socks ? p.accent : c.body;
  const double kl = 0.03;
  const double foot_z = p.paw_rz;  // foot joint: paw centre / hoof top
  // Front.
  const int* fc = kAnimalLegChains[side];
  const Vec3d f1 = S(Vec3d(torso + p.f1.x(), p.f1.y(), p.f1.z()));
  const Vec3d f2 = S(Vec3d(torso + p.f2.x(), p.f2.y(), p.f2.z()));
  const Vec3d f3 = S(Vec3d(torso + p.f3.x(), p.f3.y(), p.f3.z()));
  const Vec3d f4 = S(Vec3d(torso + p.f3.x() + p.f4x, p.f3.y(), foot_z));
  out->joints.row(fc[0]) = f1.transpose();
  out->joints.row(fc[1]) = f2.transpose();
  out->joints.row(fc[2]) = f3.transpose();
  out->joints.row(fc[3]) = f4.transpose();
  // Upper arm starts a quarter down the bone: the scapula top lies inside the torso.
  AddCone(out, f1 + 0.25 * (f2 - f1), f2, p.fr1, p.fr2, fc[0], c.body, 0.05);
  AddEllipsoid(out, f1 + 0.55 * (f2 - f1) + Vec3d(0.02, 0, 0), Vec3d(0.11, p.fr1 * 0.9, 0.16), fc[0], c.body, 0.05,
               geometry::FrameAlong(f2 - f1, Vec3d::UnitX()));
  AddCone(out, f2, f3, p.fr2, p.fr3, fc[1], c.body, kl);
  AddCone(out, f3, f4, p.fr3, p.fr4, fc[2], lower_c, kl);
  // Hind.
  const int* hc = kAnimalLegChains[2 + side];
  const Vec3d h1 = S(p.h1);
  const Vec3d h2 = S(p.h2);
  const Vec3d h3 = S(p.h3);
  const Vec3d h4 = S(Vec3d(p.h3.x() + p.h4x, p.h3.y(), foot_z));
  out->joints.row(hc[0]) = h1.transpose();
  out->joints.row(hc[1]) = h2.transpose();
  out->joints.row(hc[2]) = h3.transpose();
  out->joints.row(hc[3]) = h4.transpose();
  // Thigh: a thick cone from the hip to the knee, plus the haunch.
  AddCone(out, h1 + Vec3d(-0.03, 0, 0.02), h2, p.hr1, p.hr2, hc[0], c.body, 0.05);
  AddEllipsoid(out, h1 + 0.45 * (h2 - h1) + Vec3d(-0.04, 0, 0), Vec3d(p.hr1 * 1.1, p.hr1 * 0.75, p.hr1 * 1.6), hc[0],
               c.body, 0.05);
  AddCone(out, h2, h3, p.hr2, p.hr3, hc[1], c.body, kl);
  AddCone(out, h3, h4, p.hr3, p.hr4, hc[2], lower_c, kl);
  AssembleFoot(p, f4, /*front=*/true, fc[3], lower_c, c, out);
  AssembleFoot(p, h4, /*front=*/false, hc[3], lower_c, c, out);
}

// Ears on the skull: joint at the base, a flattened pointed cone or a flattened round ellipsoid.
void AssembleEars(const SpeciesParams& p, const Vec3d& head, const Vec3d& snout_dir, const Vec3d& up_dir,
                  const Palette& c, Built* out) {
  for (int side = 0; side < 2; ++side) {
    const double sy = side == 0 ? 1 : -1;
    const int ear = side == 0 ? 33 : 34;
    const Vec3d base = head - 0.30 * p.skull_rx * snout_dir + 0.70 * p.skull_rz * up_dir + Vec3d(0, sy * 0.50 * p.skull_ry, 0);
    out->joints.row(ear) = base.transpose();
    const double back = Deg(p.ear_back), out_a = Deg(p.ear_out);
    const Vec3d dir = Vec3d(-std::sin(back), sy * std::sin(out_a), std::cos(back) * std::cos(out_a)).normalized();
    const Vec3d tip = base + p.ear_len * dir;
    if (p.ear_pointed) {
      // Flattened cone: thin along the ear's front-back axis (x, roughly).
      AddCone(out, base, tip, p.ear_w, 0.006, ear, c.body, 0.02, Vec3d(1, p.ear_t / p.ear_w, 1), Vec3d::UnitX());
    } else {
      AddEllipsoid(out, base + 0.45 * p.ear_len * dir, Vec3d(p.ear_len * 0.55, p.ear_w, p.ear_t), ear, c.body, 0.02,
                   geometry::FrameAlong(dir, Vec3d(0, sy, 0)));
    }
  }
}

// Neck, head (skull, snout, nose, jaw), eyes, ears and the horse's mane.
void AssembleHead(const SpeciesParams& p, double torso, const Palette& c, Built* out) {
  const double kt = 0.06;
  const Vec3d neck = Vec3d(torso + p.neck_dx, 0, p.neck_z);
  const double na = Deg(p.neck_angle);
  const Vec3d head = neck + p.neck_len * Vec3d(std::cos(na), 0, std::sin(na));
  out->joints.row(15) = neck.transpose();
  out->joints.row(16) = head.transpose();
  AddCone(out, neck + Vec3d(-0.06, 0, -0.06), head + Vec3d(-0.02, 0, -0.01), p.neck_r0, p.neck_r1, 15, c.body, kt);
  // Throat / underside of the neck.
  AddEllipsoid(out, 0.5 * (neck + head) + Vec3d(0.01, 0, -0.35 * p.neck_r0),
               Vec3d(p.neck_len * 0.4, p.neck_r1 * 0.8, p.neck_r0 * 0.45), 15, p.light_chest ? c.light : c.body, 0.05,
               geometry::FrameAlong(head - neck, Vec3d::UnitY()));
  const double hp = Deg(p.head_pitch);
  const Vec3d snout_dir(std::cos(hp), 0, -std::sin(hp));
  const Vec3d up_dir(std::sin(hp), 0, std::cos(hp));  // head's up, perpendicular to the snout
  AddEllipsoid(out, head, Vec3d(p.skull_rx, p.skull_ry, p.skull_rz), 16, c.body, 0.04,
               geometry::FrameAlong(snout_dir, Vec3d::UnitY()));
  const Vec3d snout_base = head + 0.45 * p.skull_rx * snout_dir + 0.1 * p.skull_rz * up_dir;
  const Vec3d snout_tip = head + (0.45 * p.skull_rx + p.snout_len) * snout_dir - 0.05 * p.skull_rz * up_dir;
  const Vec3d face_c = p.light_face ? Vec3d(0.5 * (c.body + c.light)) : c.body;
  AddCone(out, snout_base, snout_tip, p.snout_r0, p.snout_r1, 16, face_c, 0.035, Vec3d(1, 0.95, 0.85), Vec3d::UnitY());
  const double nose_r = p.snout_r1 * 0.9;
  AddEllipsoid(out, snout_tip + 0.35 * p.snout_r1 * snout_dir + 0.3 * p.snout_r1 * up_dir,
               Vec3d(nose_r * 0.7, nose_r * 1.0, nose_r * 0.8), 16, c.dark, 0.012,
               geometry::FrameAlong(snout_dir, Vec3d::UnitY()));
  const Vec3d mouth = head + (0.45 * p.skull_rx + 0.75 * p.snout_len) * snout_dir - (p.snout_r0 * 0.75) * up_dir;
  out->joints.row(32) = mouth.transpose();
  AddCone(out, head + 0.2 * p.skull_rx * snout_dir - 0.5 * p.skull_rz * up_dir, mouth, p.jaw_r * 1.4, p.jaw_r, 32,
          face_c, 0.03);
  out->nose_x = std::max({snout_tip.x() + 0.35 * p.snout_r1 * snout_dir.x() + nose_r * 0.7, snout_tip.x() + p.snout_r1,
                          head.x() + p.skull_rx});
  // Eyes (colour only): on the skull's front-upper side.
  for (int side = 0; side < 2; ++side) {
    const double sy = side == 0 ? 1 : -1;
    out->eyes.push_back(head + 0.55 * p.skull_rx * snout_dir + 0.35 * p.skull_rz * up_dir +
                        Vec3d(0, sy * 0.62 * p.skull_ry, 0));
  }
  out->eye_r = 0.028 * (p.skull_rz / 0.09);
  AssembleEars(p, head, snout_dir, up_dir, c, out);
  // Mane: a laterally thin ridge along the top of the neck, plus a forelock.
  if (p.mane) {
    const Vec3d neck_up = Vec3d(-std::sin(na), 0, std::cos(na));
    const Vec3d m0 = neck + Vec3d(0.03, 0, -0.04) + 0.9 * p.neck_r0 * neck_up;
    const Vec3d m1 = head + Vec3d(-0.03, 0, 0) + 1.05 * p.neck_r1 * neck_up;
    AddCone(out, m0, m1, 0.06, 0.045, 15, c.dark, 0.015, Vec3d(1, 0.32, 1), Vec3d::UnitY());
  }
}

// Tail radius at s ∈ [0, 1] along the tail (units of H).
double TailRadius(const SpeciesParams& p, double s) {
  switch (p.tail_kind) {
    case TailKind::kBushy: {
      const double grow = std::min(1.0, s / 0.45);
      const double shrink = s > 0.8 ? (s - 0.8) / 0.2 : 0.0;
      return p.tail_r0 + (p.tail_rmax - p.tail_r0) * std::sin(0.5 * std::numbers::pi * grow) * (1 - 0.55 * shrink * shrink);
    }
    case TailKind::kHair: return p.tail_r0 + (p.tail_rmax - p.tail_r0) * std::sqrt(s) - 0.03 * std::pow(s, 4);
    default: return p.tail_r0 + (p.tail_r1 - p.tail_r0) * s;
  }
}

// Tail: 7 joints along a curve (tail length `tail` in units of H), a cone per segment.
void AssembleTail(const SpeciesParams& p, double tail, const Palette& c, Built* out) {
  const int n = 7;
  Vec3d pos(-p.rump, 0, p.tail_z);
  double angle = Deg(p.tail_angle0);  // below horizontal, pointing backwards (−x)
  std::vector<Vec3d> pts;
  for (int i = 0; i <= n; ++i) {
    pts.push_back(pos);
    if (i < n) {
      angle += Deg(p.tail_curve[i]);
      pos += (tail / n) * Vec3d(-std::cos(angle), 0, -std::sin(angle));
    }
  }
  for (int i = 0; i < n; ++i) out->joints.row(25 + i) = pts[i].transpose();
  for (int i = 0; i < n; ++i) {
    const double s0 = double(i) / n, s1 = double(i + 1) / n;
    Vec3d color = c.body;
    if (p.tail_kind == TailKind::kHair) color = c.dark;
    if (p.tail_kind == TailKind::kBushy && i >= n - 1) color = c.light;
    if (p.tail_kind == TailKind::kTaper && i >= n - 1 && p.accent != p.light && p.dark_socks == false) color = c.dark;
    const double squash = p.tail_kind == TailKind::kHair ? 0.55 : 1.0;
    const double blend = p.tail_kind == TailKind::kStub ? 0.05 : (p.tail_kind == TailKind::kBushy ? 0.08 : 0.03);
    AddCone(out, pts[i], pts[i + 1], TailRadius(p, s0), TailRadius(p, s1), 25 + i, color, blend, Vec3d(1, squash, 1),
            Vec3d::UnitY());
  }
  if (p.tail_kind == TailKind::kStub)
    AddEllipsoid(out, pts[0] + Vec3d(-0.04, 0, -0.01), Vec3d(0.08, 0.07, 0.07), 25, c.body, 0.05);
}

// Units of H → metres.
void ScaleToMetres(double H, Built* out) {
  out->joints *= H;
  out->body.Scale(H);
  for (Vec3d& e : out->eyes) e *= H;
  out->eye_r *= H;
  out->nose_x *= H;
}

// Builds the skeleton and primitives for proportions `p` with shoulder height `H` (metres) and
// hip-to-shoulder length `torso` (units of H). Everything is placed in units of H, then scaled;
// the body is clipped by the ground plane (flat soles).
Built Assemble(const SpeciesParams& p, double H, double torso, double tail_len_m, Rng& color_rng) {
  Built out;
  const Vec3d tint = Vec3d::Ones() + 0.06 * Vec3d(color_rng.Symmetric(), color_rng.Symmetric(), color_rng.Symmetric());
  const Palette palette{p.body.cwiseProduct(tint).cwiseMin(1.0), p.light, p.dark};
  AssembleTorso(p, torso, palette, &out);
  for (int side = 0; side < 2; ++side) AssembleLegs(p, torso, side, palette, &out);
  AssembleHead(p, torso, palette, &out);
  AssembleTail(p, tail_len_m / H, palette, &out);
  out.body.ClipBelow(0.0);
  ScaleToMetres(H, &out);
  return out;
}

// Meshing options of a body at level-set voxel size `voxel`: its bounds plus 3 voxels.
geometry::ImplicitMeshOptions BodyMeshOptions(const geometry::SdfUnion& body, double voxel) {
  geometry::ImplicitMeshOptions o;
  o.voxel_size = voxel;
  body.Bounds(&o.lo, &o.hi, 3 * voxel);
  // Voxels never lie on z = 0 (the flat soles): the box starts half a voxel off the ground.
  o.lo.z() = -3.5 * voxel;
  return o;
}

// Level-set voxel size for about `target_vertices` raw OpenVDB vertices: the count of a coarse
// pass scales with 1/voxel².
double CalibratedVoxel(const geometry::SdfUnion& body, double H, int target_vertices) {
  const geometry::ImplicitMeshOptions o = BodyMeshOptions(body, H / 40.0);
  const Mesh coarse = geometry::PolygonizeLevelSet([&](const Vec3d& x) { return body.Eval(x); }, o);
  return o.voxel_size * std::sqrt(static_cast<double>(coarse.num_vertices()) / target_vertices);
}

// The rest mesh: OpenVDB level set at a voxel giving ~25 % more vertices than asked, CGAL
// simplification to exactly `target_vertices` (edges ≤ 4 voxels), Newton projection onto the
// zero level set (moves ≤ 1 voxel).
Mesh MeshBody(const geometry::SdfUnion& body, double H, int target_vertices, double* voxel) {
  *voxel = CalibratedVoxel(body, H, target_vertices + target_vertices / 4);
  geometry::ImplicitMeshOptions o = BodyMeshOptions(body, *voxel);
  o.target_vertices = target_vertices;
  o.max_edge_length = 4 * *voxel;
  return geometry::MeshImplicit([&](const Vec3d& x) { return body.Eval(x); }, o);
}

// Sizes of one identity: the typical adult, ±6 % (tail ±8 %), kept inside the species range.
AnimalSizes DrawSizes(const SpeciesParams& p, const SpeciesSizeRange& range, Rng& rng) {
  AnimalSizes s;
  // The blended surface sits up to ~4 % above the skeleton's nominal withers: keep a margin.
  s.shoulder_height = std::clamp(p.H * (1 + 0.06 * rng.Symmetric()), range.shoulder_min * 1.02, range.shoulder_max / 1.05);
  s.head_body_length = std::clamp(p.length * (1 + 0.06 * rng.Symmetric()), range.length_min * 1.02, range.length_max / 1.02);
  s.tail_length = std::clamp(p.tail * (1 + 0.08 * rng.Symmetric()), range.tail_min * 1.02, range.tail_max / 1.02);
  return s;
}

// Assembles the body with the torso length (units of H) for which nose tip − tail base equals
// the drawn head–body length (the head and rump scale with H: one linear correction).
Built AssembleWithLength(const SpeciesParams& p, const AnimalSizes& sizes, const Rng& color_rng, Species species) {
  const double H = sizes.shoulder_height;
  double torso = 0.8;
  Rng rng1 = color_rng;
  const Built first = Assemble(p, H, torso, sizes.tail_length, rng1);
  torso += (sizes.head_body_length - (first.nose_x - first.joints(25, 0))) / H;
  PAW4D_CHECK(torso > 0.3, "torso too short for {}", SpeciesName(species));
  Rng rng2 = color_rng;
  return Assemble(p, H, torso, sizes.tail_length, rng2);
}

// Raw skinning weights (V × 35) and colours (V × 3) from the primitives' values at each vertex:
// soft ownership exp(−(d − d_min) / τ) summed per owning joint (τ_skin = 0.025 H) or blended
// per primitive colour (τ_colour = 0.006 H).
void SoftOwnership(const Built& built, const MatX3d& verts, double H, MatXd* weights, MatX3d* colors) {
  const std::vector<geometry::SdfPrimitive>& prims = built.body.primitives();
  const double tau_skin = 0.025 * H, tau_color = 0.006 * H;
  const int nv = static_cast<int>(verts.rows());
  *weights = MatXd::Zero(nv, kAnimalNumJoints);
  colors->resize(nv, 3);
  tbb::parallel_for(0, nv, [&](int v) {
    const Vec3d x = verts.row(v).transpose();
    std::vector<double> d(prims.size());
    double dmin = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < prims.size(); ++i) {
      d[i] = prims[i].Eval(x);
      dmin = std::min(dmin, d[i]);
    }
    Vec3d c = Vec3d::Zero();
    double cw = 0;
    for (size_t i = 0; i < prims.size(); ++i) {
      (*weights)(v, prims[i].tag) += std::exp(-(d[i] - dmin) / tau_skin);
      const double wc = std::exp(-(d[i] - dmin) / tau_color);
      c += wc * built.colors[i];
      cw += wc;
    }
    colors->row(v) = (c / cw).transpose();
  });
}

// Rows normalised, then `passes` rounds of w ← ½ w + ½ mean over the mesh neighbours.
void SmoothWeights(const MatX3i& faces, int passes, MatXd* weights) {
  const int nv = static_cast<int>(weights->rows());
  const std::vector<std::vector<int>> nbr = geometry::VertexNeighbours(faces, nv);
  for (int v = 0; v < nv; ++v) weights->row(v) /= weights->row(v).sum();
  for (int it = 0; it < passes; ++it) {
    MatXd next = *weights;
    tbb::parallel_for(0, nv, [&](int v) {
      if (nbr[v].empty()) return;
      Eigen::RowVectorXd mean = Eigen::RowVectorXd::Zero(kAnimalNumJoints);
      for (int u : nbr[v]) mean += weights->row(u);
      next.row(v) = 0.5 * weights->row(v) + 0.5 * mean / static_cast<double>(nbr[v].size());
    });
    weights->swap(next);
  }
}

// Soles move rigidly with the lower leg segment: near the ground, a leg vertex's weight goes to
// that leg's leg3 and foot joints only (which share one rotation while the foot is planted), so
// planted paws do not slide; blended back to the smooth weights between 1 and 2 paw heights.
void RigidSoles(const MatX3d& verts, const MatX3d& rest_joints, MatXd* weights) {
  for (int v = 0; v < verts.rows(); ++v) {
    const double z = verts(v, 2);
    int leg = -1;
    for (int l = 0; l < 4 && leg < 0; ++l) {
      const double foot_z = rest_joints(kAnimalLegChains[l][3], 2);
      if (z > 2.0 * foot_z) continue;
      int dominant = 0;
      weights->row(v).maxCoeff(&dominant);
      for (int c = 0; c < 4; ++c)
        if (kAnimalLegChains[l][c] == dominant) leg = l;
    }
    if (leg < 0) continue;
    const int leg3 = kAnimalLegChains[leg][2], foot = kAnimalLegChains[leg][3];
    const double foot_z = rest_joints(foot, 2);
    const double t = std::clamp((z - foot_z) / foot_z, 0.0, 1.0);
    const double s = t * t * (3 - 2 * t);  // 0 at the foot joint height and below, 1 at twice it
    Eigen::RowVectorXd rigid = Eigen::RowVectorXd::Zero(kAnimalNumJoints);
    const double lower = (*weights)(v, leg3) + (*weights)(v, foot);
    if (lower > 1e-9) {
      rigid(leg3) = (*weights)(v, leg3) / lower;
      rigid(foot) = (*weights)(v, foot) / lower;
    } else {
      rigid(foot) = 1;
    }
    weights->row(v) = s * weights->row(v) / weights->row(v).sum() + (1 - s) * rigid;
  }
}

// The 4 largest weights per vertex (ties: lower joint first), renormalised.
void KeepTopFourInfluences(const MatXd& weights, Animal* animal) {
  const int nv = static_cast<int>(weights.rows());
  animal->skin_joints.setZero(nv, 4);
  animal->skin_weights.setZero(nv, 4);
  for (int v = 0; v < nv; ++v) {
    std::array<int, kAnimalNumJoints> order;
    std::iota(order.begin(), order.end(), 0);
    std::partial_sort(order.begin(), order.begin() + 4, order.end(), [&](int a, int b) {
      return weights(v, a) != weights(v, b) ? weights(v, a) > weights(v, b) : a < b;
    });
    double sum = 0;
    for (int s = 0; s < 4; ++s) sum += weights(v, order[s]);
    for (int s = 0; s < 4; ++s) {
      animal->skin_joints(v, s) = order[s];
      animal->skin_weights(v, s) = weights(v, order[s]) / sum;
    }
  }
}

// Colour details: dark eyes, lighter underside of the torso.
void PaintDetails(const SpeciesParams& p, const Built& built, double voxel, const Animal& animal, MatX3d* colors) {
  const MatX3d& verts = animal.rest_vertices;
  for (int v = 0; v < verts.rows(); ++v) {
    const Vec3d x = verts.row(v).transpose();
    for (const Vec3d& e : built.eyes)
      if ((x - e).norm() < built.eye_r) colors->row(v) = p.dark.transpose();
  }
  if (!p.light_belly) return;
  for (int v = 0; v < verts.rows(); ++v) {
    if (animal.skin_joints(v, 0) > 6) continue;
    const Vec3d n = built.body.Gradient(verts.row(v).transpose(), voxel * 0.5).normalized();
    const double t = std::clamp((-n.z() - 0.55) / 0.3, 0.0, 1.0);
    colors->row(v) = ((1 - t) * colors->row(v).transpose() + t * p.light).transpose();
  }
}

}  // namespace

// ---- public -------------------------------------------------------------------------------------

const char* SpeciesName(Species species) {
  switch (species) {
    case Species::kDog: return "dog";
    case Species::kFox: return "fox";
    case Species::kPuma: return "puma";
    case Species::kBear: return "bear";
    case Species::kHorse: return "horse";
  }
  return "?";
}

const char* SpeciesObjectWord(Species species) {
  switch (species) {
    case Species::kDog: return "doggie";
    case Species::kFox: return "fox";
    case Species::kPuma: return "puma";
    case Species::kBear: return "bear";
    case Species::kHorse: return "horse";
  }
  return "?";
}

std::vector<Species> AllSpecies() { return {Species::kDog, Species::kFox, Species::kPuma, Species::kBear, Species::kHorse}; }

Species ParseSpecies(std::string_view name) {
  std::string lower(name);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (Species s : AllSpecies())
    if (lower == SpeciesName(s)) return s;
  throw ValueError("", fmt::format("unknown species '{}'", name), "use one of dog, fox, puma, bear, horse");
}

const std::array<int, kAnimalNumJoints>& AnimalJointParents() {
  static const std::array<int, kAnimalNumJoints> parents = {-1, 0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  6,
                                                            11, 12, 13, 6,  15, 0,  17, 18, 19, 0,  21, 22,
                                                            23, 0,  25, 26, 27, 28, 29, 30, 16, 16, 16};
  return parents;
}

SpeciesSizeRange SizeRange(Species species) {
  switch (species) {
    case Species::kFox: return {0.35, 0.50, 0.45, 0.90, 0.30, 0.55};
    case Species::kDog: return {0.50, 0.65, 0.80, 1.10, 0.25, 0.40};
    case Species::kPuma: return {0.60, 0.90, 1.00, 1.50, 0.60, 0.90};
    case Species::kBear: return {0.90, 1.50, 1.50, 2.50, 0.06, 0.20};
    case Species::kHorse: return {1.40, 1.70, 2.00, 2.40, 0.40, 0.80};
  }
  return {};
}

std::string MakeObjectId(Species species, uint64_t seed, int identity_index) {
  Rng rng(IdentitySeed(species, seed, identity_index) ^ 0x5DEECE66Dull);
  const char* letters = "ABCDEFGHJKLMNPQRSTUVWXYZ";  // no I / O (read as digits)
  const char letter = letters[rng.Next() % 24];
  const char digit = static_cast<char>('0' + rng.Next() % 10);
  return std::string(SpeciesObjectWord(species)) + letter + digit;
}

Animal BuildAnimal(Species species, uint64_t seed, int identity_index, const AnimalBuildOptions& options) {
  options.Check();
  const SpeciesParams p = ParamsFor(species);
  Rng rng(IdentitySeed(species, seed, identity_index));
  Animal animal;
  animal.species = species;
  animal.seed = seed;
  animal.object_id = MakeObjectId(species, seed, identity_index);
  const AnimalSizes drawn = DrawSizes(p, SizeRange(species), rng);
  const Built built = AssembleWithLength(p, drawn, rng, species);
  const double H = drawn.shoulder_height;
  animal.sizes = drawn;
  animal.sizes.head_body_length = built.nose_x - built.joints(25, 0);
  animal.rest_joints = built.joints;

  const Mesh mesh = MeshBody(built.body, H, options.target_vertices, &animal.grid_spacing);
  animal.rest_vertices = mesh.vertices;
  animal.faces = mesh.faces;

  // Skinning and colour from the primitives' values (soft ownership), smoothed over the mesh.
  MatXd weights;
  MatX3d colors;
  SoftOwnership(built, animal.rest_vertices, H, &weights, &colors);
  SmoothWeights(animal.faces, 4, &weights);
  RigidSoles(animal.rest_vertices, animal.rest_joints, &weights);
  KeepTopFourInfluences(weights, &animal);
  PaintDetails(p, built, animal.grid_spacing, animal, &colors);
  animal.colors = colors;
  for (int leg = 0; leg < 4; ++leg) {
    const int foot = kAnimalLegChains[leg][3];
    for (int v = 0; v < animal.num_vertices(); ++v)
      if (animal.skin_joints(v, 0) == foot) animal.paw_vertices[leg].push_back(v);
  }
  return animal;
}

AnimalMeasurements MeasureAnimal(const Animal& animal) {
  AnimalMeasurements m;
  const double withers_x = animal.rest_joints(6, 0);
  m.withers_height = 0;
  m.min_z = animal.rest_vertices.col(2).minCoeff();
  for (int v = 0; v < animal.num_vertices(); ++v) {
    const int j = animal.skin_joints(v, 0);
    const bool torso = j <= 15;  // spine, front legs, neck (not the head, mane or tail)
    if (torso && std::abs(animal.rest_vertices(v, 0) - withers_x) < 0.03)
      m.withers_height = std::max(m.withers_height, animal.rest_vertices(v, 2));
  }
  m.head_body_length = animal.rest_vertices.col(0).maxCoeff() - animal.rest_joints(25, 0);
  return m;
}

void AnimalBuildOptions::Check() const {
  RequireInRange("--vertices", target_vertices, 1000, 200000, "use 9000");
}

}  // namespace paw4d::gen
