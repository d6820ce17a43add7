#pragma once
// paw4d-gen plan: scans a DeformingThings4D-layout folder (SOURCE/<objectID>_<action>/
// <objectID>_<action>.anime), maps object IDs to species, filters sequences the way the paper
// does (terrestrial quadrupeds of the selected species, no implausible motions, at least 1 s),
// places each animal on the ground and samples every per-job render parameter from documented
// ranges (docs/formats/plan.md, docs/generator.md). Every random value is a function of the
// dataset seed and a stable key (the job name, or the source name for the texture), so adding a
// source never changes another job, and the same inputs give identical plan.json bytes.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "core/json_io.h"
#include "core/types.h"
#include "core/version.h"
#include "dataset_gen/appearance.h"
#include "dataset_gen/species.h"

namespace paw4d::gen {

// ---- Keyed deterministic random numbers (platform- and library-independent) ----
// First 8 bytes of SHA-256(key), big-endian.
std::uint64_t SeedFromKey(std::string_view key);
// Uniform in [0, 1) from the top 53 bits of SeedFromKey(key).
double HashUniform(std::string_view key);
// Uniform in [lo, hi).
double HashUniform(std::string_view key, double lo, double hi);
// Standard normal (Box-Muller on HashUniform(key + "#u1"), HashUniform(key + "#u2")).
double HashNormal(std::string_view key);

enum class CameraMode { kFollow, kFixed, kOrbit };
std::string CameraModeName(CameraMode mode);  // "follow" | "fixed" | "orbit"
// Throws UsageError listing the allowed names.
CameraMode ParseCameraMode(const std::string& name);
std::vector<std::string> CameraModeNames(const std::vector<CameraMode>& modes);  // as plan.json lists them

// PlanOptions' camera-mode policy: kAll = every camera mode per animation; kOne = one mode per
// animation (round-robin, --preset paw4d / --one-mode-per-animation). Named "all" | "one" in plan.json.
enum class ModePolicy { kAll, kOne };
const char* ModePolicyName(ModePolicy policy);
ModePolicy ParseModePolicy(const std::string& name);  // UsageError listing the names

// The sources' up axis (--source-up): kZ as is, kY rotated +90° about x (y -> z). Named "z" | "y".
enum class SourceUp { kZ, kY };
const char* SourceUpName(SourceUp up);
SourceUp ParseSourceUp(const std::string& name);  // UsageError naming --source-up

// world = rotation(up) · (scale · x_source) + translation. Metres, Z up, ground z = 0.
struct Placement {
  double scale = 1.0;       // source units -> metres
  std::string up = "z";     // source up axis: "z" (as is) or "y" (rotated +90° about x: y -> z)
  Vec3d translation = Vec3d::Zero();
  Mat3d Rotation() const;
  Vec3d Apply(const Vec3d& x_source) const { return Rotation() * (scale * x_source) + translation; }
  MatX3d Apply(const MatX3d& x_source) const;
  Json ToJson() const;
  static Placement FromJson(const Json& json, const std::string& file);
};

struct Exclusion {
  std::string code;    // see docs/formats/plan.md: unknown_species, non_terrestrial_species, ...
  std::string detail;  // human-readable, with the measured value and the threshold
};

struct SourceInfo {
  std::string name;       // "<objectID>_<action>", the folder name
  std::string object_id;  // "foxXAT"
  std::string action;     // "walk"
  std::string file;       // .anime path relative to the plan's source_dir ("" if missing)
  std::string sha256;     // of the .anime file
  std::string joints_file;  // "<name>_joints.npy" relative to source_dir, "" if none
  std::string species;      // "" when unknown
  std::string species_from; // "table" | "sidecar"
  int num_frames = 0, num_vertices = 0, num_faces = 0;
  double fps = 30.0;
  Placement placement;
  // Motion statistics after placement (metres): body height/length of frame 0, ground
  // penetration below the median contact level, largest per-frame root step, largest lift of the
  // lowest point above the contact level.
  double body_height = 0, body_length = 0, penetration = 0, max_root_step = 0, max_lift = 0;
  bool included = false;
  std::vector<Exclusion> exclusions;

  Json ToJson() const;
  static SourceInfo FromJson(const Json& json, const std::string& file);
};

// Parameters of one job (sequence × camera mode), sampled from the ranges of PlanOptions.
struct JobParams {
  int texture_variant = 0;
  std::string texture_name;
  std::string hdri = "forest.exr";
  double hdri_rotation_rad = 0, hdri_strength = 1, sun_strength = 3;
  std::uint32_t terrain_seed = 0;
  double terrain_relief_m = 0.5;
  double azimuth_rad = 0, elevation_rad = 0.3, fov_x_rad = 0.8, fill = 0.5;
  Vec2d target_offset = Vec2d::Zero();  // look-at offset, fraction of the body length, world xy
  double jitter_rotation_sigma_rad = 0, jitter_translation_sigma = 0;  // translation: fraction of distance
  double orbit_angle_rad = 0;
  double smoothing_s = 0.5;
  int width = 512, height = 512, samples = 64;
  std::uint32_t render_seed = 0;
  // External appearance variant of the animal's identity (Plan::appearance), keyed by the source
  // like the texture; "" = the species table's procedural coat `texture_name`.
  std::string appearance;

  Json ToJson() const;
  static JobParams FromJson(const Json& json, const std::string& file);
};

struct PlanJob {
  std::string name;    // "<source>_<mode>"
  std::string source;  // SourceInfo::name
  std::string species;
  CameraMode camera_mode = CameraMode::kFollow;
  std::string split = "eval";  // "eval" | "ablation"
  std::string seed;            // 16 hex digits, SeedFromKey(dataset seed / job name)
  int num_frames = 0;
  double fps = 30;
  JobParams params;

  Json ToJson() const;
  static PlanJob FromJson(const Json& json, const std::string& file);
};

// How many animations (source sequences) of a species a plan takes.
struct SpeciesTarget {
  std::string species;
  int animations = 0;
};
// The paper's PAW4D composition: 51 dog, 47 fox, 13 puma, 4 bear animations (115).
std::vector<SpeciesTarget> PaperSpeciesTargets();
// "dog=51,fox=47" -> targets in that order. Throws UsageError on bad syntax or counts < 1.
std::vector<SpeciesTarget> ParseSpeciesTargets(const std::string& text);

struct PlanOptions {
  fs::path source_dir;
  // "" or "paw4d" (recorded only; the command applies the preset to the fields below).
  std::string preset;
  // Empty: every animation that passes the filters. Else exactly `animations` per species
  // (the ones with the smallest HashUniform("<seed>/select/<source>")), and an error naming the
  // shortfall when a species has fewer usable animations; the species list becomes the targets'.
  std::vector<SpeciesTarget> targets;
  fs::path allow_list;     // empty: none. Same syntax as the deny list: only matching sources
  // "all": every camera mode per animation. "one": one mode per animation, assigned round-robin
  // over the animations ordered by (species, selection hash): balanced across modes and species.
  ModePolicy mode_policy = ModePolicy::kAll;
  fs::path ablation_list;  // empty: hash choice. Names of animations (sources) for the ablation split
  fs::path species_table;  // empty: built-in
  fs::path deny_list;      // empty: none. Lines: sequence names or globs; '#' comments
  std::vector<std::string> species = {"dog", "fox", "puma", "bear"};
  std::vector<CameraMode> camera_modes = {CameraMode::kFollow, CameraMode::kFixed, CameraMode::kOrbit};
  // 0: every source gets every camera mode (the benchmark). k > 0: the i-th included source (in
  // name order) gets modes i, i+1, ..., i+k-1 (mod the mode count): a small demo that still
  // shows every mode. Not stable when sources are added (job names change); keep 0 for PAW4D.
  int modes_per_source = 0;
  std::string seed = "paw4d";  // dataset seed (any string)
  double fps = 30;             // used when a source has no sidecar fps
  double min_duration_s = 1.0;
  int max_frames = 0;          // 0: all frames
  double source_scale = 1.0;   // source units -> metres
  SourceUp source_up = SourceUp::kZ;
  double max_penetration = 0.10;  // fraction of body height
  double max_root_step = 0.5;     // fraction of body length per frame
  double max_lift = 1.0;          // fraction of body height
  int width = 512, height = 512, samples = 64;
  int num_ablation = 6;  // animations (all their videos) in the ablation split, stratified by species
  std::vector<std::string> hdris = {"forest.exr", "courtyard.exr", "sunrise.exr", "sunset.exr", "city.exr"};
  fs::path hdri_dir;        // empty: Blender's shipped HDRIs (`hdris`). Else every *.exr / *.hdr in it
  fs::path appearance_dir;  // empty: procedural coats. Else APPEARANCE/<objectID>/<variant>/ (appearance.h)
  fs::path terrain;         // empty: the procedural terrain. Else a mesh file (Z up, metres, ground z = 0)
  // Sampling ranges (degrees where named so; see docs/generator.md).
  double elevation_min_deg = 5, elevation_max_deg = 30;
  double fov_min_deg = 40, fov_max_deg = 65;
  double fill_min = 0.5, fill_max = 0.75;             // follow, orbit
  double fixed_fill_min = 0.6, fixed_fill_max = 0.85;  // fixed: of the whole trajectory
  double target_offset_max = 0.1;                      // fraction of body length
  double jitter_rotation_min_deg = 0.1, jitter_rotation_max_deg = 0.3;
  double jitter_translation_min = 0.002, jitter_translation_max = 0.005;
  double orbit_min_deg = 60, orbit_max_deg = 180;
  double smoothing_min_s = 0.3, smoothing_max_s = 0.8;

  void Check() const;  // throws UsageError
  Json ToJson() const;
};

struct Plan {
  Json manifest;  // format, format_version, tool, options
  // Machine paths (absolute; "" when unused). Not part of a dataset's identity: the dataset's
  // plan copy drops them (kPlanMachineKeys) and render takes them as options.
  std::string source_dir;
  std::string hdri_dir, appearance_dir, terrain_file;
  // Content of the external assets, by name and SHA-256 (part of the identity).
  Json hdri_files = Json::array();  // [{name, sha256, width, height}], when hdri_dir is used
  std::map<std::string, std::vector<AppearanceVariant>> appearance;  // by object ID
  Json terrain = Json::object();    // {name, sha256, num_vertices, num_faces}, when a terrain file is used
  SpeciesTable species_table;
  std::vector<SourceInfo> sources;
  std::vector<PlanJob> jobs;

  const SourceInfo* FindSource(const std::string& name) const;
  int num_included() const;
};

// Top-level plan.json keys that hold machine paths.
inline const std::vector<std::string> kPlanMachineKeys = {"source_dir", "hdri_dir", "appearance_dir", "terrain_file"};

// Checks that `path` is a readable equirectangular image (.exr or .hdr, width = 2 × height, ±1
// pixel) and returns its size. Throws FormatError naming the file and the problem.
cv::Size CheckEquirectangular(const fs::path& path);

// Scans, filters and samples. Throws IoError when the source folder is missing or holds no
// sequence at all; corrupt or unusable sources become exclusions with their reason.
Plan MakePlan(const PlanOptions& options);

Json PlanToJson(const Plan& plan);
Plan PlanFromJson(const Json& json, const std::string& file);
void WritePlan(const fs::path& path, const Plan& plan);
Plan ReadPlan(const fs::path& path);

// Analyses one source (exposed for tests): `anime_path` is SOURCE/<name>/<name>.anime (it may be
// missing: exclusion "missing_anime"). Fills everything except `included`.
SourceInfo AnalyseSource(const fs::path& source_dir, const fs::path& anime_path, const PlanOptions& options,
                         const SpeciesTable& table, const std::vector<std::string>& deny_patterns);

// Reads a deny/allow/ablation list: one sequence name or glob per line, '#' starts a comment.
std::vector<std::string> ReadDenyList(const fs::path& path);

}  // namespace paw4d::gen
