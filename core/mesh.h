#pragma once
// Triangle meshes: read OBJ, PLY, OFF, glTF/GLB, FBX (through assimp, with no post-processing
// that merges or reorders vertices: vertex order matters for correspondences), write PLY
// (fast binary) and OBJ, and validate.
#include <string>

#include "core/fs.h"
#include "core/types.h"

namespace paw4d {

struct Mesh {
  MatX3d vertices;  // #V×3, metres, in the frame the file states (world or camera)
  MatX3i faces;     // #F×3, 0-based vertex indices, counter-clockwise seen from outside
  MatX3d normals;   // #V×3 unit per-vertex normals, or empty
  MatX3d colors;    // #V×3 linear RGB in [0, 1], or empty
  MatX2d uvs;       // #V×2 texture coordinates, or empty

  int num_vertices() const { return static_cast<int>(vertices.rows()); }
  int num_faces() const { return static_cast<int>(faces.rows()); }
};

// Reads a mesh by extension (.obj .ply .off .gltf .glb .fbx; case-insensitive). Polygons are
// fan-triangulated in order; all meshes of a multi-mesh file are concatenated in file order.
// OBJ faces written "f v/t/n" without any "vt" lines (3D-Fauna) are accepted.
// Throws IoError / FormatError naming the file; validates with CheckMesh.
Mesh ReadMesh(const fs::path& path);

// The base-colour (diffuse) texture that the materials of a glTF 2.0 / GLB / FBX file name,
// read through assimp: either the encoded image held in the file itself (a GLB's binary chunk, as
// Blender's glTF exporter writes it, or a data URI), or the image file it refers to.
struct BaseColorTexture {
  std::string embedded_bytes;  // the encoded image (PNG, JPEG) when embedded, else ""
  std::string extension;       // of the embedded image: ".png" | ".jpg" (from assimp's format hint)
  std::string uri;             // when not embedded: the image path as the file states it (relative to it)
  bool found() const { return !embedded_bytes.empty() || !uri.empty(); }
};
// Returns an empty BaseColorTexture when no material names a base-colour texture. Throws
// FormatError when the meshes' materials name different textures (one image per mesh file:
// bake them into one atlas) or when an embedded texture is stored uncompressed.
BaseColorTexture ReadBaseColorTexture(const fs::path& path);

// Binary little-endian PLY with float32 vertices (float64 with `double_precision`), optional
// normals, uchar colours, int32 faces. Written atomically.
void WritePly(const fs::path& path, const Mesh& mesh, bool double_precision = false);
// Wavefront OBJ with full-precision vertices ("v x y z [r g b]"), 1-based faces. Atomic.
void WriteObj(const fs::path& path, const Mesh& mesh);
// By extension: .ply or .obj.
void WriteMesh(const fs::path& path, const Mesh& mesh);

struct MeshReport {
  int num_vertices = 0, num_faces = 0;
  int non_finite_vertices = 0;  // vertices with a NaN or infinite coordinate
  int bad_indices = 0;          // faces with an index outside [0, #V)
  int degenerate_faces = 0;     // repeated index or zero area
  int boundary_edges = 0;       // edges used by exactly one face
  int non_manifold_edges = 0;   // edges used by more than two faces
  bool watertight() const { return boundary_edges == 0 && non_manifold_edges == 0 && bad_indices == 0; }
  std::string Summary() const;
};
MeshReport ValidateMesh(const Mesh& mesh);

// Throws FormatError / ValueError naming `file` for what makes a mesh unusable: no vertices or
// faces, non-finite vertices, out-of-range indices, attribute arrays of the wrong size.
// Degenerate faces and open boundaries are allowed (reported by ValidateMesh).
void CheckMesh(const Mesh& mesh, const std::string& file);

// Per-vertex area-weighted normals (unit length; zero for isolated vertices).
MatX3d ComputeVertexNormals(const MatX3d& vertices, const MatX3i& faces);

}  // namespace paw4d
