// Procedural animation of the built-in animals; see animal_motion.h.
#include "dataset_gen/animal_motion.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "core/option_checks.h"
#include "core/random.h"

namespace paw4d::gen {
namespace {

constexpr double kGravity = 9.81;

Mat3d Rx(double a) { return Eigen::AngleAxisd(a, Vec3d::UnitX()).toRotationMatrix(); }
Mat3d Ry(double a) { return Eigen::AngleAxisd(a, Vec3d::UnitY()).toRotationMatrix(); }
Mat3d Rz(double a) { return Eigen::AngleAxisd(a, Vec3d::UnitZ()).toRotationMatrix(); }

double Frac(double x) { return x - std::floor(x); }
double SmoothStep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}
// Ease for the swing: zero velocity at both ends, s ∈ [0, 1].
double SwingEase(double s) { return s - std::sin(2 * std::numbers::pi * s) / (2 * std::numbers::pi); }

uint64_t Mix(uint64_t x) { return SplitMix64Hash(x); }
double Unit(uint64_t x) { return UnitIntervalFromBits(SplitMix64Hash(x)); }

// Everything about the clip that does not depend on the frame.
struct ClipSetup {
  const Animal* animal = nullptr;
  Action action = Action::kWalk;
  GaitPattern gait;
  double H = 0;
  double duration = 0;        // seconds
  double phase0 = 0;          // stride phase at t = 0
  Vec3d centre_rest = Vec3d::Zero();  // body centre (midway hip-shoulder) in the rest frame, z = 0
  double turn_angle = 0;      // total yaw of a turn (radians, signed)
  double head_sign = 1;       // idle: first look left (+1) or right (−1)
  double idle_rate = 1;       // idle: head turn speed factor
};

// Body centre and heading at time t.
void Heading(const ClipSetup& s, double t, Vec3d* centre, double* yaw) {
  *centre = Vec3d::Zero();
  *yaw = 0;
  switch (s.action) {
    case Action::kWalk:
    case Action::kTrot:
    case Action::kGallop: (*centre).x() = s.gait.speed * (t - 0.5 * s.duration); break;
    case Action::kIdle: (*centre).y() = 0.012 * s.H * std::sin(2 * std::numbers::pi * t / s.duration); break;
    case Action::kTurn: *yaw = s.turn_angle * SmoothStep(t / s.duration); break;
  }
}

// World position of a rest-frame point carried by the heading frame at time t (xy only).
Vec3d CarryRest(const ClipSetup& s, double t, const Vec3d& rest) {
  Vec3d c;
  double yaw;
  Heading(s, t, &c, &yaw);
  Vec3d rel = rest - s.centre_rest;
  rel.z() = 0;
  Vec3d out = c + Rz(yaw) * rel;
  out.z() = rest.z();
  return out;
}

struct FootState {
  bool stance = true;
  Vec3d position = Vec3d::Zero();  // foot joint (world)
  double yaw = 0;                  // paw heading
  double swing = 0;                // swing progress [0, 1] (0 in stance)
};

FootState FootAt(const ClipSetup& s, int leg, double t) {
  const Animal& a = *s.animal;
  const Vec3d rest = a.rest_joints.row(kAnimalLegChains[leg][3]).transpose();
  FootState out;
  if (s.gait.frequency <= 0 || s.gait.duty >= 1) {
    out.position = CarryRest(s, 0.0, rest);
    return out;
  }
  const double f = s.gait.frequency, duty = s.gait.duty;
  const double cycle = t * f + s.phase0 - s.gait.phase[leg];
  const double u = Frac(cycle);
  const double k = std::floor(cycle);
  auto planted = [&](double cycle_index, Vec3d* pos, double* yaw) {
    const double t_mid = (cycle_index + 0.5 * duty - s.phase0 + s.gait.phase[leg]) / f;
    *pos = CarryRest(s, t_mid, rest);
    Vec3d c;
    Heading(s, t_mid, &c, yaw);
  };
  if (u < duty) {
    planted(k, &out.position, &out.yaw);
    return out;
  }
  out.stance = false;
  Vec3d p0, p1;
  double y0, y1;
  planted(k, &p0, &y0);
  planted(k + 1, &p1, &y1);
  const double sw = (u - duty) / (1 - duty);
  const double e = SwingEase(sw);
  out.position = p0 + e * (p1 - p0);
  out.position.z() = rest.z() + s.gait.lift * std::pow(std::sin(std::numbers::pi * sw), 0.8);
  out.yaw = y0 + e * (y1 - y0);
  out.swing = sw;
  return out;
}

struct Posed {
  std::vector<Mat3d> R;  // world rotations
  std::vector<Vec3d> t;  // world positions
  std::array<FootState, 4> feet;
};

// Pose at time t with the root lowered by `lower` metres. `required_lower` (optional) receives
// how much the root must drop so that every stance foot is within 0.97 of its leg's reach.
Posed PoseAt(const ClipSetup& s, double t, double lower, double* required_lower) {
  const Animal& a = *s.animal;
  const auto& parents = AnimalJointParents();
  const MatX3d& J = a.rest_joints;
  const double H = s.H;
  const double theta = 2 * std::numbers::pi * (t * s.gait.frequency + s.phase0);  // stride phase (radians)
  std::vector<Mat3d> L(kAnimalNumJoints, Mat3d::Identity());

  Vec3d centre;
  double yaw;
  Heading(s, t, &centre, &yaw);
  double bob = 0, pitch = 0, roll = 0, flex = 0, bend = 0, neck_pitch = 0, neck_yaw = 0, head_pitch = 0, head_yaw = 0;
  double tail_wag = 0, tail_lift = 0, ear = 0;
  const bool bear = a.species == Species::kBear;
  const bool horse = a.species == Species::kHorse;
  switch (s.action) {
    case Action::kWalk:
      bob = 0.010 * H * std::cos(2 * theta);
      roll = (bear ? 0.06 : 0.015) * std::sin(theta);
      bend = 0.035 * std::sin(theta);
      neck_pitch = (horse ? 0.09 : 0.05) * std::sin(2 * theta + 0.6);
      tail_wag = 0.18;
      break;
    case Action::kTrot:
      bob = 0.018 * H * std::cos(2 * theta);
      roll = (bear ? 0.04 : 0.01) * std::sin(theta);
      neck_pitch = 0.04 * std::sin(2 * theta + 0.8);
      tail_wag = 0.10;
      tail_lift = 0.10;
      break;
    case Action::kGallop: {
      // Spine most flexed in the gathered suspension (just before the hind touchdown, phase ≈
      // 0.96) and most extended in the extended suspension (≈ 0.46).
      const double g = std::cos(theta - 2 * std::numbers::pi * 0.96);
      flex = (horse ? 0.06 : 0.16) * g;
      pitch = (horse ? 0.05 : 0.07) * std::sin(theta - 2 * std::numbers::pi * 0.2);
      bob = 0.03 * H * std::cos(theta - 2 * std::numbers::pi * 0.45);
      neck_pitch = (horse ? 0.14 : 0.10) * std::sin(theta + 0.5);
      tail_lift = horse ? 0.25 : 0.35;
      tail_wag = 0.06;
      break;
    }
    case Action::kIdle: {
      const double tt = t / s.duration;
      // Look to one side, back through the front, to the other side.
      const double look = s.head_sign * std::sin(2 * std::numbers::pi * tt * s.idle_rate);
      neck_yaw = 0.45 * look;
      head_yaw = 0.50 * look;
      head_pitch = 0.12 * std::sin(2 * std::numbers::pi * tt * 1.5);
      neck_pitch = -0.05 + 0.05 * std::cos(2 * std::numbers::pi * tt);
      bob = 0.004 * H * std::sin(2 * std::numbers::pi * 0.6 * t);  // breathing
      tail_wag = 0.25;
      ear = 0.25 * std::pow(std::max(0.0, std::sin(2 * std::numbers::pi * 1.3 * t)), 8);
      roll = 0.02 * std::sin(2 * std::numbers::pi * t / s.duration);
      break;
    }
    case Action::kTurn: {
      const double rate = s.turn_angle * 6 * (t / s.duration) * (1 - t / s.duration) / s.duration;  // d yaw / dt
      bend = std::clamp(0.12 * rate, -0.2, 0.2);
      neck_yaw = std::clamp(0.25 * rate, -0.35, 0.35);
      head_yaw = neck_yaw;
      bob = 0.008 * H * std::cos(2 * theta);
      neck_pitch = 0.04 * std::sin(2 * theta);
      tail_wag = 0.15;
      break;
    }
  }

  // Root: body centre and heading, rest height, bob, lowering; pitch against the spine flex.
  const double spine_flex_each = flex / 6.0;
  Vec3d root_rel = J.row(0).transpose() - s.centre_rest;
  root_rel.z() = 0;
  Vec3d root = centre + Rz(yaw) * root_rel;
  root.z() = J(0, 2) + bob - lower;
  const Mat3d root_rotation = Rz(yaw) * Ry(pitch - 0.5 * flex) * Rx(roll);
  for (int j = 1; j <= 6; ++j) L[j] = Ry(spine_flex_each) * Rz(bend / 6.0);
  L[15] = Rz(neck_yaw) * Ry(neck_pitch);
  L[16] = Rz(head_yaw) * Ry(head_pitch - 0.5 * neck_pitch);
  L[32] = Ry(s.action == Action::kIdle ? -0.04 * std::pow(std::sin(2 * std::numbers::pi * 0.5 * t), 2) : 0.0);
  L[33] = Rx(-ear);
  L[34] = Rx(ear * 0.3);
  for (int i = 0; i < 7; ++i) {
    const double lag = 0.45 * i;
    double wave = 0;
    switch (s.action) {
      case Action::kIdle: wave = std::sin(2 * std::numbers::pi * 0.8 * t - lag); break;
      case Action::kTrot: wave = std::sin(2 * theta - lag); break;
      default: wave = std::sin(theta - lag); break;
    }
    const double yaw_i = tail_wag * (0.5 + 0.1 * i) / 3.0 * wave - (s.action == Action::kTurn ? 0.3 * bend : 0.0);
    // Ry(+a) lifts a backward-pointing tail.
    L[25 + i] = Rz(yaw_i) * Ry(i < 3 ? tail_lift / 3.0 : 0.0);
  }

  Posed out;
  out.R.assign(kAnimalNumJoints, Mat3d::Identity());
  out.t.assign(kAnimalNumJoints, Vec3d::Zero());
  out.R[0] = root_rotation;
  out.t[0] = root;
  for (int leg = 0; leg < 4; ++leg) out.feet[leg] = FootAt(s, leg, t);

  auto forward = [&](int j) {
    const int p = parents[j];
    out.R[j] = out.R[p] * L[j];
    out.t[j] = out.t[p] + out.R[p] * (J.row(j) - J.row(p)).transpose();
  };
  // Non-leg joints first (legs hang off spine3 and root, which come before them).
  auto is_leg = [](int j) { return (j >= 7 && j <= 14) || (j >= 17 && j <= 24); };
  for (int j = 1; j < kAnimalNumJoints; ++j)
    if (!is_leg(j)) forward(j);

  // Wanted wrist / hock positions from the feet.
  std::array<Mat3d, 4> lower_rot;
  std::array<Vec3d, 4> wrist_target;
  for (int leg = 0; leg < 4; ++leg) {
    const int* c = kAnimalLegChains[leg];
    const FootState& foot = out.feet[leg];
    const bool front = leg < 2;
    const double fold = foot.stance ? 0.0 : (front ? 0.9 : 0.5) * std::sin(std::numbers::pi * foot.swing);
    lower_rot[leg] = Rz(foot.yaw) * Ry(fold);
    const Vec3d c_rest = (J.row(c[3]) - J.row(c[2])).transpose();
    wrist_target[leg] = foot.position - lower_rot[leg] * c_rest;
  }
  // Top of each leg. The scapula is not fixed to the ribcage: the front leg's top joint slides
  // forward / back with the leg (up to 0.1 H), which gives the front legs their stride.
  const Vec3d forward_dir = Rz(yaw) * Vec3d::UnitX();
  auto leg_top = [&](int leg) {
    const int* c = kAnimalLegChains[leg];
    const int p = parents[c[0]];
    Vec3d p1 = out.t[p] + out.R[p] * (J.row(c[0]) - J.row(p)).transpose();
    if (leg < 2) {
      const double dx = (wrist_target[leg] - p1).dot(forward_dir) - (J(c[2], 0) - J(c[0], 0));
      p1 += std::clamp(0.5 * dx, -0.1 * H, 0.1 * H) * forward_dir;
    }
    return p1;
  };
  // Required lowering so that every stance foot is reachable.
  double need = 0;
  for (int leg = 0; leg < 4; ++leg) {
    const int* c = kAnimalLegChains[leg];
    const FootState& foot = out.feet[leg];
    if (!foot.stance) continue;
    const Vec3d p1 = leg_top(leg);
    const double reach = 0.97 * ((J.row(c[1]) - J.row(c[0])).norm() + (J.row(c[2]) - J.row(c[1])).norm());
    const Vec3d d = wrist_target[leg] - p1;
    const double dxy2 = d.x() * d.x() + d.y() * d.y();
    if (d.squaredNorm() > reach * reach && dxy2 < reach * reach) need = std::max(need, -d.z() - std::sqrt(reach * reach - dxy2));
  }
  if (required_lower) *required_lower = need;

  for (int leg = 0; leg < 4; ++leg) {
    const int* c = kAnimalLegChains[leg];
    const int p = parents[c[0]];
    const Vec3d p1 = leg_top(leg);
    const Vec3d a_rest = (J.row(c[1]) - J.row(c[0])).transpose();
    const Vec3d b_rest = (J.row(c[2]) - J.row(c[1])).transpose();
    Mat3d w1, w2;
    TwoBoneIk(a_rest, b_rest, p1, out.R[p], wrist_target[leg], &w1, &w2);
    out.R[c[0]] = w1;
    out.t[c[0]] = p1;
    out.R[c[1]] = w2;
    out.t[c[1]] = p1 + w1 * a_rest;
    out.R[c[2]] = lower_rot[leg];
    out.t[c[2]] = out.t[c[1]] + w2 * b_rest;
    out.R[c[3]] = lower_rot[leg];
    out.t[c[3]] = out.t[c[2]] + lower_rot[leg] * (J.row(c[3]) - J.row(c[2])).transpose();
  }
  return out;
}

}  // namespace

const char* ActionName(Action action) {
  switch (action) {
    case Action::kWalk: return "walk";
    case Action::kTrot: return "trot";
    case Action::kGallop: return "gallop";
    case Action::kIdle: return "idle";
    case Action::kTurn: return "turn";
  }
  return "?";
}

std::vector<Action> AllActions() { return {Action::kWalk, Action::kTrot, Action::kGallop, Action::kIdle, Action::kTurn}; }

Action ParseAction(std::string_view name) {
  std::string lower(name);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "run") return Action::kGallop;
  for (Action a : AllActions())
    if (lower == ActionName(a)) return a;
  throw ValueError("", fmt::format("unknown action '{}'", name), "use one of walk, trot, gallop (or run), idle, turn");
}

GaitPattern GaitFor(const Animal& animal, Action action) {
  const double H = animal.sizes.shoulder_height;
  const bool horse = animal.species == Species::kHorse;
  GaitPattern g;
  auto set = [&](double froude, double stride_over_h, double duty, std::array<double, 4> phase, double lift_over_h) {
    g.speed = std::sqrt(froude * kGravity * H);
    g.frequency = g.speed / (stride_over_h * H);
    g.duty = duty;
    g.phase = phase;
    g.lift = lift_over_h * H;
  };
  // Phases are given per foot in the order LF, RF, LH, RH (LH = 0), from animals.md.
  switch (action) {
    case Action::kWalk: set(0.2, 0.95, 0.65, {0.25, 0.75, 0.0, 0.5}, 0.10); break;
    case Action::kTrot: set(0.8, 1.5, 0.45, {0.5, 0.0, 0.0, 0.5}, 0.14); break;
    case Action::kGallop:
      // Rotary gallop (LH, RH, RF, LF) for dogs, foxes, cats, bears; transverse (LH, RH, LF, RF)
      // for the horse. Two suspensions per stride.
      if (horse)
        set(2.5, 2.1, 0.35, {0.5, 0.6, 0.0, 0.1}, 0.16);
      else
        set(2.5, 2.1, 0.30, {0.6, 0.5, 0.0, 0.1}, 0.18);
      break;
    case Action::kIdle: g = GaitPattern{}; break;
    case Action::kTurn:
      set(0.2, 0.95, 0.70, {0.25, 0.75, 0.0, 0.5}, 0.08);
      g.frequency = std::sqrt(kGravity / H) * 0.28;  // stepping in place: a slow walk cadence
      g.speed = 0;
      break;
  }
  return g;
}

void TwoBoneIk(const Vec3d& a, const Vec3d& b, const Vec3d& p1, const Mat3d& parent_rotation, const Vec3d& target,
               Mat3d* world_rotation1, Mat3d* world_rotation2) {
  const double la = a.norm(), lb = b.norm();
  Vec3d d = target - p1;
  double dist = d.norm();
  Vec3d n_rest = a.cross(b);
  if (n_rest.norm() < 1e-9 * la * lb) n_rest = Vec3d::UnitY();
  n_rest.normalize();
  const Vec3d d_dir = dist > 1e-12 ? Vec3d(d / dist) : Vec3d((parent_rotation * (a + b)).normalized());
  dist = std::clamp(dist, std::abs(la - lb) * 1.0001 + 1e-9, (la + lb) * 0.9999);
  Vec3d n = parent_rotation * n_rest;
  n -= n.dot(d_dir) * d_dir;
  if (n.norm() < 1e-9) n = d_dir.unitOrthogonal();
  n.normalize();
  const Vec3d d_rest = a + b;
  const double side = d_rest.cross(a).dot(n_rest) >= 0 ? 1.0 : -1.0;
  const double cos_alpha = std::clamp((la * la + dist * dist - lb * lb) / (2 * la * dist), -1.0, 1.0);
  const double alpha = side * std::acos(cos_alpha);
  const Vec3d u1 = std::cos(alpha) * d_dir + std::sin(alpha) * n.cross(d_dir);
  const Vec3d knee = p1 + la * u1;
  const Vec3d u2 = (p1 + dist * d_dir - knee).normalized();
  auto frame = [](const Vec3d& x, const Vec3d& y) {
    Mat3d f;
    f.col(0) = x;
    f.col(1) = y;
    f.col(2) = x.cross(y);
    return f;
  };
  const Vec3d ah = a / la, bh = b / lb;
  *world_rotation1 = frame(u1, n) * frame(ah, n_rest).transpose();
  *world_rotation2 = frame(u2, n) * frame(bh, n_rest).transpose();
}

MatX3d SkinAnimal(const Animal& animal, const std::vector<Mat3d>& rotations, const std::vector<Vec3d>& positions) {
  const int nv = animal.num_vertices();
  MatX3d out(nv, 3);
  for (int v = 0; v < nv; ++v) {
    const Vec3d x = animal.rest_vertices.row(v).transpose();
    Vec3d acc = Vec3d::Zero();
    for (int s = 0; s < 4; ++s) {
      const double w = animal.skin_weights(v, s);
      if (w == 0) continue;
      const int j = animal.skin_joints(v, s);
      acc += w * (rotations[j] * (x - animal.rest_joints.row(j).transpose()) + positions[j]);
    }
    out.row(v) = acc.transpose();
  }
  return out;
}

AnimalClip AnimateAnimal(const Animal& animal, Action action, const AnimationOptions& options) {
  options.Check();
  PAW4D_CHECK_VALUE(animal.rest_joints.rows() == kAnimalNumJoints, "animal has {} joints, expected 35", animal.rest_joints.rows());
  ClipSetup s;
  s.animal = &animal;
  s.action = action;
  s.gait = GaitFor(animal, action);
  s.H = animal.sizes.shoulder_height;
  s.duration = (options.num_frames - 1) / options.fps;
  const uint64_t key = Mix(options.seed ^ Mix(static_cast<uint64_t>(action) + 31 * static_cast<uint64_t>(animal.species)));
  s.phase0 = Unit(key + 1);
  s.centre_rest = Vec3d(0.5 * (animal.rest_joints(0, 0) + animal.rest_joints(6, 0)), 0, 0);
  s.turn_angle = (Unit(key + 2) < 0.5 ? -1 : 1) * (100.0 + 40.0 * Unit(key + 3)) * std::numbers::pi / 180.0;
  s.head_sign = Unit(key + 4) < 0.5 ? -1 : 1;
  s.idle_rate = 0.8 + 0.4 * Unit(key + 5);

  const int T = options.num_frames;
  std::vector<double> need(T, 0.0);
  tbb::parallel_for(0, T, [&](int f) { PoseAt(s, f / options.fps, 0.0, &need[f]); });
  // Lowering envelope: ≥ what each frame needs, eased over ±5 frames so the body does not jerk.
  std::vector<double> lower(T, 0.0);
  const int half = 5;
  for (int f = 0; f < T; ++f)
    for (int g = std::max(0, f - half); g <= std::min(T - 1, f + half); ++g) {
      const double w = std::pow(std::cos(0.5 * std::numbers::pi * (f - g) / (half + 1)), 2);
      lower[f] = std::max(lower[f], need[g] * w);
    }
  for (int f = 0; f < T; ++f) lower[f] = std::max(lower[f], need[f]) + 1e-4 * s.H * (need[f] > 0);

  AnimalClip clip;
  clip.action = action;
  clip.fps = options.fps;
  clip.gait = s.gait;
  clip.vertices.resize(T);
  clip.joints.resize(T);
  clip.contact.resize(T);
  clip.foot_targets.resize(T);
  tbb::parallel_for(0, T, [&](int f) {
    const Posed pose = PoseAt(s, f / options.fps, lower[f], nullptr);
    clip.vertices[f] = SkinAnimal(animal, pose.R, pose.t);
    MatX3d joints(kAnimalNumJoints, 3);
    for (int j = 0; j < kAnimalNumJoints; ++j) joints.row(j) = pose.t[j].transpose();
    clip.joints[f] = joints;
    for (int leg = 0; leg < 4; ++leg) {
      clip.contact[f][leg] = pose.feet[leg].stance;
      clip.foot_targets[f][leg] = pose.feet[leg].position;
    }
  });
  return clip;
}

void AnimationOptions::Check() const {
  RequireInRange("--frames", num_frames, 2, 100000, "60 frames = 2 s at 30 fps");
  Require(fps > 0 && fps <= 1000, fmt::format("--fps must be in (0, 1000] (got {})", fps), "use 30");
}

}  // namespace paw4d::gen
