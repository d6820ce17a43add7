// `paw4d-gen animals`: generation and writing of the built-in procedural animal set.
#include "dataset_gen/animals.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numbers>
#include <set>

#include <tbb/parallel_for.h>

#include "core/anime.h"
#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/log.h"
#include "core/npy.h"
#include "core/option_checks.h"
#include "core/progress.h"
#include "core/raster.h"
#include "core/version.h"
#include "model/model.h"

namespace paw4d::gen {
namespace {


Json SizesJson(const Animal& animal) {
  const AnimalMeasurements m = MeasureAnimal(animal);
  return Json{{"shoulder_height_m", animal.sizes.shoulder_height},
              {"head_body_length_m", animal.sizes.head_body_length},
              {"tail_length_m", animal.sizes.tail_length},
              {"measured_withers_height_m", m.withers_height},
              {"measured_head_body_length_m", m.head_body_length}};
}

// Ground plane: a checkerboard of `n`×`n` tiles of side `tile`, centred on (cx, cy), z = 0.
void AppendGround(double cx, double cy, double tile, int n, MatX3d* vertices, MatX3i* faces, MatX3d* colors) {
  const int v0 = static_cast<int>(vertices->rows()), f0 = static_cast<int>(faces->rows());
  vertices->conservativeResize(v0 + 4 * n * n, 3);
  colors->conservativeResize(v0 + 4 * n * n, 3);
  faces->conservativeResize(f0 + 2 * n * n, 3);
  int v = v0, f = f0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double x0 = cx + (i - 0.5 * n) * tile, y0 = cy + (j - 0.5 * n) * tile;
      const double shade = ((i + j) % 2 == 0) ? 0.78 : 0.62;
      const Vec3d corners[4] = {{x0, y0, 0}, {x0 + tile, y0, 0}, {x0 + tile, y0 + tile, 0}, {x0, y0 + tile, 0}};
      for (int c = 0; c < 4; ++c) {
        vertices->row(v + c) = corners[c].transpose();
        colors->row(v + c) = Vec3d::Constant(shade).transpose();
      }
      faces->row(f++) = Eigen::RowVector3i(v, v + 1, v + 2);
      faces->row(f++) = Eigen::RowVector3i(v, v + 2, v + 3);
      v += 4;
    }
}

}  // namespace

std::string AnimalSequenceName(const Animal& animal, Action action) {
  return animal.object_id + "_" + ActionName(action);
}

void AnimalsOptions::Check() const {
  const AnimalsOptions& options = *this;
  if (options.out.empty()) throw UsageError("", "--out is required", "pass the output directory, e.g. --out animals/");
  RequireInRange("--identities", options.identities, 1, 100, "use 1");
  // Bad --frames, --fps or --vertices are usage errors (exit 2), as in `paw4d-gen demo`.
  RethrowAsUsage([&] { AnimationOptions{options.num_frames, options.fps, options.seed}.Check(); });
  RethrowAsUsage([&] { AnimalBuildOptions{options.target_vertices}.Check(); });
}

cv::Mat RenderAnimalPreview(const MatX3d& vertices, const MatX3i& faces, const MatX3d& colors, const Vec3d& look_at,
                            double extent, double azimuth, double elevation, int width, int height) {
  MatX3d v = vertices;
  MatX3i f = faces;
  MatX3d c = colors.rows() == vertices.rows() ? colors : MatX3d(MatX3d::Constant(vertices.rows(), 3, 0.6));
  const double tile = std::max(0.1, std::round(extent * 4.0) / 16.0);
  AppendGround(std::round(look_at.x() / (2 * tile)) * 2 * tile, std::round(look_at.y() / (2 * tile)) * 2 * tile, tile, 16, &v,
               &f, &c);
  const Intrinsics K = Intrinsics::FromHorizontalFov(40.0 * std::numbers::pi / 180.0, width, height);
  const double distance = extent / (2 * std::tan(20.0 * std::numbers::pi / 180.0)) * 1.15;
  const Vec3d dir(std::cos(azimuth) * std::cos(elevation), std::sin(azimuth) * std::cos(elevation), std::sin(elevation));
  const Camera camera = LookAt(look_at + distance * dir, look_at, K);
  return ShadeMesh(camera, v, f, c, cv::Scalar(235, 225, 215));
}

Json WriteAnimalSequence(const fs::path& out, const Animal& animal, const AnimalClip& clip, uint64_t seed) {
  const std::string name = AnimalSequenceName(animal, clip.action);
  const fs::path dir = out / name;
  fs::create_directories(dir);
  Anime anime;
  anime.faces = animal.faces;
  anime.frames = clip.vertices;
  const fs::path anime_path = dir / (name + ".anime");
  WriteAnime(anime_path, anime);
  const int T = clip.num_frames();
  std::vector<double> joints;
  joints.reserve(static_cast<size_t>(T) * kAnimalNumJoints * 3);
  for (const MatX3d& j : clip.joints)
    for (int k = 0; k < kAnimalNumJoints; ++k)
      for (int c = 0; c < 3; ++c) joints.push_back(j(k, c));
  const fs::path joints_path = dir / (name + "_joints.npy");
  WriteNpy(joints_path, NpyArray::FromDoubles(joints, {T, kAnimalNumJoints, 3}, DType::kFloat32));

  Json contacts = Json::array();
  for (const auto& c : clip.contact) contacts.push_back(Json::array({int(c[0]), int(c[1]), int(c[2]), int(c[3])}));
  Json meta;
  meta["format"] = kAnimalSequenceFormat;
  meta["format_version"] = kAnimalsFormatVersion;
  meta["name"] = name;
  meta["object_id"] = animal.object_id;
  meta["action"] = ActionName(clip.action);
  meta["species"] = SpeciesName(animal.species);
  meta["fps"] = clip.fps;
  meta["num_frames"] = T;
  meta["num_vertices"] = animal.num_vertices();
  meta["num_faces"] = static_cast<int>(animal.faces.rows());
  meta["units"] = "metres";
  meta["up_axis"] = "z";
  meta["forward_axis"] = "x";
  meta["ground"] = "z = 0";
  meta["joint_layout"] = "smal35";
  meta["joint_names"] = model::Smal35JointNames();
  meta["joint_parents"] = std::vector<int>(AnimalJointParents().begin(), AnimalJointParents().end());
  meta["seed"] = seed;
  meta["generator"] = {{"name", "paw4d built-in procedural animals"},
                       {"version", kAnimalsGeneratorVersion},
                       {"toolkit_version", ToolkitVersion()},
                       {"git", GitHash()}};
  meta["sizes"] = SizesJson(animal);
  meta["gait"] = {{"stride_frequency_hz", clip.gait.frequency},
                  {"duty_factor", clip.gait.duty},
                  {"phase_lf_rf_lh_rh", std::vector<double>(clip.gait.phase.begin(), clip.gait.phase.end())},
                  {"speed_m_per_s", clip.gait.speed},
                  {"swing_lift_m", clip.gait.lift}};
  meta["foot_order"] = {"left_front", "right_front", "left_hind", "right_hind"};
  meta["contacts"] = contacts;
  meta["files"] = {{"anime", {{"path", anime_path.filename().string()}, {"sha256", Sha256File(anime_path)}}},
                   {"joints", {{"path", joints_path.filename().string()}, {"sha256", Sha256File(joints_path)}}}};
  WriteJson(dir / (name + ".json"), meta);

  return Json{{"name", name},
              {"object_id", animal.object_id},
              {"species", SpeciesName(animal.species)},
              {"action", ActionName(clip.action)},
              {"num_frames", T},
              {"fps", clip.fps},
              {"num_vertices", animal.num_vertices()},
              {"anime", name + "/" + name + ".anime"},
              {"anime_sha256", meta["files"]["anime"]["sha256"]},
              {"joints", name + "/" + name + "_joints.npy"},
              {"metadata", name + "/" + name + ".json"}};
}

Json GenerateAnimals(const AnimalsOptions& options) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  std::vector<Species> species;
  if (options.species.empty()) {
    species = AllSpecies();
  } else {
    for (const Species sp : options.species)
      if (std::find(species.begin(), species.end(), sp) == species.end()) species.push_back(sp);
  }
  std::vector<Action> actions;
  if (options.actions.empty()) {
    actions = AllActions();
  } else {
    for (const Action ac : options.actions)
      if (std::find(actions.begin(), actions.end(), ac) == actions.end()) actions.push_back(ac);
  }
  fs::create_directories(options.out);

  // Identities.
  struct Job {
    Species species;
    int index;
  };
  std::vector<Job> identity_jobs;
  for (Species s : species)
    for (int i = 0; i < options.identities; ++i) identity_jobs.push_back({s, i});
  std::vector<Animal> animals(identity_jobs.size());
  AnimalBuildOptions build;
  build.target_vertices = options.target_vertices;
  tbb::parallel_for(0, static_cast<int>(identity_jobs.size()), [&](int i) {
    animals[i] = BuildAnimal(identity_jobs[i].species, options.seed, identity_jobs[i].index, build);
  });
  // objectIDs must be unique: re-draw the code on a clash (deterministic order).
  std::set<std::string> used;
  for (size_t i = 0; i < animals.size(); ++i) {
    int salt = 0;
    while (used.count(animals[i].object_id)) {
      animals[i].object_id = MakeObjectId(animals[i].species, options.seed, identity_jobs[i].index + 1000 * (++salt));
    }
    used.insert(animals[i].object_id);
  }

  // Sequences.
  std::vector<std::pair<int, Action>> seq_jobs;
  for (size_t i = 0; i < animals.size(); ++i)
    for (Action a : actions) seq_jobs.push_back({static_cast<int>(i), a});
  std::vector<Json> entries(seq_jobs.size());
  Progress progress("animals", seq_jobs.size(), "sequence");
  AnimationOptions anim;
  anim.num_frames = options.num_frames;
  anim.fps = options.fps;
  anim.seed = options.seed;
  const fs::path preview_dir = options.out / "previews";
  tbb::parallel_for(0, static_cast<int>(seq_jobs.size()), [&](int k) {
    const Animal& animal = animals[seq_jobs[k].first];
    const AnimalClip clip = AnimateAnimal(animal, seq_jobs[k].second, anim);
    entries[k] = WriteAnimalSequence(options.out, animal, clip, options.seed);
    if (options.preview) {
      const int f = clip.num_frames() / 2;
      const Vec3d centre = 0.5 * (clip.joints[f].row(0) + clip.joints[f].row(6)).transpose();
      const double extent = 1.6 * animal.sizes.head_body_length + 0.4 * animal.sizes.tail_length;
      const cv::Mat image = RenderAnimalPreview(clip.vertices[f], animal.faces, animal.colors,
                                                Vec3d(centre.x(), centre.y(), 0.45 * animal.sizes.shoulder_height),
                                                extent, -1.2, 0.30);
      WritePng(preview_dir / (AnimalSequenceName(animal, clip.action) + ".png"), image);
      // A strip of 6 frames seen from the side (camera fixed on the clip's mean position).
      Vec3d mean = Vec3d::Zero();
      for (const MatX3d& j : clip.joints) mean += j.row(0).transpose();
      mean /= clip.num_frames();
      const double travel = (clip.joints.back().row(0) - clip.joints.front().row(0)).norm();
      std::vector<cv::Mat> tiles;
      for (int i = 0; i < 6; ++i) {
        const int g = std::min(clip.num_frames() - 1, i * clip.num_frames() / 6);
        const Vec3d c = clip.joints[g].row(0).transpose();
        tiles.push_back(RenderAnimalPreview(clip.vertices[g], animal.faces, animal.colors,
                                            Vec3d(travel > 0.5 * extent ? c.x() + 0.3 * animal.sizes.head_body_length : mean.x() + 0.3 * animal.sizes.head_body_length,
                                                  mean.y(), 0.6 * animal.sizes.shoulder_height),
                                            0.85 * extent, -std::numbers::pi / 2, 0.08, 160, 120));
      }
      cv::Mat strip;
      cv::hconcat(tiles, strip);
      WritePng(preview_dir / (AnimalSequenceName(animal, clip.action) + "_strip.png"), strip);
    }
    progress.Advance();
  });
  progress.Finish();
  if (options.preview) {
    tbb::parallel_for(0, static_cast<int>(animals.size()), [&](int i) {
      const Animal& a = animals[i];
      const double extent = 1.5 * a.sizes.head_body_length + 0.4 * a.sizes.tail_length;
      const Vec3d centre(0.5 * (a.rest_joints(0, 0) + a.rest_joints(6, 0)), 0, 0.5 * a.sizes.shoulder_height);
      WritePng(preview_dir / (a.object_id + "_rest_side.png"),
               RenderAnimalPreview(a.rest_vertices, a.faces, a.colors, centre, extent, -std::numbers::pi / 2, 0.12));
      WritePng(preview_dir / (a.object_id + "_rest_front.png"),
               RenderAnimalPreview(a.rest_vertices, a.faces, a.colors, centre, extent, -0.6, 0.35));
    });
  }

  Json opts{{"seed", options.seed},
            {"species", Json::array()},
            {"actions", Json::array()},
            {"identities", options.identities},
            {"num_frames", options.num_frames},
            {"fps", options.fps},
            {"target_vertices", options.target_vertices}};
  for (Species s : species) opts["species"].push_back(SpeciesName(s));
  for (Action a : actions) opts["actions"].push_back(ActionName(a));
  Json manifest = MakeManifest(kAnimalsFormat, kAnimalsFormatVersion, "paw4d-gen", opts);
  manifest["generator_version"] = kAnimalsGeneratorVersion;
  manifest["units"] = "metres";
  manifest["up_axis"] = "z";
  manifest["fps"] = options.fps;
  manifest["layout"] = "<objectID>_<action>/<objectID>_<action>.anime (DeformingThings4D)";
  Json ids = Json::array();
  for (const Animal& a : animals)
    ids.push_back(Json{{"object_id", a.object_id},
                       {"species", SpeciesName(a.species)},
                       {"num_vertices", a.num_vertices()},
                       {"num_faces", static_cast<int>(a.faces.rows())},
                       {"sizes", SizesJson(a)}});
  manifest["identities"] = ids;
  manifest["sequences"] = entries;
  WriteJson(options.out / "manifest.json", manifest);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  LogInfo("wrote {} sequences of {} animals to {} in {:.1f} s", entries.size(), animals.size(), options.out.string(), seconds);
  return manifest;
}

}  // namespace paw4d::gen
