#pragma once
// paw4d-gen render: turns the jobs of a plan into PAW4D sequences (docs/formats/dataset.md).
//
// Per job, C++ computes every piece of geometry: the placed world meshes (mesh/000000.ply, the
// ground truth), the camera path and cameras.json; then ONE fresh Blender process renders the
// pixels (blender_scripts/render_job.py: RGB PNG plus a multilayer EXR with Depth and IndexOB),
// and C++ converts the EXR into mask/000000.png and depth/000000.exr. Work happens in
// DATASET/<seq>.partial/ (scratch for Blender in DATASET/.work/<seq>/); meta.json is written
// last and the folder is renamed to DATASET/<seq>/, so a job is finished iff <seq>/meta.json
// exists and an interrupted job leaves nothing that looks finished. When every job of the plan
// is finished, DATASET/manifest.json (and a copy of the plan) is written.
#include <string>
#include <utility>
#include <vector>

#include "core/camera.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/version.h"
#include "dataset_gen/camera_path.h"
#include "dataset_gen/plan.h"

namespace paw4d::gen {

// DATASET/provenance.json: where the dataset was built (absolute source, plan and dataset paths).
// Machine-specific, so neither manifest.json nor any meta.json hashes it.
inline constexpr const char* kProvenanceFile = "provenance.json";

// The Cycles device (--device): the CPU, or a GPU through CUDA | OPTIX | HIP (own Blender builds;
// Debian's is CPU-only). Named "CPU" | "CUDA" | "OPTIX" | "HIP" (Blender's names, in the job JSON and meta.json).
enum class RenderDevice { kCpu, kCuda, kOptix, kHip };
const char* RenderDeviceName(RenderDevice device);
RenderDevice ParseRenderDevice(const std::string& name);  // UsageError naming --device

struct RenderOptions {
  fs::path plan;                 // plan.json
  fs::path out;                  // DATASET
  fs::path source_dir;           // replaces the plan's source_dir (moved sources, a dataset's plan copy)
  int shard_index = 0, shard_count = 1;  // --jobs I/N: jobs i with i % N == I (plan order)
  int workers = 1;               // parallel Blender processes
  int threads = 0;               // Cycles threads per Blender process (0: cores / workers)
  RenderDevice device = RenderDevice::kCpu;  // Cycles device
  std::string blender;           // executable; empty: $PAW4D_BLENDER, the build's PAW4D_BLENDER, "blender"
  fs::path scripts_dir;          // empty: $PAW4D_BLENDER_SCRIPTS, the source tree's blender_scripts/
  int max_jobs = 0;              // stop after this many rendered jobs (0: no limit)
  bool finalize_only = false;    // render nothing; write the manifest, or throw listing unfinished jobs
  bool keep_work = false;        // keep DATASET/.work/<seq>/ (Blender inputs, log) for debugging
  bool transforms_json = false;  // also write a nerfstudio-style transforms.json per sequence
  fs::path timing_json;          // optional: per-job timings (not part of the dataset)
  void Check() const;            // throws UsageError
};

struct JobTiming {
  std::string name;
  int frames = 0;
  double total_s = 0;           // whole job, wall clock
  double prepare_s = 0;         // C++ before Blender: meshes, cameras, Blender inputs ("our geometry")
  double blender_s = 0;         // the Blender process, wall clock (= the four parts below)
  double blender_startup_s = 0; // process start until render_job.py runs (Blender's own start-up)
  double scene_build_s = 0;     // render_job.py: animal mesh, world, terrain, camera, compositor
  double blender_render_s = 0;  // inside Blender's render calls (Cycles + File Output writes)
  std::vector<double> frame_render_s;  // per frame, the same
  double frame_update_s = 0;    // render_job.py: per-frame frame_set, vertex and camera updates (all frames)
  double blender_other_s = 0;   // rest of the process: the above updates, writing blender_info, exit
  bool persistent_data = true;  // Blender kept Cycles' scene across frames (render.use_persistent_data)
  // CPU seconds (all threads) of the Blender process: robust to other processes' load, where
  // the wall times above are not. Start-up, scene build, and each render() call.
  double blender_startup_cpu_s = 0, scene_build_cpu_s = 0, blender_render_cpu_s = 0;
  std::vector<double> frame_render_cpu_s;
  double convert_s = 0;         // C++ after Blender: EXR -> mask/depth, hashes, meta ("writing")
  // Fraction of the job outside Cycles' render calls.
  double OutsideRenderFraction() const { return total_s > 0 ? 1.0 - blender_render_s / total_s : 0.0; }
  Json ToJson() const;
};

struct RenderSummary {
  int jobs_total = 0, jobs_selected = 0, skipped = 0, rendered = 0;
  std::vector<std::string> failures;  // "job: error"
  std::vector<JobTiming> timings;
  bool manifest_written = false;
  double seconds = 0;
};

// "I/N" -> (I, N); throws UsageError unless 0 <= I < N.
std::pair<int, int> ParseShard(const std::string& text);
// The Blender executable and scripts folder after applying the overrides (see RenderOptions).
std::string ResolveBlender(const std::string& override_path);
fs::path ResolveBlenderScripts(const fs::path& override_dir);
// True when `blender` can be run (`blender --version` exits 0).
bool BlenderAvailable(const std::string& blender);

// External appearance of a job's animal on the .anime vertices (kind "" = procedural coat).
struct JobAppearance {
  std::string kind;        // "" | "textured_mesh" | "vertex_colors"
  std::string variant;     // the variant's name
  MatX2d uv;               // per .anime vertex (textured_mesh): transferred texture coordinates
  MatX3d colors;           // per .anime vertex (vertex_colors): linear RGB in [0, 1]
  fs::path image;          // absolute path of the texture image (textured_mesh), "" when embedded
  std::string embedded_image, embedded_extension;  // the mesh file's embedded image (bytes, ".png")
  double median_distance_m = 0, max_distance_m = 0;  // .anime vertex -> textured surface, frame 0
};

// Everything C++ computes for a job before Blender runs.
struct JobGeometry {
  std::vector<MatX3d> frames;  // world vertices per frame (metres), rounded to float32
  MatX3i faces;
  std::vector<FrameBox> boxes;
  CameraPath path;
  MatX3d rest;  // per vertex: frame-0 position minus its bounding-box minimum, / body height
  MatX3d part;  // per vertex: (extremity in [0,1], frame-0 normal z, height fraction in [0,1])
  double body_height = 0;
  JobAppearance appearance;
};
JobGeometry ComputeJobGeometry(const Plan& plan, const PlanJob& job);
// The job's external appearance on frame 0 of its world meshes: UVs by nearest-surface-point
// transfer from the variant's textured mesh (placed like the .anime), or the variant's colours.
// Throws FormatError when the variant's files changed since planning, when colors.npy is not
// (V, 3) in [0, 1], or when the textured mesh does not lie on the animal (median distance above
// 5 % of the body height: wrong units, axes or identity).
JobAppearance ComputeJobAppearance(const Plan& plan, const PlanJob& job, const SourceInfo& source,
                                   const MatX3d& world_frame0, double body_height);
CameraPathParams CameraParamsForJob(const PlanJob& job);

// A user terrain (plan --terrain) in the world frame (Z up, metres): ReadMesh, and glTF/GLB files
// (+Y up by the glTF specification) rotated to Z up.
Mesh ReadTerrainMesh(const fs::path& file);
// Throws FormatError naming `file` unless the terrain is flat at z = 0 (±1 cm) and covers the
// ground under the animal's path, [path_lo, path_hi] in world x, y enlarged by 10 % + 5 cm: every
// terrain vertex in that region, and the surface on a 33 × 33 grid of points over it (every
// point under some triangle, every triangle over it at z ≈ 0).
void CheckTerrainUnderPath(const Mesh& terrain, const Vec2d& path_lo, const Vec2d& path_hi, const std::string& file);

bool IsJobFinished(const fs::path& out, const std::string& job_name);
// Renders one job into out/<job.name>/ (see the file comment). Throws on failure, leaving only
// out/<job.name>.partial/ behind (removed by the next attempt).
JobTiming RenderJob(const Plan& plan, const PlanJob& job, const fs::path& out, const RenderOptions& options);
// Jobs of `plan` without out/<job>/meta.json, in plan order.
std::vector<std::string> UnfinishedJobs(const Plan& plan, const fs::path& out);
// The plan file as the dataset stores it: its JSON without "source_dir" (a machine path), so
// the same plan made on another machine or folder gives the same bytes.
std::string CanonicalPlanBytes(const fs::path& plan_path);
// Writes out/manifest.json, out/plan.json (CanonicalPlanBytes) and out/provenance.json when
// every job of `plan` is finished; returns false (and writes nothing) otherwise.
bool WriteDatasetManifest(const Plan& plan, const fs::path& plan_path, const fs::path& out);
// Renders the selected, unfinished jobs with `workers` parallel Blender processes, with progress
// and ETA, then writes the manifest if the dataset is complete. Throws an Error naming the failed
// jobs after finishing the others.
RenderSummary RenderDataset(const RenderOptions& options);

// Runs argv (argv[0] looked up on PATH) with stdout and stderr to `log_path`; returns the exit
// code (128 + signal when killed). The child is killed when the calling thread's process dies.
int RunProcess(const std::vector<std::string>& argv, const fs::path& log_path);

}  // namespace paw4d::gen
