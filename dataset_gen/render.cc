#include "dataset_gen/render.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <thread>

#include <opencv2/core.hpp>
#include <tbb/parallel_for.h>

#include "core/anime.h"
#include "core/errors.h"
#include "core/fs.h"
#include "core/image.h"
#include "core/log.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/progress.h"
#include "dataset_gen/appearance.h"
#include "core/version.h"
#include "formats/dataset.h"
#include "formats/dataset_layout.h"

#ifndef PAW4D_BLENDER_EXECUTABLE
#define PAW4D_BLENDER_EXECUTABLE ""
#endif
#ifndef PAW4D_BLENDER_SCRIPTS_DIR
#define PAW4D_BLENDER_SCRIPTS_DIR ""
#endif

namespace paw4d::gen {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

std::string EnvString(const char* name) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : std::string();
}

// Render settings shared by every job (recorded in meta.json).
constexpr double kAdaptiveThreshold = 0.02;
constexpr int kMaxBounces = 4;
constexpr const char* kViewTransform = "Filmic";
constexpr double kClipStart = 0.01, kClipEnd = 5000.0;  // metres
constexpr double kSensorWidthMm = 36.0;
constexpr double kSkyDepth = 1e9;  // Blender writes 1e10 where no surface is hit

MatX3d RoundToFloat(const MatX3d& x) { return x.cast<float>().cast<double>(); }

// The job's entry in the dataset manifest, and the common fields of its meta.json.
formats::DatasetSequence JobSequence(const PlanJob& job) {
  return {job.name, job.species, CameraModeName(job.camera_mode), job.split, job.num_frames, job.fps};
}

std::string Tail(const fs::path& log, size_t max_chars = 1500) {
  std::error_code ec;
  if (!fs::exists(log, ec)) return {};
  std::string text = ReadFileBytes(log);
  if (text.size() > max_chars) text = "..." + text.substr(text.size() - max_chars);
  return text;
}

void WriteRaw(const fs::path& path, const void* data, size_t bytes) {
  WriteFileAtomic(path, std::string_view(static_cast<const char*>(data), bytes));
}

}  // namespace

void RenderOptions::Check() const {
  if (plan.empty()) throw UsageError("", "--plan is required", "paw4d-gen render --plan plan.json --out DATASET");
  if (out.empty()) throw UsageError("", "--out is required", "paw4d-gen render --plan plan.json --out DATASET");
  if (shard_count < 1 || shard_index < 0 || shard_index >= shard_count)
    throw UsageError("", fmt::format("--jobs {}/{} is not a shard", shard_index, shard_count), "use I/N with 0 <= I < N");
  if (workers < 1 || workers > 256) throw UsageError("", "--workers must be in [1, 256]", "");
  if (threads < 0) throw UsageError("", "--threads must be >= 0", "0 uses cores / workers");
  if (max_jobs < 0) throw UsageError("", "--max-jobs must be >= 0", "0: no limit");
  if (device != RenderDevice::kCpu && device != RenderDevice::kCuda && device != RenderDevice::kOptix &&
      device != RenderDevice::kHip)
    throw UsageError("--device", "is not CPU, CUDA, OPTIX or HIP (ParseRenderDevice)", "Debian's Blender renders on CPU only");
}

const char* RenderDeviceName(RenderDevice device) {
  switch (device) {
    case RenderDevice::kCpu: return "CPU";
    case RenderDevice::kCuda: return "CUDA";
    case RenderDevice::kOptix: return "OPTIX";
    case RenderDevice::kHip: return "HIP";
  }
  return "?";
}

RenderDevice ParseRenderDevice(const std::string& name) {
  for (RenderDevice d : {RenderDevice::kCpu, RenderDevice::kCuda, RenderDevice::kOptix, RenderDevice::kHip})
    if (name == RenderDeviceName(d)) return d;
  throw UsageError("--device", "'" + name + "' is not CPU, CUDA, OPTIX or HIP", "Debian's Blender renders on CPU only");
}

Json JobTiming::ToJson() const {
  return Json{{"name", name},
              {"frames", frames},
              {"total_s", total_s},
              {"prepare_s", prepare_s},
              {"blender_s", blender_s},
              {"blender_startup_s", blender_startup_s},
              {"scene_build_s", scene_build_s},
              {"blender_render_s", blender_render_s},
              {"frame_render_s", frame_render_s},
              {"frame_update_s", frame_update_s},
              {"blender_other_s", blender_other_s},
              {"persistent_data", persistent_data},
              {"blender_startup_cpu_s", blender_startup_cpu_s},
              {"scene_build_cpu_s", scene_build_cpu_s},
              {"blender_render_cpu_s", blender_render_cpu_s},
              {"frame_render_cpu_s", frame_render_cpu_s},
              {"convert_s", convert_s},
              {"outside_render_fraction", OutsideRenderFraction()}};
}

std::pair<int, int> ParseShard(const std::string& text) {
  auto slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    size_t a = 0, b = 0;
    int i = std::stoi(text.substr(0, slash), &a);
    int n = std::stoi(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1 || n < 1 || i < 0 || i >= n) throw std::invalid_argument("range");
    return {i, n};
  } catch (const std::exception&) {
    throw UsageError("", "--jobs '" + text + "' is not a shard I/N", "e.g. --jobs 0/4 (0 <= I < N); Slurm: $SLURM_ARRAY_TASK_ID/N");
  }
}

std::string ResolveBlender(const std::string& override_path) {
  if (!override_path.empty()) return override_path;
  if (auto env = EnvString("PAW4D_BLENDER"); !env.empty()) return env;
  std::string built = PAW4D_BLENDER_EXECUTABLE;
  if (!built.empty() && built.find("NOTFOUND") == std::string::npos) return built;
  return "blender";
}

fs::path ResolveBlenderScripts(const fs::path& override_dir) {
  if (!override_dir.empty()) return override_dir;
  if (auto env = EnvString("PAW4D_BLENDER_SCRIPTS"); !env.empty()) return env;
  // The source tree's folder when it exists (build tree), else the installed copy next to the
  // executable: <prefix>/bin/paw4d-gen -> <prefix>/share/paw4d/blender_scripts.
  const fs::path source_dir(PAW4D_BLENDER_SCRIPTS_DIR);
  std::error_code ec;
  if (!source_dir.empty() && fs::is_directory(source_dir, ec)) return source_dir;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share/paw4d/blender_scripts";
    if (fs::is_directory(installed, ec)) return installed;
  }
  return source_dir;
}

int RunProcess(const std::vector<std::string>& argv, const fs::path& log_path) {
  PAW4D_CHECK(!argv.empty(), "empty command");
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  std::string log = log_path.string();
  pid_t parent = getpid();
  pid_t pid = fork();
  if (pid < 0) throw IoError("", std::string("fork failed: ") + std::strerror(errno), "too many processes?");
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(126);
    int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
      close(fd);
    }
    int null_fd = open("/dev/null", O_RDONLY);
    if (null_fd >= 0) {
      dup2(null_fd, 0);
      close(null_fd);
    }
    execvp(args[0], args.data());
    const char msg[] = "paw4d: exec failed\n";
    [[maybe_unused]] auto n = write(2, msg, sizeof(msg) - 1);
    _exit(127);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw IoError("", std::string("waitpid failed: ") + std::strerror(errno), "");
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

bool BlenderAvailable(const std::string& blender) {
  fs::path log = fs::temp_directory_path() / fmt::format("paw4d_blender_probe_{}.log", getpid());
  int rc = -1;
  try {
    rc = RunProcess({blender, "-b", "--factory-startup", "-noaudio", "--version"}, log);
  } catch (const Error&) {
    rc = -1;
  }
  std::error_code ec;
  fs::remove(log, ec);
  return rc == 0;
}

CameraPathParams CameraParamsForJob(const PlanJob& job) {
  CameraPathParams c;
  const JobParams& p = job.params;
  c.mode = job.camera_mode;
  c.width = p.width;
  c.height = p.height;
  c.fov_x_rad = p.fov_x_rad;
  c.azimuth_rad = p.azimuth_rad;
  c.elevation_rad = p.elevation_rad;
  c.fill = p.fill;
  c.target_offset = p.target_offset;
  c.jitter_rotation_sigma_rad = p.jitter_rotation_sigma_rad;
  c.jitter_translation_sigma = p.jitter_translation_sigma;
  c.orbit_angle_rad = p.orbit_angle_rad;
  c.smoothing_s = p.smoothing_s;
  c.fps = job.fps;
  c.jitter_key = job.seed;
  return c;
}

JobGeometry ComputeJobGeometry(const Plan& plan, const PlanJob& job) {
  const SourceInfo* source = plan.FindSource(job.source);
  if (!source) throw FormatError("", "job '" + job.name + "' names unknown source '" + job.source + "'", "regenerate the plan");
  fs::path anime_path = fs::path(plan.source_dir) / source->file;
  RequireFile(anime_path, "source .anime of job " + job.name);
  AnimeReader reader(anime_path);
  if (reader.num_vertices() != source->num_vertices || reader.num_frames() < job.num_frames)
    throw FormatError(anime_path.string(), "the source no longer matches the plan (vertex or frame count)",
                      "rerun paw4d-gen plan");
  JobGeometry g;
  g.faces = reader.faces();
  g.frames.resize(job.num_frames);
  tbb::parallel_for(0, job.num_frames, [&](int f) { g.frames[f] = RoundToFloat(source->placement.Apply(reader.Frame(f))); });
  g.boxes = FrameBoxes(g.frames);
  g.path = ComputeCameraPath(g.boxes, CameraParamsForJob(job));

  const MatX3d& x0 = g.frames[0];
  Vec3d lo = x0.colwise().minCoeff().transpose(), hi = x0.colwise().maxCoeff().transpose();
  g.body_height = hi.z() - lo.z();
  PAW4D_CHECK(g.body_height > 0, "flat animal");
  g.rest = (x0.rowwise() - lo.transpose()) / g.body_height;
  Vec3d centroid = x0.colwise().mean().transpose();
  Eigen::VectorXd dist = (x0.rowwise() - centroid.transpose()).rowwise().norm();
  double max_dist = std::max(dist.maxCoeff(), 1e-12);
  MatX3d normals = ComputeVertexNormals(x0, g.faces);
  g.part.resize(x0.rows(), 3);
  g.part.col(0) = dist / max_dist;
  g.part.col(1) = normals.col(2);
  g.part.col(2) = (x0.col(2).array() - lo.z()) / g.body_height;
  if (!job.params.appearance.empty()) g.appearance = ComputeJobAppearance(plan, job, *source, x0, g.body_height);
  return g;
}

JobAppearance ComputeJobAppearance(const Plan& plan, const PlanJob& job, const SourceInfo& source,
                                   const MatX3d& world_frame0, double body_height) {
  JobAppearance a;
  const auto list = plan.appearance.find(source.object_id);
  const AppearanceVariant* variant = nullptr;
  if (list != plan.appearance.end())
    for (const auto& v : list->second)
      if (v.name == job.params.appearance) variant = &v;
  if (!variant)
    throw FormatError("", "job '" + job.name + "' names unknown appearance variant '" + job.params.appearance + "'",
                      "regenerate the plan");
  const fs::path dir(plan.appearance_dir);
  std::string digest;
  for (const std::string& f : {variant->mesh_file, variant->texture_file, variant->colors_file})
    if (!f.empty()) digest += f + ":" + Sha256File(dir / f) + ";";
  if (Sha256Bytes(digest) != variant->sha256)
    throw FormatError((dir / source.object_id / variant->name).string(), "appearance files changed since planning",
                      "rerun paw4d-gen plan");
  a.kind = variant->kind;
  a.variant = variant->name;
  const Eigen::Index nv = world_frame0.rows();
  if (a.kind == "vertex_colors") {
    const fs::path file = dir / variant->colors_file;
    const NpyArray colors = ReadNpy(file);
    if (colors.ndim() != 2 || colors.shape[0] != nv || colors.shape[1] != 3)
      throw FormatError(file.string(), fmt::format("colors must have shape ({}, 3) for the .anime's {} vertices", nv, nv),
                        "write one linear RGB row per .anime vertex");
    const std::vector<double> v = colors.ToDoubles();
    a.colors.resize(nv, 3);
    for (Eigen::Index i = 0; i < nv; ++i)
      for (int c = 0; c < 3; ++c) {
        const double x = v[3 * i + c];
        if (!(x >= 0 && x <= 1))
          throw FormatError(file.string(), fmt::format("colour {} of vertex {} is {}, outside [0, 1]", c, i, x),
                            "store linear RGB in [0, 1]");
        a.colors(i, c) = x;
      }
    return a;
  }
  Mesh textured = ReadMesh(dir / variant->mesh_file);
  if (textured.uvs.rows() != textured.num_vertices())
    throw FormatError((dir / variant->mesh_file).string(), "the textured mesh has no UVs", "export it with its UV map");
  textured.vertices = source.placement.Apply(textured.vertices);  // same placement as the .anime: world metres
  const UvTransfer transfer = TransferUvs(textured, world_frame0);
  a.uv = transfer.uv;
  std::vector<double> d(transfer.distance.data(), transfer.distance.data() + transfer.distance.size());
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  a.median_distance_m = d[d.size() / 2];
  a.max_distance_m = transfer.distance.maxCoeff();
  if (a.median_distance_m > 0.05 * body_height)
    throw FormatError((dir / variant->mesh_file).string(),
                      fmt::format("the textured mesh does not lie on the animal: median distance {:.4f} m from the "
                                  ".anime's frame 0 (body height {:.3f} m)",
                                  a.median_distance_m, body_height),
                      "it must be the identity's rest pose in the .anime's units and axes");
  if (variant->texture_file.empty()) {  // embedded in the glTF/GLB; Blender gets it as a file
    const BaseColorTexture texture = ReadBaseColorTexture(dir / variant->mesh_file);
    if (texture.embedded_bytes.empty())
      throw FormatError((dir / variant->mesh_file).string(), "no embedded base-colour texture any more", "rerun paw4d-gen plan");
    a.embedded_image = texture.embedded_bytes;
    a.embedded_extension = texture.extension;
  } else {
    a.image = fs::absolute(dir / variant->texture_file);
  }
  return a;
}

Mesh ReadTerrainMesh(const fs::path& file) {
  Mesh terrain = ReadMesh(file);
  const std::string ext = file.extension().string();
  if (ext == ".glb" || ext == ".gltf" || ext == ".GLB" || ext == ".GLTF") {
    // glTF is +Y up (Blender's exporter writes (x, y, z) as (x, z, -y)): back to Z up.
    const MatX3d gltf = terrain.vertices;
    terrain.vertices.col(1) = -gltf.col(2);
    terrain.vertices.col(2) = gltf.col(1);
    if (terrain.normals.rows() > 0) {
      const MatX3d n = terrain.normals;
      terrain.normals.col(1) = -n.col(2);
      terrain.normals.col(2) = n.col(1);
    }
  }
  return terrain;
}

void CheckTerrainUnderPath(const Mesh& terrain, const Vec2d& path_lo, const Vec2d& path_hi, const std::string& file) {
  const Vec2d margin = 0.1 * (path_hi - path_lo) + Vec2d::Constant(0.05);
  const Vec2d lo = path_lo - margin, hi = path_hi + margin;
  constexpr double kFlatTolerance = 0.01;  // metres
  const auto not_flat = [&](double z, const std::string& where) {
    return FormatError(file,
                       fmt::format("the terrain is not flat at z = 0 under the animal's path: {} is at z = {:.3f} m "
                                   "(limit ±{} m)",
                                   where, z, kFlatTolerance),
                       "flatten the terrain around the animals' path (they walk on z = 0 around x = y = 0; glTF/GLB "
                       "files are read as +Y up, OBJ/PLY as Z up)");
  };
  // Vertices inside the region.
  for (int i = 0; i < terrain.num_vertices(); ++i) {
    const Vec3d p = terrain.vertices.row(i);
    if (p.x() >= lo.x() && p.x() <= hi.x() && p.y() >= lo.y() && p.y() <= hi.y() && std::abs(p.z()) > kFlatTolerance)
      throw not_flat(p.z(), fmt::format("vertex {} ({:.3f}, {:.3f})", i, p.x(), p.y()));
  }
  // The surface itself on a grid of points over the region (a coarse terrain may have no vertex
  // there): every point must lie under some triangle, and every triangle over it at z ≈ 0.
  constexpr int kGrid = 33;
  std::vector<char> covered(kGrid * kGrid, 0);
  const Vec2d step = (hi - lo) / (kGrid - 1);
  for (int t = 0; t < terrain.num_faces(); ++t) {
    const Vec3d a = terrain.vertices.row(terrain.faces(t, 0)), b = terrain.vertices.row(terrain.faces(t, 1)),
                c = terrain.vertices.row(terrain.faces(t, 2));
    const double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    if (std::abs(det) < 1e-12) continue;  // vertical or degenerate: covers no ground point
    const int i0 = std::max(0, static_cast<int>(std::ceil((std::min({a.x(), b.x(), c.x()}) - lo.x()) / step.x())));
    const int i1 = std::min(kGrid - 1, static_cast<int>(std::floor((std::max({a.x(), b.x(), c.x()}) - lo.x()) / step.x())));
    const int j0 = std::max(0, static_cast<int>(std::ceil((std::min({a.y(), b.y(), c.y()}) - lo.y()) / step.y())));
    const int j1 = std::min(kGrid - 1, static_cast<int>(std::floor((std::max({a.y(), b.y(), c.y()}) - lo.y()) / step.y())));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const Vec2d p = lo + Vec2d(i * step.x(), j * step.y());
        const double wb = ((p.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (p.y() - a.y())) / det;
        const double wc = ((b.x() - a.x()) * (p.y() - a.y()) - (p.x() - a.x()) * (b.y() - a.y())) / det;
        if (wb < -1e-9 || wc < -1e-9 || wb + wc > 1 + 1e-9) continue;
        const double z = (1 - wb - wc) * a.z() + wb * b.z() + wc * c.z();
        if (std::abs(z) > kFlatTolerance)
          throw not_flat(z, fmt::format("the surface at ({:.3f}, {:.3f}) (triangle {})", p.x(), p.y(), t));
        covered[j * kGrid + i] = 1;
      }
  }
  for (int j = 0; j < kGrid; ++j)
    for (int i = 0; i < kGrid; ++i)
      if (!covered[j * kGrid + i]) {
        const Vec2d p = lo + Vec2d(i * step.x(), j * step.y());
        throw FormatError(file,
                          fmt::format("the terrain does not cover the ground under the animal's path: nothing at "
                                      "(x, y) = ({:.3f}, {:.3f}) (the path spans x {:.2f}..{:.2f}, y {:.2f}..{:.2f})",
                                      p.x(), p.y(), path_lo.x(), path_hi.x(), path_lo.y(), path_hi.y()),
                          "extend the terrain under the path (Z up, metres; glTF/GLB +Y up)");
      }
  LogDebug("{}: terrain flat within {} m at z = 0 on a {}x{} grid under the animal's path", file, kFlatTolerance, kGrid, kGrid);
}

bool IsJobFinished(const fs::path& out, const std::string& job_name) { return fs::exists(out / job_name / "meta.json"); }

namespace {

std::string EmbeddedTextureFile(const JobAppearance& a) { return "texture" + a.embedded_extension; }

// The job file's "appearance": {} for the procedural coat.
Json AppearanceJson(const JobAppearance& a) {
  if (a.kind == "textured_mesh")  // image: absolute, or relative to the job file (embedded texture written there)
    return Json{{"kind", a.kind},
                {"uv_file", "uv.f32"},
                {"image", a.embedded_image.empty() ? a.image.string() : EmbeddedTextureFile(a)}};
  if (a.kind == "vertex_colors") return Json{{"kind", a.kind}, {"colors_file", "colors.f32"}};
  return Json::object();
}

Json BlenderJobJson(const Plan& plan, const PlanJob& job, const JobGeometry& g, int threads, RenderDevice device) {
  const SourceInfo& source = *plan.FindSource(job.source);
  const SpeciesEntry& species = *plan.species_table.Find(job.species);
  const TextureVariant& tex = species.textures.at(job.params.texture_variant);
  Json cams = Json::array();
  for (const auto& cam : g.path.cameras.frames) {
    Mat4d m = BlenderMatrixWorldFromOpenCv(cam.world_from_camera);
    std::vector<double> rows;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) rows.push_back(m(r, c));
    BlenderLens lens = BlenderLensFromIntrinsics(cam.intrinsics, kSensorWidthMm);
    cams.push_back(Json{{"matrix_world", rows}, {"lens_mm", lens.lens_mm}, {"sensor_width_mm", lens.sensor_width_mm}});
  }
  // Flat zone: a disc around the animal's path that also contains every camera; the relief
  // rises only outside it.
  Vec3d lo = g.boxes[0].lo, hi = g.boxes[0].hi;
  for (const auto& b : g.boxes) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  Vec2d center(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()));
  double radius = 0.5 * Vec2d(hi.x() - lo.x(), hi.y() - lo.y()).norm();
  for (const auto& cam : g.path.cameras.frames)
    radius = std::max(radius, (cam.center_in_world().head<2>() - center).norm());
  radius += 2.0 + 0.5 * g.body_height;
  Json material = tex.ToJson();
  material["patch_offset"] = HashUniform(source.sha256 + "/" + tex.name + "/patch_offset", 0, 100);
  Json world{{"hdri", job.params.hdri}, {"rotation_rad", job.params.hdri_rotation_rad}, {"strength", job.params.hdri_strength}};
  if (!plan.hdri_dir.empty()) world["hdri_path"] = (fs::path(plan.hdri_dir) / job.params.hdri).string();
  Json job_json{{"format", kBlenderJobFormat},
              {"format_version", kBlenderJobFormatVersion},
              {"name", job.name},
              {"width", job.params.width},
              {"height", job.params.height},
              {"num_frames", job.num_frames},
              {"num_vertices", g.frames[0].rows()},
              {"num_faces", g.faces.rows()},
              {"vertices_file", "vertices.f32"},
              {"faces_file", "faces.i32"},
              {"rest_file", "rest.f32"},
              {"part_file", "part.f32"},
              {"cameras", cams},
              {"clip_start", kClipStart},
              {"clip_end", kClipEnd},
              {"world", world},
              {"sun", {{"strength", job.params.sun_strength}, {"angle_deg", 1.5}}},
              {"terrain",
               {{"seed", job.params.terrain_seed},
                {"grid", 161},
                {"half_size", 1000.0},
                {"flat_center", {center.x(), center.y()}},
                {"flat_radius", radius},
                {"ramp", 15.0},
                {"feature_size", 25.0},
                {"relief_amplitude", job.params.terrain_relief_m},
                {"grass_dark", {0.035, 0.08, 0.02}},
                {"grass_light", {0.12, 0.22, 0.045}},
                {"soil", {0.20, 0.15, 0.08}}}},
              {"material", material},
              {"appearance", AppearanceJson(g.appearance)},
              {"render",
               {{"samples", job.params.samples},
                {"adaptive_threshold", kAdaptiveThreshold},
                {"seed", job.params.render_seed},
                {"max_bounces", kMaxBounces},
                {"threads", threads},
                {"device", RenderDeviceName(device)},
                {"view_transform", kViewTransform}}},
              {"output_dir", "out"}};
  if (!plan.terrain_file.empty()) {
    // A user terrain replaces the procedural grid (same material); raw arrays like the animal's.
    job_json["terrain"]["mesh_vertices_file"] = "terrain_vertices.f32";
    job_json["terrain"]["mesh_faces_file"] = "terrain_faces.i32";
  }
  return job_json;
}

// Reads the plan's terrain mesh (world frame: Z up, metres; checked by CheckTerrainUnderPath
// under the animal's whole path) and writes it for Blender.
void WriteUserTerrain(const Plan& plan, const JobGeometry& g, const fs::path& work, Json& job_json) {
  const fs::path file(plan.terrain_file);
  if (Sha256File(file) != plan.terrain.value("sha256", std::string()))
    throw FormatError(file.string(), "the terrain file changed since planning", "rerun paw4d-gen plan");
  const Mesh terrain = ReadTerrainMesh(file);
  Vec3d lo = g.boxes[0].lo, hi = g.boxes[0].hi;
  for (const auto& b : g.boxes) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  CheckTerrainUnderPath(terrain, lo.head<2>(), hi.head<2>(), file.string());
  const MatX3f v = terrain.vertices.cast<float>();
  WriteRaw(work / "terrain_vertices.f32", v.data(), static_cast<size_t>(v.size()) * sizeof(float));
  WriteRaw(work / "terrain_faces.i32", terrain.faces.data(), static_cast<size_t>(terrain.faces.size()) * sizeof(int32_t));
  job_json["terrain"]["mesh_num_vertices"] = terrain.num_vertices();
  job_json["terrain"]["mesh_num_faces"] = terrain.num_faces();
}

void WriteBlenderInputs(const fs::path& work, const JobGeometry& g) {
  const int n = static_cast<int>(g.frames.size());
  const Eigen::Index nv = g.frames[0].rows();
  std::vector<float> verts(static_cast<size_t>(n) * nv * 3);
  for (int f = 0; f < n; ++f) {
    Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>>(verts.data() + static_cast<size_t>(f) * nv * 3, nv, 3) =
        g.frames[f].cast<float>();
  }
  WriteRaw(work / "vertices.f32", verts.data(), verts.size() * sizeof(float));
  WriteRaw(work / "faces.i32", g.faces.data(), static_cast<size_t>(g.faces.size()) * sizeof(int32_t));
  MatX3f rest = g.rest.cast<float>(), part = g.part.cast<float>();
  WriteRaw(work / "rest.f32", rest.data(), static_cast<size_t>(rest.size()) * sizeof(float));
  WriteRaw(work / "part.f32", part.data(), static_cast<size_t>(part.size()) * sizeof(float));
  if (g.appearance.kind == "textured_mesh") {
    const Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor> uv = g.appearance.uv.cast<float>();
    WriteRaw(work / "uv.f32", uv.data(), static_cast<size_t>(uv.size()) * sizeof(float));
    if (!g.appearance.embedded_image.empty())
      WriteFileAtomic(work / EmbeddedTextureFile(g.appearance), g.appearance.embedded_image);
  } else if (g.appearance.kind == "vertex_colors") {
    const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> c = g.appearance.colors.cast<float>();
    WriteRaw(work / "colors.f32", c.data(), static_cast<size_t>(c.size()) * sizeof(float));
  }
}

// Converts Blender's multilayer EXR of frame f into mask/ and depth/, and moves the RGB PNG.
void ConvertFrame(const fs::path& blender_out, const fs::path& seq_dir, int f) {
  fs::path exr = blender_out / "exr" / FrameFileName(f, ".exr");
  fs::path png = blender_out / "rgb" / FrameFileName(f, ".png");
  RequireFile(exr, "Blender EXR output");
  RequireFile(png, "Blender RGB output");
  cv::Mat index = ReadExrChannel(exr, "IndexOB.V");
  cv::Mat depth = ReadExrChannel(exr, "Depth.V");
  cv::Mat mask = index > 0.5f;  // CV_8U, 255 where the animal (pass_index 1) is
  cv::Mat clean = depth.clone();
  clean.setTo(0.0f, depth >= static_cast<float>(kSkyDepth));  // nothing hit: 0
  clean.setTo(0.0f, depth != depth);                            // NaN guard
  WritePng(seq_dir / "mask" / FrameFileName(f, ".png"), mask);
  WriteExrDepth(seq_dir / "depth" / FrameFileName(f, ".exr"), clean);
  fs::create_directories(seq_dir / "rgb");
  fs::rename(png, seq_dir / "rgb" / FrameFileName(f, ".png"));
}

Json TransformsJson(const CameraSequence& cameras) {
  const Intrinsics& K = cameras.frames.at(0).intrinsics;
  Json frames = Json::array();
  for (size_t f = 0; f < cameras.frames.size(); ++f) {
    Mat4d m = WorldFromOpenGlCameraFromOpenCv(cameras.frames[f].world_from_camera);
    Json rows = Json::array();
    for (int r = 0; r < 4; ++r) rows.push_back(Json::array({m(r, 0), m(r, 1), m(r, 2), m(r, 3)}));
    frames.push_back(Json{{"file_path", "rgb/" + FrameFileName(static_cast<int>(f), ".png")},
                          {"mask_path", "mask/" + FrameFileName(static_cast<int>(f), ".png")},
                          {"depth_file_path", "depth/" + FrameFileName(static_cast<int>(f), ".exr")},
                          {"transform_matrix", rows}});
  }
  // nerfstudio: OpenGL camera axes; its cx, cy are in continuous pixel coordinates (+0.5).
  return Json{{"camera_model", "OPENCV"}, {"fl_x", K.fx},          {"fl_y", K.fy},
              {"cx", K.cx + 0.5},         {"cy", K.cy + 0.5},      {"w", K.width},
              {"h", K.height},            {"k1", 0.0},             {"k2", 0.0},
              {"p1", 0.0},                {"p2", 0.0},             {"frames", frames}};
}

// meta.json "texture": the procedural coat, or the external appearance variant.
Json TextureMetaJson(const PlanJob& job, const TextureVariant& tex, const JobAppearance& a) {
  if (a.kind.empty()) return Json{{"variant", job.params.texture_variant}, {"name", tex.name}, {"params", tex.ToJson()}};
  Json j{{"source", "appearance"}, {"kind", a.kind}, {"name", a.variant}};
  if (a.kind == "textured_mesh")
    j["transfer"] = Json{{"median_distance_m", a.median_distance_m}, {"max_distance_m", a.max_distance_m}};
  return j;
}

}  // namespace

JobTiming RenderJob(const Plan& plan, const PlanJob& job, const fs::path& out, const RenderOptions& options) {
  auto t0 = Clock::now();
  JobTiming timing;
  timing.name = job.name;
  timing.frames = job.num_frames;
  const SourceInfo& source = *plan.FindSource(job.source);
  const fs::path final_dir = out / job.name;
  const fs::path partial = out / (job.name + ".partial");
  const fs::path work = out / ".work" / job.name;
  fs::remove_all(partial);
  fs::remove_all(work);
  fs::create_directories(partial / "mesh");
  fs::create_directories(work);

  // Geometry: placed world meshes (ground truth) and cameras.
  if (Sha256File(fs::path(plan.source_dir) / source.file) != source.sha256)
    throw FormatError((fs::path(plan.source_dir) / source.file).string(), "SHA-256 differs from the plan's",
                      "the source changed since planning: rerun paw4d-gen plan");
  JobGeometry g = ComputeJobGeometry(plan, job);
  tbb::parallel_for(0, job.num_frames, [&](int f) {
    Mesh mesh;
    mesh.vertices = g.frames[f];
    mesh.faces = g.faces;
    WritePly(partial / "mesh" / FrameFileName(f, ".ply"), mesh);
  });
  WriteCameras(partial / "cameras.json", g.path.cameras);
  if (options.transforms_json) WriteJson(partial / "transforms.json", TransformsJson(g.path.cameras));
  if (!source.joints_file.empty()) {
    fs::path jp = fs::path(plan.source_dir) / source.joints_file;
    NpyArray joints = ReadNpy(jp);
    if (joints.ndim() != 3 || joints.shape[2] != 3 || joints.shape[0] < job.num_frames)
      throw FormatError(jp.string(), "joints must have shape (T, J, 3) with T >= the number of frames",
                        "regenerate the joints file");
    std::vector<double> v = joints.ToDoubles();
    const int64_t nj = joints.shape[1];
    std::vector<double> placed(static_cast<size_t>(job.num_frames) * nj * 3);
    for (int64_t i = 0; i < job.num_frames * nj; ++i) {
      Vec3d x = source.placement.Apply(Vec3d(v[3 * i], v[3 * i + 1], v[3 * i + 2]));
      for (int c = 0; c < 3; ++c) placed[3 * i + c] = x[c];
    }
    WriteNpy(partial / "joints.npy", NpyArray::FromDoubles(placed, {job.num_frames, nj, 3}, DType::kFloat32));
  }

  // Blender inputs and one fresh Blender process.
  int threads = options.threads;
  if (threads == 0 && options.workers > 1)
    threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()) / options.workers);
  Json job_json = BlenderJobJson(plan, job, g, threads, options.device);
  if (!plan.terrain_file.empty()) WriteUserTerrain(plan, g, work, job_json);
  WriteJson(work / "job.json", job_json);
  WriteBlenderInputs(work, g);
  auto t1 = Clock::now();
  timing.prepare_s = Seconds(t0, t1);
  const std::string blender = ResolveBlender(options.blender);
  const fs::path script = ResolveBlenderScripts(options.scripts_dir) / "render_job.py";
  RequireFile(script, "Blender script (set PAW4D_BLENDER_SCRIPTS or --blender-scripts)");
  const fs::path log = work / "blender.log";
  const double launch_epoch_s =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  int rc = RunProcess({blender, "-b", "--factory-startup", "-noaudio", "--python-exit-code", "2", "-P",
                       fs::absolute(script).string(), "--", fs::absolute(work / "job.json").string()},
                      log);
  auto t2 = Clock::now();
  timing.blender_s = Seconds(t1, t2);
  if (rc != 0)
    throw IoError(log.string(), fmt::format("Blender ('{}') exited with code {} for job {}; log tail:\n{}", blender, rc,
                                            job.name, Tail(log)),
                  rc == 127 ? "Blender not found: install it or set PAW4D_BLENDER / --blender"
                            : "see the log; rerun with --keep-work to keep the Blender inputs");
  Json info = ReadJson(work / "blender_info.json");
  const std::string info_file = (work / "blender_info.json").string();
  timing.blender_render_s = JsonGet<double>(info, "render_s", info_file);
  timing.scene_build_s = info.value("setup_s", 0.0);
  timing.frame_render_s = info.value("frame_render_s", std::vector<double>{});
  timing.frame_update_s = info.value("frame_update_s", 0.0);
  timing.persistent_data = info.value("persistent_data", true);
  timing.blender_startup_cpu_s = info.value("startup_cpu_s", 0.0);
  timing.scene_build_cpu_s = info.value("setup_cpu_s", 0.0);
  timing.frame_render_cpu_s = info.value("frame_render_cpu_s", std::vector<double>{});
  for (double c : timing.frame_render_cpu_s) timing.blender_render_cpu_s += c;
  if (info.contains("script_start_epoch_s"))
    timing.blender_startup_s = std::max(0.0, JsonGet<double>(info, "script_start_epoch_s", info_file) - launch_epoch_s);
  timing.blender_other_s =
      std::max(0.0, timing.blender_s - timing.blender_startup_s - timing.scene_build_s - timing.blender_render_s);

  // Pixels -> dataset files.
  fs::create_directories(partial / "mask");
  fs::create_directories(partial / "depth");
  fs::create_directories(partial / "rgb");
  tbb::parallel_for(0, job.num_frames, [&](int f) { ConvertFrame(work / "out", partial, f); });

  // meta.json last, then the rename makes the job finished.
  const SpeciesEntry& species = *plan.species_table.Find(job.species);
  const TextureVariant& tex = species.textures.at(job.params.texture_variant);
  const Intrinsics& K = g.path.cameras.frames[0].intrinsics;
  const Json files = formats::SequenceFileHashes(partial);
  formats::SequenceMeta meta;
  meta.sequence = JobSequence(job);
  meta.width = job.params.width;
  meta.height = job.params.height;
  meta.records = Json{
      {"source",
       {{"name", source.name},
        {"object_id", source.object_id},
        {"action", source.action},
        {"file", source.file},
        {"sha256", source.sha256},
        {"num_vertices", source.num_vertices},
        {"num_faces", source.num_faces},
        {"placement", source.placement.ToJson()},
        {"joints", !source.joints_file.empty()}}},
      {"texture", TextureMetaJson(job, tex, g.appearance)},
      {"scene",
       {{"hdri", job.params.hdri},
        {"hdri_rotation_rad", job.params.hdri_rotation_rad},
        {"hdri_strength", job.params.hdri_strength},
        {"sun", {{"direction", info.value("sun_direction", Json::array())},
                 {"energy", info.value("sun_energy", 0.0)},
                 {"color", info.value("sun_color", Json::array())}}},
        {"terrain_seed", job.params.terrain_seed},
        {"terrain_file", plan.terrain.value("name", std::string())},
        {"terrain_relief_m", job.params.terrain_relief_m}}},
      {"camera",
       {{"mode", CameraModeName(job.camera_mode)},
        {"fov_x_rad", job.params.fov_x_rad},
        {"focal_px", K.fx},
        {"azimuth_rad", job.params.azimuth_rad},
        {"elevation_rad", job.params.elevation_rad},
        {"start_distance_m", g.path.start_distance},
        {"distance_m", g.path.distance},
        {"distance_enlargements", g.path.enlargements},
        {"orbit_angle_rad", job.params.orbit_angle_rad},
        {"jitter_rotation_sigma_rad", job.params.jitter_rotation_sigma_rad},
        {"jitter_translation_sigma", job.params.jitter_translation_sigma},
        {"smoothing_s", job.params.smoothing_s}}},
      {"seeds", {{"job", job.seed}, {"render", job.params.render_seed}, {"terrain", job.params.terrain_seed}}},
      {"render",
       {{"engine", "CYCLES"},
        {"device", RenderDeviceName(options.device)},
        {"samples", job.params.samples},
        {"adaptive_sampling", true},
        {"adaptive_threshold", kAdaptiveThreshold},
        {"max_bounces", kMaxBounces},
        {"denoising", false},
        {"view_transform", kViewTransform},
        {"seed", job.params.render_seed}}},
      {"blender_version", info.value("blender_version", std::string("unknown"))},
      {"files", files}};
  formats::WriteSequenceMeta(partial, meta);
  if (fs::exists(final_dir)) fs::remove_all(final_dir);  // a folder without meta.json: unfinished
  fs::rename(partial, final_dir);
  if (!options.keep_work) fs::remove_all(work);
  timing.convert_s = Seconds(t2, Clock::now());
  timing.total_s = Seconds(t0, Clock::now());
  return timing;
}

std::vector<std::string> UnfinishedJobs(const Plan& plan, const fs::path& out) {
  std::vector<std::string> names;
  for (const auto& job : plan.jobs)
    if (!IsJobFinished(out, job.name)) names.push_back(job.name);
  return names;
}

std::string CanonicalPlanBytes(const fs::path& plan_path) {
  Json plan = ReadJson(plan_path);
  for (const auto& key : kPlanMachineKeys) plan.erase(key);  // machine paths: provenance.json
  return plan.dump(2) + "\n";
}

bool WriteDatasetManifest(const Plan& plan, const fs::path& plan_path, const fs::path& out) {
  if (!UnfinishedJobs(plan, out).empty()) return false;
  // The dataset's identity (manifest.json and every file it hashes) holds no machine path: the
  // plan copy drops "source_dir", meta.json names sources relative to it. Where the dataset was
  // built is recorded in provenance.json, which nothing hashes.
  const std::string plan_bytes = CanonicalPlanBytes(plan_path);
  WriteFileAtomic(out / "plan.json", plan_bytes);
  WriteJson(out / kProvenanceFile,
            Json{{"note", "machine-specific record of where this dataset was built; not part of its identity"},
                 {"source_dir", plan.source_dir},
                 {"hdri_dir", plan.hdri_dir},
                 {"appearance_dir", plan.appearance_dir},
                 {"terrain_file", plan.terrain_file},
                 {"plan", fs::absolute(plan_path).lexically_normal().string()},
                 {"dataset", fs::absolute(out).lexically_normal().string()}});
  std::vector<formats::DatasetSequence> sequences;
  Json files = Json::object();
  files["plan.json"] = Sha256Bytes(plan_bytes);
  std::string blender_version;
  for (const auto& job : plan.jobs) {
    const formats::SequenceMeta meta = formats::ReadSequenceMeta(out / job.name);
    blender_version = meta.records.value("blender_version", std::string());
    sequences.push_back(JobSequence(job));
    files[job.name + "/" + formats::layout::kMetaFile] = meta.sha256;
  }
  Json options{{"plan_sha256", Sha256Bytes(plan_bytes)},
               {"plan_options", plan.manifest.value("options", Json::object())},
               {"blender_version", blender_version}};
  formats::WriteDatasetManifest(out, "paw4d-gen", options, sequences, files);
  return true;
}

RenderSummary RenderDataset(const RenderOptions& options) {
  options.Check();
  auto t0 = Clock::now();
  Plan plan = ReadPlan(options.plan);
  if (!options.source_dir.empty()) plan.source_dir = fs::absolute(options.source_dir).lexically_normal().string();
  if (plan.source_dir.empty())
    throw UsageError(options.plan.string(), "the plan names no source folder (e.g. a dataset's copy of its plan)",
                     "pass --source DIR (the folder paw4d-gen plan scanned)");
  RequireDirectory(plan.source_dir, "source folder named by the plan (--source overrides it)");
  auto require_machine_path = [&](bool used, const std::string& path, const char* what) {
    if (used && path.empty())
      throw UsageError(options.plan.string(), std::string("the plan uses ") + what + " but names no path for it",
                       "render from the plan paw4d-gen plan wrote (a dataset's plan copy holds no machine paths)");
  };
  require_machine_path(!plan.appearance.empty(), plan.appearance_dir, "external appearance (--appearance-dir)");
  require_machine_path(!plan.hdri_files.empty(), plan.hdri_dir, "user HDRIs (--hdri-dir)");
  require_machine_path(!plan.terrain.empty(), plan.terrain_file, "a terrain file (--terrain)");
  fs::create_directories(options.out);
  RenderSummary summary;
  summary.jobs_total = static_cast<int>(plan.jobs.size());
  std::vector<const PlanJob*> todo;
  size_t frames_todo = 0;
  for (size_t i = 0; i < plan.jobs.size(); ++i) {
    if (static_cast<int>(i % options.shard_count) != options.shard_index) continue;
    ++summary.jobs_selected;
    if (IsJobFinished(options.out, plan.jobs[i].name)) {
      ++summary.skipped;
      // A run killed after the job's rename but before its work folder was removed leaves it
      // behind: the finished job does not need it (and a dataset must not depend on when a
      // previous run was interrupted).
      if (!options.keep_work) fs::remove_all(options.out / ".work" / plan.jobs[i].name);
      continue;
    }
    if (options.max_jobs > 0 && static_cast<int>(todo.size()) >= options.max_jobs) continue;
    todo.push_back(&plan.jobs[i]);
    frames_todo += plan.jobs[i].num_frames;
  }
  if (options.finalize_only) todo.clear();
  LogInfo("render: {} jobs in the plan, {} in shard {}/{}, {} already finished, {} to render ({} frames)",
          summary.jobs_total, summary.jobs_selected, options.shard_index, options.shard_count, summary.skipped,
          todo.size(), frames_todo);
  if (!todo.empty()) {
    const std::string blender = ResolveBlender(options.blender);
    if (!BlenderAvailable(blender))
      throw IoError(blender, "Blender cannot be run",
                    "install Blender >= 3.4 (apt install blender) or set PAW4D_BLENDER / --blender to its executable");
  }
  Progress progress("render", frames_todo, "frame");
  std::mutex mutex;
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (;;) {
      size_t i = next++;
      if (i >= todo.size()) return;
      const PlanJob& job = *todo[i];
      try {
        JobTiming t = RenderJob(plan, job, options.out, options);
        std::lock_guard lock(mutex);
        summary.timings.push_back(t);
        ++summary.rendered;
        LogDebug("render: {} done in {:.1f} s ({:.1f} s in Blender's render calls)", job.name, t.total_s,
                 t.blender_render_s);
      } catch (const Error& e) {
        std::lock_guard lock(mutex);
        summary.failures.push_back(job.name + ": " + e.OneLine());
        LogError("render: job {} failed: {}", job.name, e.OneLine());
      } catch (const std::exception& e) {
        std::lock_guard lock(mutex);
        summary.failures.push_back(job.name + ": " + e.what());
        LogError("render: job {} failed: {}", job.name, e.what());
      }
      progress.Advance(job.num_frames);
    }
  };
  std::vector<std::thread> threads;
  int n_workers = std::min<int>(options.workers, static_cast<int>(std::max<size_t>(todo.size(), 1)));
  for (int w = 0; w < n_workers; ++w) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  progress.Finish();
  std::error_code ec;
  if (fs::is_empty(options.out / ".work", ec)) fs::remove(options.out / ".work", ec);

  summary.manifest_written = WriteDatasetManifest(plan, options.plan, options.out);
  summary.seconds = Seconds(t0, Clock::now());
  if (!options.timing_json.empty()) {
    Json t = Json::array();
    std::sort(summary.timings.begin(), summary.timings.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
    JobTiming sum;
    for (const auto& x : summary.timings) {
      t.push_back(x.ToJson());
      sum.frames += x.frames;
      sum.total_s += x.total_s;
      sum.prepare_s += x.prepare_s;
      sum.blender_s += x.blender_s;
      sum.blender_startup_s += x.blender_startup_s;
      sum.scene_build_s += x.scene_build_s;
      sum.blender_render_s += x.blender_render_s;
      sum.frame_update_s += x.frame_update_s;
      sum.blender_other_s += x.blender_other_s;
      sum.persistent_data = sum.persistent_data && x.persistent_data;
      sum.blender_startup_cpu_s += x.blender_startup_cpu_s;
      sum.scene_build_cpu_s += x.scene_build_cpu_s;
      sum.blender_render_cpu_s += x.blender_render_cpu_s;
      sum.convert_s += x.convert_s;
    }
    sum.name = "all rendered jobs";
    WriteJson(options.timing_json, Json{{"workers", options.workers},
                                        {"device", RenderDeviceName(options.device)},
                                        {"seconds", summary.seconds},
                                        {"totals", sum.ToJson()},
                                        {"jobs", t}});
  }
  if (summary.manifest_written)
    LogInfo("render: dataset complete: {} sequences, manifest {}", summary.jobs_total, (options.out / "manifest.json").string());
  else
    LogInfo("render: {} of {} jobs finished; the manifest is written when all are (rerun, or --finalize)",
            static_cast<int>(std::count_if(plan.jobs.begin(), plan.jobs.end(),
                                           [&](const PlanJob& j) { return IsJobFinished(options.out, j.name); })),
            summary.jobs_total);
  if (options.finalize_only && !summary.manifest_written) {
    const std::vector<std::string> unfinished = UnfinishedJobs(plan, options.out);
    std::string list;
    for (size_t i = 0; i < unfinished.size() && i < 50; ++i) list += "\n  " + unfinished[i];
    if (unfinished.size() > 50) list += fmt::format("\n  ... {} more", unfinished.size() - 50);
    throw ValueError(options.out.string(),
                     fmt::format("cannot finalize: {} of {} jobs are unfinished:{}", unfinished.size(),
                                 summary.jobs_total, list),
                     "render them (rerun paw4d-gen render without --finalize, or the missing shards), then finalize");
  }
  if (!summary.failures.empty()) {
    std::string list;
    for (const auto& f : summary.failures) list += "\n  " + f;
    throw IoError(options.out.string(), fmt::format("{} job(s) failed:{}", summary.failures.size(), list),
                  "fix the cause and rerun the same command: finished jobs are skipped");
  }
  return summary;
}

}  // namespace paw4d::gen
