#pragma once
// Area-weighted uniform sampling of triangle surfaces (the Chamfer / F-score samples of
// docs/metrics.md, the ICP samples, the reconstruction's surface terms).
//
// Portable: the engine is std::mt19937_64 (fully specified by the standard) and its outputs
// become uniform doubles by written-out arithmetic, not by std::uniform_real_distribution
// (whose output differs between standard libraries). Per sample: one uniform picks the face
// (area CDF), two more (r1 = sqrt(u1), r2 = u2) the barycentric point
// (1 − r1) a + r1 (1 − r2) b + r1 r2 c.
#include <cstdint>

#include "core/types.h"

namespace paw4d::geometry {

// `count` area-weighted uniform samples on the triangles of (vertices, faces), same frame and
// units as `vertices`. Deterministic for a given seed. Throws ValueError if the total area is
// zero or not finite, or count ≤ 0.
MatX3d SampleSurface(const MatX3d& vertices, const MatX3i& faces, int count, uint64_t seed);

}  // namespace paw4d::geometry
