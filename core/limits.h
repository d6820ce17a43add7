#pragma once
// Resource ceilings of the readers (docs/reliability.md, each format page names its own):
// a file that declares more than a ceiling is refused with one clear error before anything of
// that size is allocated. Each ceiling can be raised (or lowered) for a genuine large input with
// its environment variable, which every command reads:
//
//   ceiling                        default           environment variable
//   triangles (or vertices) / mesh 50 000 000        PAW4D_MAX_MESH_TRIANGLES
//   pixels / image, mask, EXR      268 435 456 (2^28, 16384²)  PAW4D_MAX_IMAGE_PIXELS
//   frames / sequence              100 000           PAW4D_MAX_FRAMES
//   data bytes / .npy array        8 GiB             PAW4D_MAX_NPY_BYTES
//
// The variable's value is a positive integer; anything else is a UsageError naming it.
#include <cstdint>
#include <string>
#include <string_view>

namespace paw4d {

enum class Ceiling { kMeshTriangles, kImagePixels, kFrames, kNpyBytes };

// The ceiling in force (the environment variable when set, else the default).
std::uint64_t CeilingValue(Ceiling ceiling);
// Name of the environment variable of `ceiling` ("PAW4D_MAX_IMAGE_PIXELS").
const char* CeilingVariable(Ceiling ceiling);

// Throws ValueError naming `file` when `count` exceeds the ceiling, e.g.
//   x.png: image of 70000x70000 = 4900000000 pixels exceeds the ceiling of 268435456 pixels
//   (set PAW4D_MAX_IMAGE_PIXELS to raise it for a genuine file)
// `what` describes the count ("image of 70000x70000"), `unit` its unit ("pixels").
void CheckCeiling(Ceiling ceiling, std::uint64_t count, const std::string& file, std::string_view what,
                  std::string_view unit);

}  // namespace paw4d
