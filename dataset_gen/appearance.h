#pragma once
// External appearance of the animals (docs/generator.md "External appearance"): per identity
// (DeformingThings4D object ID) one or more variants, each either
//   - a textured rest-pose mesh with UVs (mesh.glb | mesh.gltf | mesh.obj, read with
//     core ReadMesh / assimp) plus its image (texture.png | texture.jpg next to it, else the
//     base-colour image a glTF/GLB embeds or names, e.g. Blender's GLB export), transferred onto the
//     .anime vertices: every .anime vertex of frame 0 takes the UV of its nearest point on the
//     textured surface (barycentric interpolation of the triangle's vertex UVs); or
//   - per-vertex colours colors.npy, (V, 3) float linear RGB in [0, 1], V = the .anime's vertices.
// Layout: APPEARANCE/<objectID>/<variant>/{mesh.*, texture.*} or APPEARANCE/<objectID>/<variant>/colors.npy.
#include <map>
#include <string>
#include <vector>

#include "core/fs.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/types.h"
#include "geometry/closest_point.h"

namespace paw4d::gen {

struct AppearanceVariant {
  std::string object_id;  // "foxXAT"
  std::string name;       // the variant folder name
  std::string kind;       // "textured_mesh" | "vertex_colors"
  // Relative to the appearance folder ("" if unused). A textured_mesh with texture_file "" uses
  // the base-colour image embedded in mesh_file (a GLB's binary chunk).
  std::string mesh_file, texture_file, colors_file;
  std::string sha256;     // SHA-256 over the variant's files (names and bytes), identifies its content

  Json ToJson() const;
  static AppearanceVariant FromJson(const Json& json, const std::string& file);
};

// Scans APPEARANCE/<objectID>/<variant>/ folders (sorted by name). Throws FormatError naming the
// folder when a variant holds neither a complete textured mesh nor colors.npy, or both, and
// IoError when `dir` is missing. Checks that texture images are readable.
std::map<std::string, std::vector<AppearanceVariant>> ScanAppearance(const fs::path& dir);

// Nearest surface point transfer of texture coordinates (the textured and the target mesh in the
// same frame and units). For every target vertex: the exact closest point on `textured`'s
// triangles, its barycentric UV, and the distance to it.
struct UvTransfer {
  MatX2d uv;                  // #target × 2
  Eigen::VectorXd distance;   // #target, same units as the meshes
};
UvTransfer TransferUvs(const Mesh& textured, const MatX3d& target_vertices);

// Closest point of a triangle as barycentric weights (geometry/closest_point.h; tested here).
using geometry::ClosestPointBarycentric;

}  // namespace paw4d::gen
