#pragma once
// The species table of paw4d-gen plan (docs/generator.md, "Species table"): which object IDs
// (DeformingThings4D folder-name prefixes such as "doggieMN5", "foxXAT") belong to which species,
// the category of each species (only terrestrial quadrupeds are rendered), which action names are
// physically implausible on land, and the procedural fur texture variants of each species.
// The default table is built in; `paw4d-gen plan --print-species-table` prints it as JSON and
// `--species-table FILE` replaces it.
#include <optional>
#include <string>
#include <vector>

#include "core/json_io.h"
#include "core/types.h"
#include "core/version.h"

namespace paw4d::gen {

// One procedural fur texture variant (colours are linear RGB in [0, 1]).
struct TextureVariant {
  std::string name;
  Vec3d base = Vec3d(0.4, 0.3, 0.2);    // back and flanks
  Vec3d belly = Vec3d(0.8, 0.7, 0.6);   // surfaces facing down in the rest pose
  Vec3d patch = Vec3d(0.1, 0.1, 0.1);   // noise patches
  Vec3d dark = Vec3d(0.05, 0.05, 0.05); // paws, lower legs, snout/ear/tail tips
  double patch_amount = 0.0;            // 0 = no patches, 1 = opaque patches
  double patch_scale = 3.0;             // noise frequency per body height
  double dark_amount = 0.7;             // blend of `dark` on extremities
  double dark_height = 0.3;             // below this fraction of the body height legs darken
  double fur_scale = 60.0;              // strand noise frequency per body height
  double roughness = 0.8;

  Json ToJson() const;
  static TextureVariant FromJson(const Json& json, const std::string& file);
};

struct SpeciesEntry {
  std::string name;                   // "dog"
  std::string category;               // terrestrial_quadruped | aquatic | fantasy | bird | other
  std::vector<std::string> patterns;  // case-insensitive globs on the object ID: "doggie*"
  std::vector<TextureVariant> textures;
};

struct SpeciesTable {
  std::vector<SpeciesEntry> species;
  // Case-insensitive globs on the action name that mark motions implausible on land.
  std::vector<std::string> implausible_actions;

  // First species (in table order) one of whose patterns matches `object_id`, or nullptr.
  const SpeciesEntry* Match(const std::string& object_id) const;
  const SpeciesEntry* Find(const std::string& name) const;
  // The first implausible-action pattern matching `action`, if any.
  std::optional<std::string> ImplausibleAction(const std::string& action) const;

  Json ToJson() const;
  static SpeciesTable FromJson(const Json& json, const std::string& file);
};

inline constexpr const char* kCategoryTerrestrialQuadruped = "terrestrial_quadruped";

// The built-in table (dog, fox, puma, bear with 3-4 texture variants each, plus the other
// DeformingThings4D categories marked so that they are excluded with a reason).
SpeciesTable DefaultSpeciesTable();
// Reads a table written in the format of DefaultSpeciesTable().ToJson(). Throws FormatError.
SpeciesTable ReadSpeciesTable(const fs::path& path);

// Case-insensitive glob match: '*' any run, '?' one character.
bool GlobMatch(const std::string& pattern, const std::string& text);

}  // namespace paw4d::gen
