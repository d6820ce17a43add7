#pragma once
// DeformingThings4D .anime files (docs/formats/anime.md). Little-endian, no padding:
//   int32 nf, nv, nt | float32 frame-0 vertices [nv×3] | int32 triangles [nt×3], 0-based |
//   float32 offsets of frames 1..nf-1 relative to frame 0 [(nf-1)×nv×3]
// Frame i = frame0 + offset[i-1] for i ≥ 1 (offsets are not cumulative).
// Size must be exactly 12 + 12·nv + 12·nt + 12·(nf-1)·nv bytes.
#include <cstdint>
#include <vector>

#include "core/fs.h"
#include "core/types.h"

namespace paw4d {

struct Anime {
  MatX3i faces;                // nt×3
  std::vector<MatX3d> frames;  // nf arrays of nv×3 absolute positions (file units)
};

// Random access to frames without reading the whole file.
class AnimeReader {
 public:
  // Reads and checks the header, the exact file size, frame 0 and the faces.
  // Throws IoError / FormatError / ValueError naming the file.
  explicit AnimeReader(const fs::path& path);

  int num_frames() const { return num_frames_; }
  int num_vertices() const { return num_vertices_; }
  int num_faces() const { return static_cast<int>(faces_.rows()); }
  const MatX3i& faces() const { return faces_; }
  // Absolute vertex positions of frame i in [0, num_frames). Throws ValueError when out of
  // range, FormatError when the frame holds non-finite values.
  MatX3d Frame(int i) const;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
  int num_frames_ = 0, num_vertices_ = 0;
  MatX3i faces_;
  MatX3d frame0_;
};

Anime ReadAnime(const fs::path& path);
// Writes atomically; frames[0] is stored as is, later frames as offsets from frame 0.
// Throws ValueError for empty input, mismatched vertex counts or out-of-range indices.
void WriteAnime(const fs::path& path, const Anime& anime);

}  // namespace paw4d
