#include "dataset_gen/plan.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <set>

#include <opencv2/imgcodecs.hpp>

#include "core/anime.h"
#include "core/errors.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/mesh.h"

namespace paw4d::gen {
namespace {

double Deg(double d) { return d * std::numbers::pi / 180.0; }

std::vector<double> Vec2Json(const Vec2d& v) { return {v.x(), v.y()}; }
std::vector<double> Vec3Json(const Vec3d& v) { return {v.x(), v.y(), v.z()}; }

std::string Hex16(std::uint64_t v) { return fmt::format("{:016x}", v); }

bool ValidName(const std::string& name) {
  if (name.empty()) return false;
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

std::uint64_t SeedFromKey(std::string_view key) {
  std::string hex = Sha256Bytes(key);
  return std::stoull(hex.substr(0, 16), nullptr, 16);
}

double HashUniform(std::string_view key) {
  return static_cast<double>(SeedFromKey(key) >> 11) * (1.0 / 9007199254740992.0);  // 2^53
}

double HashUniform(std::string_view key, double lo, double hi) { return lo + (hi - lo) * HashUniform(key); }

double HashNormal(std::string_view key) {
  std::string k(key);
  double u1 = HashUniform(k + "#u1"), u2 = HashUniform(k + "#u2");
  u1 = std::max(u1, 1e-300);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

std::string CameraModeName(CameraMode mode) {
  switch (mode) {
    case CameraMode::kFollow: return "follow";
    case CameraMode::kFixed: return "fixed";
    case CameraMode::kOrbit: return "orbit";
  }
  return "?";
}

CameraMode ParseCameraMode(const std::string& name) {
  if (name == "follow") return CameraMode::kFollow;
  if (name == "fixed") return CameraMode::kFixed;
  if (name == "orbit") return CameraMode::kOrbit;
  throw UsageError("", "unknown camera mode '" + name + "'", "use follow, fixed or orbit");
}

const char* ModePolicyName(ModePolicy policy) { return policy == ModePolicy::kOne ? "one" : "all"; }

std::vector<std::string> CameraModeNames(const std::vector<CameraMode>& modes) {
  std::vector<std::string> names;
  for (const CameraMode mode : modes) names.push_back(CameraModeName(mode));
  return names;
}

ModePolicy ParseModePolicy(const std::string& name) {
  if (name == "all") return ModePolicy::kAll;
  if (name == "one") return ModePolicy::kOne;
  throw UsageError("", "unknown camera-mode policy '" + name + "'", "use all or one");
}

const char* SourceUpName(SourceUp up) { return up == SourceUp::kY ? "y" : "z"; }

SourceUp ParseSourceUp(const std::string& name) {
  if (name == "z") return SourceUp::kZ;
  if (name == "y") return SourceUp::kY;
  throw UsageError("--source-up", "unknown up axis '" + name + "'", "use z (as is) or y (DeformingThings4D-style Y-up)");
}

Mat3d Placement::Rotation() const {
  if (up == "z") return Mat3d::Identity();
  // Y-up source: rotate +90° about x, so source +y becomes world +z and source +z becomes -y.
  Mat3d r;
  r << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return r;
}

MatX3d Placement::Apply(const MatX3d& x_source) const {
  MatX3d out = (x_source * scale) * Rotation().transpose();
  out.rowwise() += translation.transpose();
  return out;
}

Json Placement::ToJson() const {
  return Json{{"scale", scale}, {"up", up}, {"translation", Vec3Json(translation)}};
}

Placement Placement::FromJson(const Json& json, const std::string& file) {
  Placement p;
  p.scale = JsonGet<double>(json, "scale", file);
  p.up = JsonGet<std::string>(json, "up", file);
  auto t = JsonGet<std::vector<double>>(json, "translation", file);
  if (t.size() != 3) ThrowJsonKeyError(file, "translation", "expected [x, y, z]");
  p.translation = Vec3d(t[0], t[1], t[2]);
  if (p.up != "z" && p.up != "y") ThrowJsonKeyError(file, "up", "must be \"z\" or \"y\"");
  return p;
}

Json SourceInfo::ToJson() const {
  Json reasons = Json::array();
  for (const auto& e : exclusions) reasons.push_back(Json{{"code", e.code}, {"detail", e.detail}});
  return Json{{"name", name},
              {"object_id", object_id},
              {"action", action},
              {"file", file},
              {"sha256", sha256},
              {"joints_file", joints_file},
              {"species", species},
              {"species_from", species_from},
              {"num_frames", num_frames},
              {"num_vertices", num_vertices},
              {"num_faces", num_faces},
              {"fps", fps},
              {"placement", placement.ToJson()},
              {"motion",
               {{"body_height_m", body_height},
                {"body_length_m", body_length},
                {"penetration_m", penetration},
                {"max_root_step_m", max_root_step},
                {"max_lift_m", max_lift}}},
              {"included", included},
              {"exclusions", reasons}};
}

SourceInfo SourceInfo::FromJson(const Json& json, const std::string& f) {
  SourceInfo s;
  s.name = JsonGet<std::string>(json, "name", f);
  s.object_id = JsonGet<std::string>(json, "object_id", f);
  s.action = JsonGet<std::string>(json, "action", f);
  s.file = JsonGet<std::string>(json, "file", f);
  s.sha256 = JsonGet<std::string>(json, "sha256", f);
  s.joints_file = JsonGet<std::string>(json, "joints_file", f);
  s.species = JsonGet<std::string>(json, "species", f);
  s.species_from = JsonGet<std::string>(json, "species_from", f);
  s.num_frames = JsonGet<int>(json, "num_frames", f);
  s.num_vertices = JsonGet<int>(json, "num_vertices", f);
  s.num_faces = JsonGet<int>(json, "num_faces", f);
  s.fps = JsonGet<double>(json, "fps", f);
  s.placement = Placement::FromJson(JsonGet<Json>(json, "placement", f), f);
  Json m = JsonGet<Json>(json, "motion", f);
  s.body_height = JsonGet<double>(m, "body_height_m", f);
  s.body_length = JsonGet<double>(m, "body_length_m", f);
  s.penetration = JsonGet<double>(m, "penetration_m", f);
  s.max_root_step = JsonGet<double>(m, "max_root_step_m", f);
  s.max_lift = JsonGet<double>(m, "max_lift_m", f);
  s.included = JsonGet<bool>(json, "included", f);
  for (const auto& e : JsonGet<Json>(json, "exclusions", f))
    s.exclusions.push_back({JsonGet<std::string>(e, "code", f), JsonGet<std::string>(e, "detail", f)});
  return s;
}

Json JobParams::ToJson() const {
  Json j{{"texture_variant", texture_variant},
              {"texture_name", texture_name},
              {"hdri", hdri},
              {"hdri_rotation_rad", hdri_rotation_rad},
              {"hdri_strength", hdri_strength},
              {"sun_strength", sun_strength},
              {"terrain_seed", terrain_seed},
              {"terrain_relief_m", terrain_relief_m},
              {"azimuth_rad", azimuth_rad},
              {"elevation_rad", elevation_rad},
              {"fov_x_rad", fov_x_rad},
              {"fill", fill},
              {"target_offset", Vec2Json(target_offset)},
              {"jitter_rotation_sigma_rad", jitter_rotation_sigma_rad},
              {"jitter_translation_sigma", jitter_translation_sigma},
              {"orbit_angle_rad", orbit_angle_rad},
              {"smoothing_s", smoothing_s},
              {"width", width},
              {"height", height},
              {"samples", samples},
              {"render_seed", render_seed}};
  if (!appearance.empty()) j["appearance"] = appearance;  // absent: procedural coat (1.0 plans)
  return j;
}

JobParams JobParams::FromJson(const Json& j, const std::string& f) {
  JobParams p;
  p.texture_variant = JsonGet<int>(j, "texture_variant", f);
  p.texture_name = JsonGet<std::string>(j, "texture_name", f);
  p.hdri = JsonGet<std::string>(j, "hdri", f);
  p.hdri_rotation_rad = JsonGet<double>(j, "hdri_rotation_rad", f);
  p.hdri_strength = JsonGet<double>(j, "hdri_strength", f);
  p.sun_strength = JsonGet<double>(j, "sun_strength", f);
  p.terrain_seed = JsonGet<std::uint32_t>(j, "terrain_seed", f);
  p.terrain_relief_m = JsonGet<double>(j, "terrain_relief_m", f);
  p.azimuth_rad = JsonGet<double>(j, "azimuth_rad", f);
  p.elevation_rad = JsonGet<double>(j, "elevation_rad", f);
  p.fov_x_rad = JsonGet<double>(j, "fov_x_rad", f);
  p.fill = JsonGet<double>(j, "fill", f);
  auto o = JsonGet<std::vector<double>>(j, "target_offset", f);
  if (o.size() != 2) ThrowJsonKeyError(f, "target_offset", "expected [x, y]");
  p.target_offset = Vec2d(o[0], o[1]);
  p.jitter_rotation_sigma_rad = JsonGet<double>(j, "jitter_rotation_sigma_rad", f);
  p.jitter_translation_sigma = JsonGet<double>(j, "jitter_translation_sigma", f);
  p.orbit_angle_rad = JsonGet<double>(j, "orbit_angle_rad", f);
  p.smoothing_s = JsonGet<double>(j, "smoothing_s", f);
  p.width = JsonGet<int>(j, "width", f);
  p.height = JsonGet<int>(j, "height", f);
  p.samples = JsonGet<int>(j, "samples", f);
  p.render_seed = JsonGet<std::uint32_t>(j, "render_seed", f);
  if (j.contains("appearance")) p.appearance = JsonGet<std::string>(j, "appearance", f);
  if (p.width <= 0 || p.height <= 0 || p.samples <= 0 || !(p.fov_x_rad > 0 && p.fov_x_rad < std::numbers::pi) ||
      !(p.fill > 0 && p.fill <= 1))
    throw FormatError(f, "job parameters out of range (width/height/samples > 0, 0 < fov_x < pi, 0 < fill <= 1)",
                      "regenerate the plan with paw4d-gen plan");
  return p;
}

Json PlanJob::ToJson() const {
  return Json{{"name", name},           {"source", source}, {"species", species},
              {"camera_mode", CameraModeName(camera_mode)}, {"split", split},
              {"seed", seed},           {"num_frames", num_frames}, {"fps", fps},
              {"params", params.ToJson()}};
}

PlanJob PlanJob::FromJson(const Json& j, const std::string& f) {
  PlanJob job;
  job.name = JsonGet<std::string>(j, "name", f);
  job.source = JsonGet<std::string>(j, "source", f);
  job.species = JsonGet<std::string>(j, "species", f);
  std::string mode = JsonGet<std::string>(j, "camera_mode", f);
  try {
    job.camera_mode = ParseCameraMode(mode);
  } catch (const UsageError&) {
    ThrowJsonKeyError(f, "camera_mode", "unknown mode '" + mode + "'");
  }
  job.split = JsonGet<std::string>(j, "split", f);
  job.seed = JsonGet<std::string>(j, "seed", f);
  job.num_frames = JsonGet<int>(j, "num_frames", f);
  job.fps = JsonGet<double>(j, "fps", f);
  job.params = JobParams::FromJson(JsonGet<Json>(j, "params", f), f);
  if (!ValidName(job.name)) ThrowJsonKeyError(f, "name", "job names may only hold letters, digits, '_' and '-'");
  return job;
}

void PlanOptions::Check() const {
  auto bad = [](const std::string& what, const std::string& hint) { throw UsageError("", what, hint); };
  if (!(fps > 0)) bad("--fps must be positive", "e.g. --fps 30");
  if (!(source_scale > 0)) bad("--source-scale must be positive", "metres per source unit, e.g. 1 or 0.01");
  if (source_up != SourceUp::kZ && source_up != SourceUp::kY) bad("--source-up must be z or y", "DeformingThings4D-style Y-up: y");
  if (width < 16 || height < 16 || width > 8192 || height > 8192) bad("--width/--height must be in [16, 8192]", "");
  if (samples < 1) bad("--samples must be >= 1", "");
  if (num_ablation < 0) bad("--num-ablation must be >= 0", "");
  if (species.empty()) bad("--species is empty", "e.g. --species dog,fox,puma,bear");
  if (camera_modes.empty()) bad("--camera-modes is empty", "e.g. --camera-modes follow,fixed,orbit");
  for (size_t i = 0; i < camera_modes.size(); ++i)
    if (std::find(camera_modes.begin(), camera_modes.begin() + i, camera_modes[i]) != camera_modes.begin() + i)
      bad("--camera-modes names '" + CameraModeName(camera_modes[i]) + "' twice", "e.g. --camera-modes follow,fixed,orbit");
  if (hdris.empty()) bad("--hdris is empty", "e.g. --hdris forest.exr,courtyard.exr");
  if (max_frames < 0) bad("--max-frames must be >= 0", "0 keeps all frames");
  if (modes_per_source < 0) bad("--modes-per-source must be >= 0", "0: every camera mode for every source");
  if (mode_policy != ModePolicy::kAll && mode_policy != ModePolicy::kOne) bad("camera-mode policy must be 'all' or 'one'", "");
  if (mode_policy == ModePolicy::kOne && modes_per_source > 0)
    bad("--modes-per-source and one mode per animation (--preset paw4d) exclude each other", "drop one of them");
  std::set<std::string> seen;
  for (const auto& t : targets) {
    if (t.animations < 1) bad("--targets: species '" + t.species + "' needs at least 1 animation", "e.g. dog=51");
    if (!seen.insert(t.species).second) bad("--targets names '" + t.species + "' twice", "");
  }
}

std::vector<SpeciesTarget> PaperSpeciesTargets() { return {{"dog", 51}, {"fox", 47}, {"puma", 13}, {"bear", 4}}; }

std::vector<SpeciesTarget> ParseSpeciesTargets(const std::string& text) {
  std::vector<SpeciesTarget> targets;
  size_t start = 0;
  while (start <= text.size()) {
    size_t comma = text.find(',', start);
    std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    size_t eq = item.find('=');
    SpeciesTarget t;
    bool ok = eq != std::string::npos && eq > 0 && eq + 1 < item.size();
    if (ok) {
      t.species = item.substr(0, eq);
      try {
        size_t used = 0;
        t.animations = std::stoi(item.substr(eq + 1), &used);
        ok = used == item.size() - eq - 1 && t.animations >= 1;
      } catch (const std::exception&) {
        ok = false;
      }
    }
    if (!ok)
      throw UsageError("", "--targets item '" + item + "' is not SPECIES=COUNT with COUNT >= 1",
                       "e.g. --targets dog=51,fox=47,puma=13,bear=4");
    targets.push_back(t);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return targets;
}

Json PlanOptions::ToJson() const {
  // No machine paths here (they would enter the dataset's identity through the manifest): the
  // species table is stored in the plan, list contents are added by MakePlan.
  Json target_json = Json::object();
  for (const auto& t : targets) target_json[t.species] = t.animations;
  return Json{{"preset", preset},
              {"targets", target_json},
              {"mode_policy", ModePolicyName(mode_policy)},
              {"species", species},
              {"camera_modes", CameraModeNames(camera_modes)},
              {"modes_per_source", modes_per_source},
              {"seed", seed},
              {"fps", fps},
              {"min_duration_s", min_duration_s},
              {"max_frames", max_frames},
              {"source_scale", source_scale},
              {"source_up", SourceUpName(source_up)},
              {"max_penetration", max_penetration},
              {"max_root_step", max_root_step},
              {"max_lift", max_lift},
              {"width", width},
              {"height", height},
              {"samples", samples},
              {"num_ablation", num_ablation},
              {"hdris", hdris},
              {"ranges",
               {{"elevation_deg", {elevation_min_deg, elevation_max_deg}},
                {"fov_x_deg", {fov_min_deg, fov_max_deg}},
                {"fill", {fill_min, fill_max}},
                {"fixed_fill", {fixed_fill_min, fixed_fill_max}},
                {"target_offset_max", target_offset_max},
                {"jitter_rotation_deg", {jitter_rotation_min_deg, jitter_rotation_max_deg}},
                {"jitter_translation", {jitter_translation_min, jitter_translation_max}},
                {"orbit_deg", {orbit_min_deg, orbit_max_deg}},
                {"smoothing_s", {smoothing_min_s, smoothing_max_s}}}}};
}

const SourceInfo* Plan::FindSource(const std::string& name) const {
  for (const auto& s : sources)
    if (s.name == name) return &s;
  return nullptr;
}

int Plan::num_included() const {
  return static_cast<int>(std::count_if(sources.begin(), sources.end(), [](const auto& s) { return s.included; }));
}

std::vector<std::string> ReadDenyList(const fs::path& path) {
  std::string text = ReadFileBytes(path);
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    if (auto hash = line.find('#'); hash != std::string::npos) line = line.substr(0, hash);
    auto b = line.find_first_not_of(" \t\r"), e = line.find_last_not_of(" \t\r");
    if (b != std::string::npos) out.push_back(line.substr(b, e - b + 1));
    start = end + 1;
  }
  return out;
}

SourceInfo AnalyseSource(const fs::path& source_dir, const fs::path& anime_path, const PlanOptions& options,
                         const SpeciesTable& table, const std::vector<std::string>& deny_patterns) {
  SourceInfo s;
  fs::path folder = anime_path.parent_path();
  s.name = anime_path.stem().string();
  auto us = s.name.find('_');
  s.object_id = us == std::string::npos ? s.name : s.name.substr(0, us);
  s.action = us == std::string::npos ? std::string() : s.name.substr(us + 1);
  s.fps = options.fps;
  s.placement.scale = options.source_scale;
  s.placement.up = SourceUpName(options.source_up);
  auto exclude = [&](std::string code, std::string detail) { s.exclusions.push_back({std::move(code), std::move(detail)}); };
  if (!ValidName(s.name)) exclude("bad_name", "sequence names may only hold letters, digits, '_' and '-'");

  // Sidecar <name>.json (written by paw4d-gen animals): species and fps.
  std::string sidecar_species;
  fs::path sidecar = folder / (s.name + ".json");
  if (fs::exists(sidecar)) {
    try {
      Json j = ReadJson(sidecar);
      if (j.contains("fps")) s.fps = JsonGet<double>(j, "fps", sidecar.string());
      if (j.contains("species")) sidecar_species = JsonGet<std::string>(j, "species", sidecar.string());
      if (!(s.fps > 0)) throw FormatError(sidecar.string(), "fps must be positive", "fix the sidecar");
    } catch (const Error& e) {
      exclude("corrupt_sidecar", e.OneLine());
    }
  }
  fs::path joints = folder / (s.name + "_joints.npy");
  if (fs::exists(joints)) s.joints_file = fs::relative(joints, source_dir).generic_string();

  // Species.
  const SpeciesEntry* entry = nullptr;
  if (!sidecar_species.empty() && table.Find(sidecar_species)) {
    entry = table.Find(sidecar_species);
    s.species_from = "sidecar";
  } else {
    entry = table.Match(s.object_id);
    s.species_from = "table";
  }
  if (!entry) {
    exclude("unknown_species", "object ID '" + s.object_id + "' matches no pattern of the species table");
  } else {
    s.species = entry->name;
    if (entry->category != kCategoryTerrestrialQuadruped)
      exclude("non_terrestrial_species", "species '" + entry->name + "' has category '" + entry->category + "'");
    else if (std::find(options.species.begin(), options.species.end(), entry->name) == options.species.end())
      exclude("species_not_selected", "species '" + entry->name + "' is not in --species");
  }
  for (const auto& p : deny_patterns)
    if (GlobMatch(p, s.name)) {
      exclude("deny_list", "matches deny-list entry '" + p + "'");
      break;
    }
  if (auto p = table.ImplausibleAction(s.action))
    exclude("implausible_action", "action '" + s.action + "' matches '" + *p + "' (not plausible on land)");

  // Geometry and motion.
  if (!fs::exists(anime_path)) {
    exclude("missing_anime", "no " + s.name + ".anime in " + folder.string());
    return s;
  }
  s.file = fs::relative(anime_path, source_dir).generic_string();
  try {
    AnimeReader reader(anime_path);
    s.sha256 = Sha256File(anime_path);
    int total = reader.num_frames();
    s.num_frames = options.max_frames > 0 ? std::min(total, options.max_frames) : total;
    s.num_vertices = reader.num_vertices();
    s.num_faces = reader.num_faces();
    Placement unplaced = s.placement;  // scale and up only
    std::vector<double> min_z(s.num_frames);
    std::vector<Vec3d> centroid(s.num_frames);
    Vec3d lo0, hi0;
    for (int f = 0; f < s.num_frames; ++f) {
      MatX3d x = unplaced.Apply(reader.Frame(f));
      min_z[f] = x.col(2).minCoeff();
      centroid[f] = x.colwise().mean().transpose();
      if (f == 0) {
        lo0 = x.colwise().minCoeff().transpose();
        hi0 = x.colwise().maxCoeff().transpose();
      }
    }
    double ground = *std::min_element(min_z.begin(), min_z.end());
    s.placement.translation = Vec3d(-centroid[0].x(), -centroid[0].y(), -ground);
    s.body_height = hi0.z() - lo0.z();
    s.body_length = std::max(hi0.x() - lo0.x(), hi0.y() - lo0.y());
    if (!(s.body_height > 0) || !(s.body_length > 0))
      throw FormatError(anime_path.string(), "frame 0 has zero extent", "the mesh is degenerate");
    double contact = Median(min_z);
    s.penetration = contact - ground;
    for (int f = 1; f < s.num_frames; ++f)
      s.max_root_step = std::max(s.max_root_step, (centroid[f] - centroid[f - 1]).norm());
    s.max_lift = *std::max_element(min_z.begin(), min_z.end()) - contact;
    double duration = s.num_frames / s.fps;
    if (duration < options.min_duration_s)
      exclude("too_short", fmt::format("{} frames at {} fps = {:.3f} s < {} s", s.num_frames, s.fps, duration,
                                       options.min_duration_s));
    if (s.penetration > options.max_penetration * s.body_height)
      exclude("ground_penetration",
              fmt::format("lowest point goes {:.4f} m below the median contact level (limit {:.2f} × body height "
                          "{:.4f} m)",
                          s.penetration, options.max_penetration, s.body_height));
    if (s.max_root_step > options.max_root_step * s.body_length)
      exclude("root_jump", fmt::format("root moves {:.4f} m in one frame (limit {:.2f} × body length {:.4f} m)",
                                       s.max_root_step, options.max_root_step, s.body_length));
    if (s.max_lift > options.max_lift * s.body_height)
      exclude("root_jump", fmt::format("whole body lifts {:.4f} m above the contact level (limit {:.2f} × body "
                                       "height {:.4f} m)",
                                       s.max_lift, options.max_lift, s.body_height));
  } catch (const Error& e) {
    exclude("corrupt_source", e.OneLine());
  }
  return s;
}

namespace {

JobParams SampleParams(const PlanOptions& o, const SourceInfo& source, const SpeciesEntry& species, CameraMode mode,
                       const std::string& job_name, const std::vector<AppearanceVariant>* appearance) {
  const std::string k = o.seed + "/" + job_name + "/";
  JobParams p;
  // The texture belongs to the animal (source), so all camera modes of a sequence share it.
  int n_tex = static_cast<int>(species.textures.size());
  p.texture_variant = std::min(n_tex - 1, static_cast<int>(HashUniform(o.seed + "/" + source.name + "/texture") * n_tex));
  p.texture_name = species.textures[p.texture_variant].name;
  if (appearance && !appearance->empty()) {
    const int n = static_cast<int>(appearance->size());
    p.appearance = (*appearance)[std::min(n - 1, static_cast<int>(HashUniform(o.seed + "/" + source.name + "/appearance") * n))].name;
  }
  int n_hdri = static_cast<int>(o.hdris.size());
  p.hdri = o.hdris[std::min(n_hdri - 1, static_cast<int>(HashUniform(k + "hdri") * n_hdri))];
  p.hdri_rotation_rad = HashUniform(k + "hdri_rotation", 0, 2 * std::numbers::pi);
  p.hdri_strength = HashUniform(k + "hdri_strength", 0.8, 1.2);
  p.sun_strength = HashUniform(k + "sun_strength", 2.0, 4.0);
  p.terrain_seed = static_cast<std::uint32_t>(SeedFromKey(k + "terrain") & 0xffffffffu);
  p.terrain_relief_m = HashUniform(k + "terrain_relief", 0.3, 1.5);
  p.azimuth_rad = HashUniform(k + "azimuth", 0, 2 * std::numbers::pi);
  p.elevation_rad = Deg(HashUniform(k + "elevation", o.elevation_min_deg, o.elevation_max_deg));
  p.fov_x_rad = Deg(HashUniform(k + "fov_x", o.fov_min_deg, o.fov_max_deg));
  if (mode == CameraMode::kFixed)
    p.fill = HashUniform(k + "fill", o.fixed_fill_min, o.fixed_fill_max);
  else
    p.fill = HashUniform(k + "fill", o.fill_min, o.fill_max);
  double r = o.target_offset_max * std::sqrt(HashUniform(k + "target_offset_r"));
  double a = HashUniform(k + "target_offset_angle", 0, 2 * std::numbers::pi);
  p.target_offset = Vec2d(r * std::cos(a), r * std::sin(a));
  if (mode != CameraMode::kOrbit) {
    p.jitter_rotation_sigma_rad = Deg(HashUniform(k + "jitter_rotation", o.jitter_rotation_min_deg, o.jitter_rotation_max_deg));
    p.jitter_translation_sigma = HashUniform(k + "jitter_translation", o.jitter_translation_min, o.jitter_translation_max);
  } else {
    double sign = HashUniform(k + "orbit_direction") < 0.5 ? -1.0 : 1.0;
    p.orbit_angle_rad = sign * Deg(HashUniform(k + "orbit_angle", o.orbit_min_deg, o.orbit_max_deg));
  }
  p.smoothing_s = HashUniform(k + "smoothing", o.smoothing_min_s, o.smoothing_max_s);
  p.width = o.width;
  p.height = o.height;
  p.samples = o.samples;
  p.render_seed = static_cast<std::uint32_t>(SeedFromKey(k + "render_seed") & 0x7fffffffu);
  return p;
}



// HDRIs, appearance variants and the terrain named by the options: checked, recorded by content
// (names, SHA-256) and, separately, by machine path.
void ScanExternalAssets(const PlanOptions& o, Plan& plan) {
  auto absolute = [](const fs::path& p) { return fs::absolute(p).lexically_normal().string(); };
  if (!o.hdri_dir.empty()) {
    RequireDirectory(o.hdri_dir, "HDRI folder (--hdri-dir)");
    plan.hdri_dir = absolute(o.hdri_dir);
    for (const auto& file : ListFiles(o.hdri_dir, {".exr", ".hdr"})) {
      const cv::Size size = CheckEquirectangular(file);
      plan.hdri_files.push_back(Json{{"name", file.filename().string()},
                                     {"sha256", Sha256File(file)},
                                     {"width", size.width},
                                     {"height", size.height}});
    }
    if (plan.hdri_files.empty())
      throw UsageError(o.hdri_dir.string(), "holds no .exr or .hdr file", "put equirectangular HDRIs there");
  }
  if (!o.appearance_dir.empty()) {
    plan.appearance_dir = absolute(o.appearance_dir);
    plan.appearance = ScanAppearance(o.appearance_dir);
  }
  if (!o.terrain.empty()) {
    RequireFile(o.terrain, "terrain mesh (--terrain)");
    const Mesh terrain = ReadMesh(o.terrain);
    plan.terrain_file = absolute(o.terrain);
    plan.terrain = Json{{"name", o.terrain.filename().string()},
                        {"sha256", Sha256File(o.terrain)},
                        {"num_vertices", terrain.num_vertices()},
                        {"num_faces", terrain.num_faces()}};
  }
}

// With species targets, the targets name the species (in their order).
PlanOptions WithTargetSpecies(const PlanOptions& requested) {
  if (requested.targets.empty()) return requested;
  PlanOptions o = requested;
  o.species.clear();
  for (const auto& t : requested.targets) o.species.push_back(t.species);
  if (requested.species != PlanOptions().species && requested.species != o.species)
    throw UsageError("", "--species and --targets name different species",
                     "give only --targets SPECIES=COUNT,... (it selects the species)");
  return o;
}

// Selection key of an animation: a hash of the seed and the animation's own name, so adding
// or removing other sources never changes which of two animations ranks first.
double SelectionKey(const PlanOptions& o, const std::string& source) { return HashUniform(o.seed + "/select/" + source); }

bool BySelectionKey(const PlanOptions& o, const SourceInfo* a, const SourceInfo* b) {
  const double ka = SelectionKey(o, a->name), kb = SelectionKey(o, b->name);
  return ka != kb ? ka < kb : a->name < b->name;
}

// Keeps, per species target, the `animations` included sources with the smallest selection key;
// the others get the exclusion "over_target". Throws ValueError naming every species that has
// fewer usable animations than its target, with the reasons its other sources were excluded.
void SelectSpeciesTargets(const PlanOptions& o, std::vector<SourceInfo>& sources) {
  std::vector<std::string> shortfalls;
  for (const auto& t : o.targets) {
    std::vector<SourceInfo*> usable;
    std::map<std::string, int> reasons;
    for (auto& s : sources) {
      if (s.species != t.species) continue;
      if (s.included)
        usable.push_back(&s);
      else
        for (const auto& e : s.exclusions) ++reasons[e.code];
    }
    if (static_cast<int>(usable.size()) < t.animations) {
      std::string why;
      for (const auto& [code, n] : reasons) why += fmt::format("{}{} {}", why.empty() ? "" : ", ", n, code);
      shortfalls.push_back(fmt::format("{}: {} usable of {} wanted ({} short{})", t.species, usable.size(),
                                       t.animations, t.animations - static_cast<int>(usable.size()),
                                       why.empty() ? "" : "; other " + t.species + " sources excluded: " + why));
      continue;
    }
    std::sort(usable.begin(), usable.end(), [&](const SourceInfo* a, const SourceInfo* b) { return BySelectionKey(o, a, b); });
    for (size_t i = static_cast<size_t>(t.animations); i < usable.size(); ++i) {
      usable[i]->included = false;
      usable[i]->exclusions.push_back(
          {"over_target", fmt::format("rank {} of {} usable {} animations by selection hash; the target is {}", i + 1,
                                      usable.size(), t.species, t.animations)});
    }
  }
  if (!shortfalls.empty()) {
    std::string list;
    for (const auto& line : shortfalls) list += "\n  " + line;
    throw ValueError(o.source_dir.string(), "too few animations for the species targets:" + list,
                     "add sources, lower --targets, or check the filters (paw4d-gen plan without --targets lists every "
                     "exclusion in plan.json)");
  }
}

// Included sources ordered by (species in options order, selection key): the order in which
// camera modes are dealt out and ablation animations counted.
std::vector<const SourceInfo*> SelectedAnimationsInOrder(const PlanOptions& o, const std::vector<SourceInfo>& sources) {
  std::vector<const SourceInfo*> order;
  for (const auto& s : sources)
    if (s.included) order.push_back(&s);
  auto species_rank = [&](const std::string& sp) { return std::find(o.species.begin(), o.species.end(), sp) - o.species.begin(); };
  std::sort(order.begin(), order.end(), [&](const SourceInfo* a, const SourceInfo* b) {
    const auto ra = species_rank(a->species), rb = species_rank(b->species);
    return ra != rb ? ra < rb : BySelectionKey(o, a, b);
  });
  return order;
}

// The animations of the ablation split. With an explicit list: exactly those (each must be an
// included animation). Else `num_ablation` animations stratified by species (largest-remainder
// quotas of num_ablation × species share, ties to the earlier species), within a species the
// smallest HashUniform("<seed>/split/<source>").
std::set<std::string> AblationAnimations(const PlanOptions& o, const std::vector<const SourceInfo*>& animations,
                                         const std::vector<std::string>& explicit_names) {
  std::set<std::string> chosen;
  if (!explicit_names.empty() || !o.ablation_list.empty()) {
    for (const auto& name : explicit_names) {
      const bool known = std::any_of(animations.begin(), animations.end(), [&](const SourceInfo* s) { return s->name == name; });
      if (!known)
        throw UsageError(o.ablation_list.string(), "ablation animation '" + name + "' is not an included animation of the plan",
                         "list source names (<objectID>_<action>) that pass the filters");
      chosen.insert(name);
    }
    return chosen;
  }
  const int total = static_cast<int>(animations.size());
  const int wanted = std::min(o.num_ablation, total);
  if (wanted < o.num_ablation)
    LogWarning("plan: --num-ablation {} exceeds the {} animations: all of them go to the ablation split", o.num_ablation,
               total);
  if (wanted == 0) return chosen;
  std::vector<std::string> species;
  std::map<std::string, std::vector<const SourceInfo*>> by_species;
  for (const SourceInfo* s : animations) {
    if (by_species[s->species].empty()) species.push_back(s->species);
    by_species[s->species].push_back(s);
  }
  std::map<std::string, int> quota;
  std::vector<std::pair<double, size_t>> remainders;  // (-remainder, species index): ties to the earlier species
  int assigned = 0;
  for (size_t i = 0; i < species.size(); ++i) {
    const double exact = static_cast<double>(wanted) * by_species[species[i]].size() / total;
    quota[species[i]] = static_cast<int>(std::floor(exact));
    assigned += quota[species[i]];
    remainders.push_back({-(exact - std::floor(exact)), i});
  }
  std::sort(remainders.begin(), remainders.end());
  for (size_t k = 0; assigned < wanted; ++k, ++assigned) ++quota[species[remainders[k].second]];
  for (const auto& sp : species) {
    std::vector<const SourceInfo*> pool = by_species[sp];
    std::sort(pool.begin(), pool.end(), [&](const SourceInfo* a, const SourceInfo* b) {
      const double ka = HashUniform(o.seed + "/split/" + a->name), kb = HashUniform(o.seed + "/split/" + b->name);
      return ka != kb ? ka < kb : a->name < b->name;
    });
    for (int i = 0; i < quota[sp]; ++i) chosen.insert(pool[i]->name);
  }
  return chosen;
}

}  // namespace

cv::Size CheckEquirectangular(const fs::path& path) {
  cv::Mat image;
  try {
    image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw FormatError(path.string(), std::string("cannot decode the HDRI: ") + e.what(), "use an .exr or .hdr file");
  }
  if (image.empty()) throw FormatError(path.string(), "cannot decode the HDRI", "use a complete .exr or .hdr file");
  if (image.channels() < 3)
    throw FormatError(path.string(), fmt::format("HDRI has {} channel(s), expected RGB", image.channels()), "");
  if (std::abs(image.cols - 2 * image.rows) > 1)
    throw FormatError(path.string(),
                      fmt::format("HDRI is {}×{}, not equirectangular (width must be twice the height)", image.cols,
                                  image.rows),
                      "use a latitude-longitude (equirectangular) panorama");
  return image.size();
}

Plan MakePlan(const PlanOptions& requested) {
  const PlanOptions options = WithTargetSpecies(requested);
  options.Check();
  RequireDirectory(options.source_dir, "source folder (--source)");
  SpeciesTable table = options.species_table.empty() ? DefaultSpeciesTable() : ReadSpeciesTable(options.species_table);
  for (const auto& name : options.species) {
    const SpeciesEntry* e = table.Find(name);
    if (!e)
      throw UsageError("", "--species names '" + name + "', which the species table does not define",
                       "see paw4d-gen plan --print-species-table");
    if (e->category != kCategoryTerrestrialQuadruped)
      throw UsageError("", "--species names '" + name + "' of category " + e->category,
                       "only terrestrial_quadruped species can be rendered");
  }
  std::vector<std::string> deny = options.deny_list.empty() ? std::vector<std::string>{} : ReadDenyList(options.deny_list);
  std::vector<std::string> allow = options.allow_list.empty() ? std::vector<std::string>{} : ReadDenyList(options.allow_list);
  if (!options.allow_list.empty() && allow.empty())
    throw UsageError(options.allow_list.string(), "the allow list names no sequence", "one name or glob per line");
  std::vector<std::string> ablation_names =
      options.ablation_list.empty() ? std::vector<std::string>{} : ReadDenyList(options.ablation_list);

  // DeformingThings4D layout: SOURCE/<name>/<name>.anime; also flat SOURCE/<name>.anime.
  std::vector<fs::path> candidates;
  std::vector<fs::path> entries;
  for (const auto& e : fs::directory_iterator(options.source_dir)) entries.push_back(e.path());
  std::sort(entries.begin(), entries.end());
  for (const auto& p : entries) {
    std::string fname = p.filename().string();
    if (fname.empty() || fname[0] == '.') continue;
    if (fs::is_directory(p)) {
      fs::path expected = p / (fname + ".anime");
      if (!fs::exists(expected)) {
        auto any = ListFiles(p, {".anime"});
        if (any.size() == 1) expected = any[0];
      }
      candidates.push_back(expected);
    } else if (p.extension() == ".anime") {
      candidates.push_back(p);
    }
  }
  if (candidates.empty())
    throw IoError(options.source_dir.string(), "no sequences found (expected <name>/<name>.anime folders)",
                  "point --source at a DeformingThings4D-layout folder, or create one with paw4d-gen animals --out DIR");

  Plan plan;
  plan.source_dir = fs::absolute(options.source_dir).lexically_normal().string();
  plan.species_table = table;
  ScanExternalAssets(options, plan);
  PlanOptions sampled = options;
  if (!options.hdri_dir.empty()) {
    sampled.hdris.clear();
    for (const auto& h : plan.hdri_files) sampled.hdris.push_back(h.at("name").get<std::string>());
  }
  std::set<std::string> seen;
  for (const auto& c : candidates) {
    SourceInfo s = AnalyseSource(options.source_dir, c, options, table, deny);
    if (!seen.insert(s.name).second) s.exclusions.push_back({"duplicate", "another source has the same name"});
    if (!allow.empty() && std::none_of(allow.begin(), allow.end(), [&](const auto& p) { return GlobMatch(p, s.name); }))
      s.exclusions.push_back({"not_on_allow_list", "matches no entry of --allow-list"});
    s.included = s.exclusions.empty();
    plan.sources.push_back(std::move(s));
  }
  std::sort(plan.sources.begin(), plan.sources.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  if (!options.targets.empty()) SelectSpeciesTargets(options, plan.sources);

  const std::vector<const SourceInfo*> animations = SelectedAnimationsInOrder(options, plan.sources);
  int included_index = 0;
  for (const auto& s : plan.sources) {
    if (!s.included) continue;
    const SpeciesEntry& species = *table.Find(s.species);
    std::vector<CameraMode> modes = options.camera_modes;
    const int n = static_cast<int>(options.camera_modes.size());
    if (options.mode_policy == ModePolicy::kOne) {
      const auto pos = std::find(animations.begin(), animations.end(), &s) - animations.begin();
      modes = {options.camera_modes[pos % n]};
    } else if (options.modes_per_source > 0) {
      modes.clear();
      for (int k = 0; k < std::min(options.modes_per_source, n); ++k)
        modes.push_back(options.camera_modes[(included_index + k) % n]);
    }
    ++included_index;
    for (const CameraMode mode : modes) {
      PlanJob job;
      job.camera_mode = mode;
      job.name = s.name + "_" + CameraModeName(mode);
      job.source = s.name;
      job.species = s.species;
      job.seed = Hex16(SeedFromKey(options.seed + "/" + job.name));
      job.num_frames = s.num_frames;
      job.fps = s.fps;
      auto variants = plan.appearance.find(s.object_id);
      job.params = SampleParams(sampled, s, species, job.camera_mode, job.name,
                                variants == plan.appearance.end() ? nullptr : &variants->second);
      plan.jobs.push_back(std::move(job));
    }
  }
  // Ablation split by animation: every video of an ablation animation is in "ablation".
  const std::set<std::string> ablation = AblationAnimations(options, animations, ablation_names);
  for (auto& job : plan.jobs)
    if (ablation.count(job.source)) job.split = "ablation";

  Json recorded = options.ToJson();
  recorded["deny_list"] = deny;
  recorded["allow_list"] = allow;
  recorded["ablation_list"] = ablation_names;
  plan.manifest = MakeManifest(kPlanFormat, kPlanFormatVersion, "paw4d-gen", recorded);
  return plan;
}

Json PlanToJson(const Plan& plan) {
  Json j = plan.manifest;
  if (!plan.source_dir.empty()) j["source_dir"] = plan.source_dir;
  if (!plan.hdri_dir.empty()) j["hdri_dir"] = plan.hdri_dir;
  if (!plan.appearance_dir.empty()) j["appearance_dir"] = plan.appearance_dir;
  if (!plan.terrain_file.empty()) j["terrain_file"] = plan.terrain_file;
  std::map<std::string, int> by_reason;
  for (const auto& s : plan.sources)
    for (const auto& e : s.exclusions) ++by_reason[e.code];
  std::map<std::string, int> by_species;
  for (const auto& job : plan.jobs) ++by_species[job.species];
  int excluded = static_cast<int>(plan.sources.size()) - plan.num_included();
  j["summary"] = Json{{"sources", plan.sources.size()},
                      {"included", plan.num_included()},
                      {"excluded", excluded},
                      {"jobs", plan.jobs.size()},
                      {"jobs_per_species", by_species},
                      {"exclusion_reasons", by_reason}};
  j["species_table"] = plan.species_table.ToJson();
  if (!plan.hdri_files.empty()) j["hdri_files"] = plan.hdri_files;
  if (!plan.appearance.empty()) {
    Json a = Json::object();
    for (const auto& [id, variants] : plan.appearance) {
      Json list = Json::array();
      for (const auto& v : variants) list.push_back(v.ToJson());
      a[id] = list;
    }
    j["appearance"] = a;
  }
  if (!plan.terrain.empty()) j["terrain"] = plan.terrain;
  Json sources = Json::array();
  for (const auto& s : plan.sources) sources.push_back(s.ToJson());
  j["sources"] = sources;
  Json jobs = Json::array();
  for (const auto& job : plan.jobs) jobs.push_back(job.ToJson());
  j["jobs"] = jobs;
  return j;
}

Plan PlanFromJson(const Json& json, const std::string& file) {
  CheckManifest(json, kPlanFormat, kPlanFormatVersion, file);
  Plan plan;
  plan.manifest = Json::object();
  for (const char* key : {"format", "format_version", "tool", "options"})
    if (json.contains(key)) plan.manifest[key] = json.at(key);
  // Absent in a dataset's copy of its plan (a machine path; render then needs --source).
  plan.source_dir = json.contains("source_dir") ? JsonGet<std::string>(json, "source_dir", file) : std::string();
  plan.species_table = SpeciesTable::FromJson(JsonGet<Json>(json, "species_table", file), file);
  auto optional_string = [&](const char* key) { return json.contains(key) ? JsonGet<std::string>(json, key, file) : std::string(); };
  plan.hdri_dir = optional_string("hdri_dir");
  plan.appearance_dir = optional_string("appearance_dir");
  plan.terrain_file = optional_string("terrain_file");
  if (json.contains("hdri_files")) plan.hdri_files = JsonGet<Json>(json, "hdri_files", file);
  if (json.contains("terrain")) plan.terrain = JsonGet<Json>(json, "terrain", file);
  if (json.contains("appearance")) {
    const Json appearance = JsonGet<Json>(json, "appearance", file);
    for (const auto& [id, list] : appearance.items())
      for (const auto& v : list) plan.appearance[id].push_back(AppearanceVariant::FromJson(v, file));
  }
  for (const auto& s : JsonGet<Json>(json, "sources", file)) plan.sources.push_back(SourceInfo::FromJson(s, file));
  std::set<std::string> names;
  for (const auto& j : JsonGet<Json>(json, "jobs", file)) {
    PlanJob job = PlanJob::FromJson(j, file);
    const SourceInfo* s = plan.FindSource(job.source);
    if (!s || !s->included)
      throw FormatError(file, "job '" + job.name + "' names source '" + job.source + "', which is not an included source",
                        "regenerate the plan with paw4d-gen plan");
    const SpeciesEntry* e = plan.species_table.Find(job.species);
    if (!e || job.params.texture_variant < 0 || job.params.texture_variant >= static_cast<int>(e->textures.size()))
      throw FormatError(file, "job '" + job.name + "' has an unknown species or texture variant",
                        "regenerate the plan with paw4d-gen plan");
    if (!job.params.appearance.empty()) {
      auto it = plan.appearance.find(s->object_id);
      const bool known = it != plan.appearance.end() &&
                         std::any_of(it->second.begin(), it->second.end(),
                                     [&](const AppearanceVariant& v) { return v.name == job.params.appearance; });
      if (!known)
        throw FormatError(file, "job '" + job.name + "' names appearance variant '" + job.params.appearance +
                                    "', which the plan's appearance list lacks",
                          "regenerate the plan with paw4d-gen plan");
    }
    if (!names.insert(job.name).second) throw FormatError(file, "job '" + job.name + "' is listed twice", "");
    plan.jobs.push_back(std::move(job));
  }
  return plan;
}

void WritePlan(const fs::path& path, const Plan& plan) { WriteJson(path, PlanToJson(plan)); }

Plan ReadPlan(const fs::path& path) { return PlanFromJson(ReadJson(path), path.string()); }

}  // namespace paw4d::gen
