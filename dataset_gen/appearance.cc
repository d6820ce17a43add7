#include "dataset_gen/appearance.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <opencv2/imgcodecs.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "core/image.h"
#include "core/npy.h"

namespace paw4d::gen {
namespace {

constexpr const char* kMeshNames[] = {"mesh.glb", "mesh.gltf", "mesh.obj"};
constexpr const char* kTextureNames[] = {"texture.png", "texture.jpg"};

std::string FirstExisting(const fs::path& dir, const char* const* names, size_t count) {
  for (size_t i = 0; i < count; ++i)
    if (fs::exists(dir / names[i])) return names[i];
  return {};
}

// The texture of a variant without texture.png|jpg: the base-colour image its glTF/GLB names.
// Returns the image file relative to the appearance folder, or "" when the image is embedded in
// the mesh file (checked to decode); throws when the mesh names none or a missing file.
std::string TextureNamedByMesh(const fs::path& vdir, const std::string& mesh, const std::string& rel) {
  const fs::path mesh_path = vdir / mesh;
  const BaseColorTexture texture = mesh == "mesh.obj" ? BaseColorTexture{} : ReadBaseColorTexture(mesh_path);
  if (!texture.found())
    throw FormatError(vdir.string(), mesh + " without texture.png or texture.jpg, and its material embeds no base-colour texture",
                      "put the mesh's texture image next to it as texture.png");
  if (!texture.embedded_bytes.empty()) {
    const std::vector<uchar> bytes(texture.embedded_bytes.begin(), texture.embedded_bytes.end());
    if (cv::imdecode(bytes, cv::IMREAD_UNCHANGED).empty())
      throw FormatError(mesh_path.string(), "cannot decode its embedded base-colour texture", "embed a PNG or JPEG");
    return {};
  }
  const fs::path image = (vdir / texture.uri).lexically_normal();
  if (!fs::is_regular_file(image))
    throw FormatError(mesh_path.string(), "its material names the texture '" + texture.uri + "', which does not exist",
                      "put the image there, or next to the mesh as texture.png");
  if (image.parent_path() != vdir.lexically_normal())
    throw FormatError(mesh_path.string(), "its texture '" + texture.uri + "' lies outside the variant folder",
                      "copy the image next to the mesh as texture.png");
  return rel + image.filename().string();
}

// A uniform grid over triangles: each triangle is listed in every cell its bounding box touches.
class TriangleGrid {
 public:
  TriangleGrid(const MatX3d& vertices, const MatX3i& faces, const Vec3d& lo, const Vec3d& hi) : v_(vertices), f_(faces) {
    lo_ = lo;
    const Vec3d extent = (hi - lo).cwiseMax(1e-9);
    const double volume = extent.prod();
    cell_ = std::cbrt(volume / std::max<Eigen::Index>(faces.rows(), 1)) * 1.5;
    cell_ = std::max(cell_, extent.maxCoeff() / 128.0);
    for (int k = 0; k < 3; ++k) dims_[k] = std::max(1, static_cast<int>(std::ceil(extent[k] / cell_)));
    cells_.resize(static_cast<size_t>(dims_[0]) * dims_[1] * dims_[2]);
    for (int t = 0; t < faces.rows(); ++t) {
      Vec3d a = v_.row(f_(t, 0)), b = v_.row(f_(t, 1)), c = v_.row(f_(t, 2));
      std::array<int, 3> c0 = CellOf(a.cwiseMin(b).cwiseMin(c)), c1 = CellOf(a.cwiseMax(b).cwiseMax(c));
      for (int z = c0[2]; z <= c1[2]; ++z)
        for (int y = c0[1]; y <= c1[1]; ++y)
          for (int x = c0[0]; x <= c1[0]; ++x) cells_[Index(x, y, z)].push_back(t);
    }
  }

  // Nearest triangle to p: index, barycentrics, squared distance. `stamp` has one entry per
  // triangle (the query id that last tested it), `query` a fresh id.
  int Nearest(const Vec3d& p, std::vector<int>& stamp, int query, Vec3d* bary, double* d2) const {
    const std::array<int, 3> c = CellOf(p);
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    const int max_ring = std::max({dims_[0], dims_[1], dims_[2]});
    for (int r = 0; r <= max_ring; ++r) {
      for (int z = c[2] - r; z <= c[2] + r; ++z)
        for (int y = c[1] - r; y <= c[1] + r; ++y)
          for (int x = c[0] - r; x <= c[0] + r; ++x) {
            if (std::max({std::abs(x - c[0]), std::abs(y - c[1]), std::abs(z - c[2])}) != r) continue;  // shell only
            if (x < 0 || y < 0 || z < 0 || x >= dims_[0] || y >= dims_[1] || z >= dims_[2]) continue;
            for (int t : cells_[Index(x, y, z)]) {
              if (stamp[t] == query) continue;
              stamp[t] = query;
              const Vec3d a = v_.row(f_(t, 0)), b = v_.row(f_(t, 1)), cc = v_.row(f_(t, 2));
              const Vec3d w = ClosestPointBarycentric(p, a, b, cc);
              const double d = (w[0] * a + w[1] * b + w[2] * cc - p).squaredNorm();
              if (d < best_d2 || (d == best_d2 && t < best)) {
                best_d2 = d;
                best = t;
                *bary = w;
              }
            }
          }
      // Triangles not seen yet lie in cells at least r + 1 away: at distance >= r · cell.
      const double bound = r * cell_;
      if (best >= 0 && best_d2 <= bound * bound) break;
    }
    *d2 = best_d2;
    return best;
  }

 private:
  std::array<int, 3> CellOf(const Vec3d& p) const {
    std::array<int, 3> c;
    for (int k = 0; k < 3; ++k) c[k] = std::clamp(static_cast<int>(std::floor((p[k] - lo_[k]) / cell_)), 0, dims_[k] - 1);
    return c;
  }
  size_t Index(int x, int y, int z) const { return (static_cast<size_t>(z) * dims_[1] + y) * dims_[0] + x; }

  const MatX3d& v_;
  const MatX3i& f_;
  Vec3d lo_;
  double cell_ = 1;
  std::array<int, 3> dims_{1, 1, 1};
  std::vector<std::vector<int>> cells_;
};

}  // namespace

Json AppearanceVariant::ToJson() const {
  return Json{{"object_id", object_id}, {"name", name},           {"kind", kind},
              {"mesh_file", mesh_file}, {"texture_file", texture_file}, {"colors_file", colors_file},
              {"sha256", sha256}};
}

AppearanceVariant AppearanceVariant::FromJson(const Json& j, const std::string& f) {
  AppearanceVariant v;
  v.object_id = JsonGet<std::string>(j, "object_id", f);
  v.name = JsonGet<std::string>(j, "name", f);
  v.kind = JsonGet<std::string>(j, "kind", f);
  v.mesh_file = JsonGet<std::string>(j, "mesh_file", f);
  v.texture_file = JsonGet<std::string>(j, "texture_file", f);
  v.colors_file = JsonGet<std::string>(j, "colors_file", f);
  v.sha256 = JsonGet<std::string>(j, "sha256", f);
  if (v.kind != "textured_mesh" && v.kind != "vertex_colors")
    ThrowJsonKeyError(f, "kind", "must be \"textured_mesh\" or \"vertex_colors\"");
  return v;
}

std::map<std::string, std::vector<AppearanceVariant>> ScanAppearance(const fs::path& dir) {
  RequireDirectory(dir, "appearance folder (--appearance-dir)");
  std::map<std::string, std::vector<AppearanceVariant>> out;
  std::vector<fs::path> identities;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory() && e.path().filename().string()[0] != '.') identities.push_back(e.path());
  std::sort(identities.begin(), identities.end());
  for (const auto& id_dir : identities) {
    std::vector<fs::path> variants;
    for (const auto& e : fs::directory_iterator(id_dir))
      if (e.is_directory() && e.path().filename().string()[0] != '.') variants.push_back(e.path());
    std::sort(variants.begin(), variants.end());
    for (const auto& vdir : variants) {
      AppearanceVariant v;
      v.object_id = id_dir.filename().string();
      v.name = vdir.filename().string();
      const std::string rel = v.object_id + "/" + v.name + "/";
      const std::string mesh = FirstExisting(vdir, kMeshNames, std::size(kMeshNames));
      const std::string texture = FirstExisting(vdir, kTextureNames, std::size(kTextureNames));
      const bool colors = fs::exists(vdir / "colors.npy");
      if (!mesh.empty() && colors)
        throw FormatError(vdir.string(), "holds both a textured mesh and colors.npy", "keep one per variant folder");
      if (!mesh.empty()) {
        v.kind = "textured_mesh";
        v.mesh_file = rel + mesh;
        v.texture_file = texture.empty() ? TextureNamedByMesh(vdir, mesh, rel) : rel + texture;
        if (!v.texture_file.empty()) {
          const fs::path image = dir / v.texture_file;
          if (cv::imread(image.string(), cv::IMREAD_UNCHANGED).empty())
            throw FormatError(image.string(), "cannot decode the texture image", "use PNG or JPEG");
        }
      } else if (colors) {
        v.kind = "vertex_colors";
        v.colors_file = rel + "colors.npy";
      } else {
        throw FormatError(vdir.string(), "holds neither mesh.glb|mesh.gltf|mesh.obj + texture.png|jpg nor colors.npy",
                          "see docs/generator.md \"External appearance\"");
      }
      std::string digest;
      for (const std::string& f : {v.mesh_file, v.texture_file, v.colors_file})
        if (!f.empty()) digest += f + ":" + Sha256File(dir / f) + ";";
      v.sha256 = Sha256Bytes(digest);
      out[v.object_id].push_back(v);
    }
  }
  return out;
}

UvTransfer TransferUvs(const Mesh& textured, const MatX3d& target_vertices) {
  if (textured.uvs.rows() != textured.num_vertices() || textured.num_faces() == 0)
    throw ValueError("", "the textured mesh has no per-vertex UVs or no faces", "export the mesh with its UV map");
  Vec3d lo = textured.vertices.colwise().minCoeff().transpose(), hi = textured.vertices.colwise().maxCoeff().transpose();
  lo = lo.cwiseMin(target_vertices.colwise().minCoeff().transpose());
  hi = hi.cwiseMax(target_vertices.colwise().maxCoeff().transpose());
  const TriangleGrid grid(textured.vertices, textured.faces, lo, hi);
  UvTransfer out;
  const Eigen::Index n = target_vertices.rows();
  out.uv.resize(n, 2);
  out.distance.resize(n);
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, n, 256), [&](const tbb::blocked_range<Eigen::Index>& range) {
    std::vector<int> stamp(textured.num_faces(), -1);
    for (Eigen::Index i = range.begin(); i < range.end(); ++i) {
      Vec3d w;
      double d2 = 0;
      const int t = grid.Nearest(target_vertices.row(i).transpose(), stamp, static_cast<int>(i), &w, &d2);
      const auto& f = textured.faces.row(t);
      out.uv.row(i) = w[0] * textured.uvs.row(f[0]) + w[1] * textured.uvs.row(f[1]) + w[2] * textured.uvs.row(f[2]);
      out.distance[i] = std::sqrt(d2);
    }
  });
  return out;
}

}  // namespace paw4d::gen
