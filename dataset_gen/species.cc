#include "dataset_gen/species.h"

#include <cctype>

#include "core/errors.h"

namespace paw4d::gen {
namespace {

Json Vec(const Vec3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Vec3d VecFrom(const Json& json, std::string_view key, const std::string& file) {
  auto a = JsonGet<std::vector<double>>(json, key, file);
  if (a.size() != 3) ThrowJsonKeyError(file, key, "expected [r, g, b]");
  for (double c : a)
    if (!(c >= 0.0 && c <= 1.0)) ThrowJsonKeyError(file, key, "colour components must be in [0, 1] (linear RGB)");
  return Vec3d(a[0], a[1], a[2]);
}

TextureVariant Variant(std::string name, Vec3d base, Vec3d belly, Vec3d patch, Vec3d dark, double patch_amount,
                       double patch_scale, double dark_amount, double dark_height, double fur_scale,
                       double roughness = 0.8) {
  TextureVariant v;
  v.name = std::move(name);
  v.base = base;
  v.belly = belly;
  v.patch = patch;
  v.dark = dark;
  v.patch_amount = patch_amount;
  v.patch_scale = patch_scale;
  v.dark_amount = dark_amount;
  v.dark_height = dark_height;
  v.fur_scale = fur_scale;
  v.roughness = roughness;
  return v;
}

}  // namespace

Json TextureVariant::ToJson() const {
  return Json{{"name", name},           {"base", Vec(base)},
              {"belly", Vec(belly)},    {"patch", Vec(patch)},
              {"dark", Vec(dark)},      {"patch_amount", patch_amount},
              {"patch_scale", patch_scale}, {"dark_amount", dark_amount},
              {"dark_height", dark_height}, {"fur_scale", fur_scale},
              {"roughness", roughness}};
}

TextureVariant TextureVariant::FromJson(const Json& json, const std::string& file) {
  TextureVariant v;
  v.name = JsonGet<std::string>(json, "name", file);
  v.base = VecFrom(json, "base", file);
  v.belly = VecFrom(json, "belly", file);
  v.patch = VecFrom(json, "patch", file);
  v.dark = VecFrom(json, "dark", file);
  v.patch_amount = JsonGet<double>(json, "patch_amount", file);
  v.patch_scale = JsonGet<double>(json, "patch_scale", file);
  v.dark_amount = JsonGet<double>(json, "dark_amount", file);
  v.dark_height = JsonGet<double>(json, "dark_height", file);
  v.fur_scale = JsonGet<double>(json, "fur_scale", file);
  v.roughness = JsonGet<double>(json, "roughness", file);
  if (!(v.patch_amount >= 0 && v.patch_amount <= 1) || !(v.dark_amount >= 0 && v.dark_amount <= 1) ||
      !(v.dark_height > 0 && v.dark_height < 1) || !(v.patch_scale > 0) || !(v.fur_scale > 0) ||
      !(v.roughness >= 0 && v.roughness <= 1))
    throw FormatError(file, "texture variant '" + v.name + "' has a value out of range",
                      "patch_amount, dark_amount, roughness in [0,1]; dark_height in (0,1); scales > 0");
  return v;
}

bool GlobMatch(const std::string& pattern, const std::string& text) {
  // Iterative wildcard match with backtracking to the last '*'.
  size_t p = 0, t = 0, star = std::string::npos, mark = 0;
  auto lower = [](char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); };
  while (t < text.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || lower(pattern[p]) == lower(text[t]))) {
      ++p;
      ++t;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      mark = t;
    } else if (star != std::string::npos) {
      p = star + 1;
      t = ++mark;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

const SpeciesEntry* SpeciesTable::Match(const std::string& object_id) const {
  for (const auto& s : species)
    for (const auto& p : s.patterns)
      if (GlobMatch(p, object_id)) return &s;
  return nullptr;
}

const SpeciesEntry* SpeciesTable::Find(const std::string& name) const {
  for (const auto& s : species)
    if (s.name == name) return &s;
  return nullptr;
}

std::optional<std::string> SpeciesTable::ImplausibleAction(const std::string& action) const {
  for (const auto& p : implausible_actions)
    if (GlobMatch(p, action)) return p;
  return std::nullopt;
}

Json SpeciesTable::ToJson() const {
  Json j{{"format", kSpeciesTableFormat}, {"format_version", kSpeciesTableFormatVersion}};
  Json list = Json::array();
  for (const auto& s : species) {
    Json textures = Json::array();
    for (const auto& t : s.textures) textures.push_back(t.ToJson());
    list.push_back(Json{{"name", s.name}, {"category", s.category}, {"patterns", s.patterns}, {"textures", textures}});
  }
  j["species"] = list;
  j["implausible_actions"] = implausible_actions;
  return j;
}

SpeciesTable SpeciesTable::FromJson(const Json& json, const std::string& file) {
  CheckManifest(json, kSpeciesTableFormat, kSpeciesTableFormatVersion, file);
  SpeciesTable table;
  auto it = json.find("species");
  if (it == json.end() || !it->is_array()) ThrowJsonKeyError(file, "species", "missing or not an array");
  for (const auto& s : *it) {
    SpeciesEntry e;
    e.name = JsonGet<std::string>(s, "name", file);
    e.category = JsonGet<std::string>(s, "category", file);
    static const char* kCategories[] = {"terrestrial_quadruped", "aquatic", "fantasy", "bird", "other"};
    bool known = false;
    for (const char* c : kCategories) known = known || e.category == c;
    if (!known)
      throw FormatError(file, "species '" + e.name + "' has unknown category '" + e.category + "'",
                        "use terrestrial_quadruped, aquatic, fantasy, bird or other");
    e.patterns = JsonGet<std::vector<std::string>>(s, "patterns", file);
    if (s.contains("textures"))
      for (const auto& t : s.at("textures")) e.textures.push_back(TextureVariant::FromJson(t, file));
    if (e.category == kCategoryTerrestrialQuadruped && e.textures.empty())
      throw FormatError(file, "species '" + e.name + "' has no texture variants",
                        "give every terrestrial_quadruped at least one entry in \"textures\"");
    if (table.Find(e.name)) throw FormatError(file, "species '" + e.name + "' is listed twice", "merge the entries");
    table.species.push_back(std::move(e));
  }
  table.implausible_actions = JsonGet<std::vector<std::string>>(json, "implausible_actions", file);
  return table;
}

SpeciesTable ReadSpeciesTable(const fs::path& path) { return SpeciesTable::FromJson(ReadJson(path), path.string()); }

SpeciesTable DefaultSpeciesTable() {
  SpeciesTable t;
  using V = Vec3d;
  // Colours are linear RGB (sRGB ≈ linear^(1/2.2)); values chosen to read as natural coats.
  t.species.push_back(
      {"dog",
       kCategoryTerrestrialQuadruped,
       {"doggie*", "huskydog*", "canie*", "dog*", "shepherd*", "wolf*"},
       {Variant("tan", V(0.42, 0.24, 0.10), V(0.75, 0.62, 0.45), V(0.20, 0.11, 0.05), V(0.10, 0.06, 0.03), 0.25, 2.5,
                0.6, 0.25, 70),
        Variant("husky", V(0.22, 0.22, 0.24), V(0.85, 0.85, 0.85), V(0.06, 0.06, 0.07), V(0.55, 0.55, 0.55), 0.45, 2.0,
                0.5, 0.30, 70),
        Variant("black_tan", V(0.03, 0.025, 0.02), V(0.45, 0.25, 0.10), V(0.30, 0.17, 0.07), V(0.35, 0.20, 0.08), 0.2,
                3.5, 0.8, 0.32, 80),
        Variant("spotted", V(0.80, 0.78, 0.74), V(0.88, 0.86, 0.82), V(0.05, 0.04, 0.035), V(0.20, 0.17, 0.15), 0.85,
                4.0, 0.4, 0.22, 60)}});
  t.species.push_back(
      {"fox",
       kCategoryTerrestrialQuadruped,
       {"fox*"},
       {Variant("red", V(0.55, 0.17, 0.03), V(0.85, 0.82, 0.76), V(0.35, 0.10, 0.02), V(0.04, 0.03, 0.025), 0.15, 2.0, 0.9,
                0.30, 90),
        Variant("grey", V(0.30, 0.28, 0.26), V(0.80, 0.78, 0.74), V(0.45, 0.20, 0.08), V(0.05, 0.05, 0.05), 0.35, 2.5,
                0.85, 0.30, 90),
        Variant("silver", V(0.08, 0.08, 0.09), V(0.45, 0.45, 0.47), V(0.50, 0.50, 0.52), V(0.02, 0.02, 0.02), 0.4, 5.0,
                0.7, 0.30, 90)}});
  t.species.push_back(
      {"puma",
       kCategoryTerrestrialQuadruped,
       {"puma*", "cougar*", "mountainlion*"},
       {Variant("tawny", V(0.50, 0.33, 0.17), V(0.82, 0.74, 0.62), V(0.40, 0.26, 0.13), V(0.12, 0.08, 0.05), 0.1, 2.0, 0.6,
                0.20, 100, 0.75),
        Variant("grey_brown", V(0.36, 0.30, 0.24), V(0.76, 0.72, 0.66), V(0.28, 0.23, 0.18), V(0.08, 0.07, 0.06), 0.15,
                2.0, 0.65, 0.20, 100, 0.75),
        Variant("reddish", V(0.55, 0.28, 0.12), V(0.85, 0.72, 0.58), V(0.45, 0.22, 0.09), V(0.10, 0.06, 0.04), 0.1, 2.5,
                0.6, 0.22, 100, 0.75)}});
  t.species.push_back(
      {"bear",
       kCategoryTerrestrialQuadruped,
       {"bear*", "grizz*", "brownbear*"},
       {Variant("brown", V(0.18, 0.10, 0.05), V(0.22, 0.13, 0.07), V(0.28, 0.17, 0.09), V(0.06, 0.04, 0.025), 0.3, 1.5,
                0.7, 0.35, 50, 0.9),
        Variant("black", V(0.03, 0.028, 0.026), V(0.05, 0.045, 0.04), V(0.08, 0.06, 0.045), V(0.015, 0.014, 0.013), 0.2,
                1.5, 0.5, 0.35, 50, 0.9),
        Variant("cinnamon", V(0.40, 0.22, 0.10), V(0.45, 0.27, 0.13), V(0.55, 0.34, 0.17), V(0.12, 0.07, 0.04), 0.35,
                1.5, 0.7, 0.35, 50, 0.9)}});
  // Other terrestrial quadrupeds: excluded by default ("species_not_selected") but renderable
  // with --species; they reuse generic coats.
  auto generic = [&](std::string name, std::vector<std::string> patterns) {
    t.species.push_back({std::move(name), kCategoryTerrestrialQuadruped, std::move(patterns),
                         {Variant("brown", V(0.35, 0.22, 0.12), V(0.70, 0.60, 0.48), V(0.15, 0.09, 0.05),
                                  V(0.08, 0.05, 0.03), 0.2, 2.0, 0.6, 0.25, 60),
                          Variant("grey", V(0.30, 0.30, 0.30), V(0.65, 0.65, 0.65), V(0.10, 0.10, 0.10),
                                  V(0.08, 0.08, 0.08), 0.25, 2.5, 0.6, 0.25, 60),
                          Variant("light", V(0.65, 0.55, 0.40), V(0.85, 0.80, 0.72), V(0.40, 0.30, 0.20),
                                  V(0.15, 0.12, 0.08), 0.3, 3.0, 0.5, 0.25, 60)}});
  };
  generic("deer", {"deer*", "moose*", "elk*", "fawn*", "reindeer*"});
  generic("horse", {"horse*", "pony*", "zebra*", "donkey*"});
  generic("big_cat", {"tiger*", "lion*", "leopard*", "cheetah*", "jaguar*"});
  generic("elephant", {"elephant*", "mammoth*"});
  generic("rhino", {"rhino*", "hippo*"});
  generic("raccoon", {"raccoon*", "procy*"});
  generic("rabbit", {"rabbit*", "bunny*", "hare*"});
  generic("cattle", {"cow*", "bull*", "ox*", "sheep*", "goat*", "pig*", "boar*"});
  t.species.push_back({"aquatic", "aquatic",
                       {"fish*", "shark*", "whale*", "dolphin*", "seal*", "walrus*", "octopus*", "turtle*", "crab*",
                        "frog*", "crocodile*", "alligator*", "otter*"},
                       {}});
  t.species.push_back(
      {"fantasy", "fantasy", {"dragon*", "unicorn*", "monster*", "dino*", "griffin*", "pegasus*"}, {}});
  t.species.push_back({"bird", "bird",
                       {"bird*", "seabird*", "duck*", "chicken*", "eagle*", "parrot*", "owl*", "penguin*", "crow*"},
                       {}});
  t.species.push_back({"other", "other", {"human*", "bat*", "snake*", "spider*", "bee*", "butterfly*"}, {}});
  t.implausible_actions = {"*swim*", "*dive*", "*diving*", "*underwater*", "*float*", "*fly*", "*flying*",
                           "*flap*", "*glide*", "*climb*"};
  return t;
}

}  // namespace paw4d::gen
