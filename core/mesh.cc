#include "core/mesh.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <string_view>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/scene.h>
#include <fmt/format.h>

#include "core/errors.h"
#include "core/limits.h"

// OBJ, PLY and OFF have small dedicated parsers here: they keep the file's vertex order and
// count exactly (assimp's OBJ and PLY loaders duplicate vertices per face corner). glTF/GLB and
// FBX go through assimp with no post-processing step at all; polygons are fan-triangulated here.

namespace paw4d {
namespace {

static_assert(std::endian::native == std::endian::little, "the PLY writer assumes a little-endian host");

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The mesh ceiling (core/limits.h) on declared or parsed counts, before they are allocated.
void CheckMeshCounts(uint64_t vertices, uint64_t faces, const std::string& file) {
  CheckCeiling(Ceiling::kMeshTriangles, faces, file, "face count", "faces");
  CheckCeiling(Ceiling::kMeshTriangles, vertices, file, "vertex count", "vertices");
}

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

// Splits `line` into whitespace-separated tokens.
void Tokenize(std::string_view line, std::vector<std::string_view>& tokens) {
  tokens.clear();
  size_t i = 0, n = line.size();
  while (i < n) {
    while (i < n && IsSpace(line[i])) ++i;
    size_t start = i;
    while (i < n && !IsSpace(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
}

// Locale-independent number parsing; the whole token must be consumed.
bool ParseDouble(std::string_view token, double& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  auto result = std::from_chars(token.data(), end, value);
  return result.ec == std::errc() && result.ptr == end;
}

bool ParseInt(std::string_view token, int64_t& value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  auto result = std::from_chars(token.data(), end, value);
  return result.ec == std::errc() && result.ptr == end;
}

// Iterates over the lines of a text buffer (with '\n' or "\r\n" endings).
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}
  bool Next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    size_t end = text_.find('\n', pos_);
    if (end == std::string_view::npos) end = text_.size();
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = end + 1;
    ++line_number_;
    return true;
  }
  int line_number() const { return line_number_; }
  size_t position() const { return pos_; }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  int line_number_ = 0;
};

// Fan triangulation (v0, vi, vi+1) of a polygon's corner list, appended to `faces`.
void AppendFan(const std::vector<int32_t>& corners, std::vector<int32_t>& faces) {
  for (size_t i = 1; i + 1 < corners.size(); ++i) {
    faces.push_back(corners[0]);
    faces.push_back(corners[i]);
    faces.push_back(corners[i + 1]);
  }
}

MatX3i FacesFromFlat(const std::vector<int32_t>& flat) {
  MatX3i faces(static_cast<Eigen::Index>(flat.size() / 3), 3);
  if (!flat.empty()) std::memcpy(faces.data(), flat.data(), flat.size() * sizeof(int32_t));
  return faces;
}

MatX3d RowsFromFlat(const std::vector<double>& flat) {
  MatX3d m(static_cast<Eigen::Index>(flat.size() / 3), 3);
  if (!flat.empty()) std::memcpy(m.data(), flat.data(), flat.size() * sizeof(double));
  return m;
}

// ---------------------------------------------------------------------------------------------
// OBJ

Mesh ParseObj(std::string_view text, const std::string& file) {
  std::vector<double> vertices, colors, normals_v, uvs_v;
  std::vector<int32_t> faces;
  std::vector<int64_t> vertex_uv, vertex_normal;  // per vertex: index into vt / vn, -1 unset
  bool all_colored = true;
  // True while every corner names the vt / vn line of its own vertex index (files written per
  // vertex, like WriteObj's): then the vt / vn lines are the per-vertex arrays as they are.
  bool uv_identity = true, normal_identity = true;
  std::vector<std::string_view> tokens;
  std::vector<int32_t> corners;
  std::vector<int64_t> corner_uv, corner_normal;
  LineReader reader(text);
  std::string_view line;
  auto fail = [&](const std::string& problem) -> FormatError {
    return FormatError(file, fmt::format("line {}: {}", reader.line_number(), problem),
                       "check the OBJ file (it may be truncated or not an OBJ)");
  };
  while (reader.Next(line)) {
    size_t hash = line.find('#');
    if (hash != std::string_view::npos) line = line.substr(0, hash);
    Tokenize(line, tokens);
    if (tokens.empty()) continue;
    std::string_view key = tokens[0];
    if (key == "v") {
      if (tokens.size() < 4) throw fail("vertex needs 3 coordinates");
      double x[7];
      size_t n = std::min<size_t>(tokens.size() - 1, 7);
      for (size_t i = 0; i < n; ++i)
        if (!ParseDouble(tokens[i + 1], x[i])) throw fail(fmt::format("bad number '{}'", tokens[i + 1]));
      vertices.insert(vertices.end(), {x[0], x[1], x[2]});
      if (n >= 6) {
        colors.insert(colors.end(), {x[n - 3], x[n - 2], x[n - 1]});  // "v x y z [w] r g b"
      } else {
        all_colored = false;
        colors.insert(colors.end(), {0.0, 0.0, 0.0});
      }
      vertex_uv.push_back(-1);
      vertex_normal.push_back(-1);
    } else if (key == "vn") {
      if (tokens.size() < 4) throw fail("normal needs 3 components");
      for (int i = 1; i <= 3; ++i) {
        double x;
        if (!ParseDouble(tokens[i], x)) throw fail(fmt::format("bad number '{}'", tokens[i]));
        normals_v.push_back(x);
      }
    } else if (key == "vt") {
      if (tokens.size() < 2) throw fail("texture coordinate needs at least 1 component");
      double u = 0, v = 0;
      if (!ParseDouble(tokens[1], u)) throw fail(fmt::format("bad number '{}'", tokens[1]));
      if (tokens.size() >= 3 && !ParseDouble(tokens[2], v)) throw fail(fmt::format("bad number '{}'", tokens[2]));
      uvs_v.insert(uvs_v.end(), {u, v});
    } else if (key == "f") {
      if (tokens.size() < 4) throw fail(fmt::format("face has {} corners, needs at least 3", tokens.size() - 1));
      corners.clear();
      corner_uv.clear();
      corner_normal.clear();
      const int64_t nv = static_cast<int64_t>(vertex_uv.size());
      const int64_t nt = static_cast<int64_t>(uvs_v.size() / 2), nn = static_cast<int64_t>(normals_v.size() / 3);
      for (size_t i = 1; i < tokens.size(); ++i) {
        std::string_view corner = tokens[i];
        std::string_view parts[3];
        int num_parts = 0;
        size_t start = 0;
        while (num_parts < 3) {
          size_t slash = corner.find('/', start);
          parts[num_parts++] = corner.substr(start, slash == std::string_view::npos ? slash : slash - start);
          if (slash == std::string_view::npos) break;
          start = slash + 1;
        }
        int64_t index;
        if (!ParseInt(parts[0], index) || index == 0) throw fail(fmt::format("bad face corner '{}'", corner));
        int64_t v = index > 0 ? index - 1 : nv + index;  // negative: relative to the last vertex
        if (v < 0 || v >= nv)
          throw fail(fmt::format("face corner '{}' refers to vertex {} of {} defined so far", corner, index, nv));
        corners.push_back(static_cast<int32_t>(v));
        int64_t t = -1, nrm = -1;
        // A texture index is ignored when the file has no "vt" lines (3D-Fauna writes f v/t/n
        // without any vt).
        if (num_parts >= 2 && !parts[1].empty() && nt > 0) {
          if (!ParseInt(parts[1], index) || index == 0) throw fail(fmt::format("bad face corner '{}'", corner));
          t = index > 0 ? index - 1 : nt + index;
          if (t < 0 || t >= nt) throw fail(fmt::format("face corner '{}': texture index out of range", corner));
        }
        if (num_parts >= 3 && !parts[2].empty() && nn > 0) {
          if (!ParseInt(parts[2], index) || index == 0) throw fail(fmt::format("bad face corner '{}'", corner));
          nrm = index > 0 ? index - 1 : nn + index;
          if (nrm < 0 || nrm >= nn) throw fail(fmt::format("face corner '{}': normal index out of range", corner));
        }
        // Per-vertex attributes: the first corner that names one wins.
        uv_identity &= t == v;
        normal_identity &= nrm == v;
        if (vertex_uv[v] < 0) vertex_uv[v] = t;
        if (vertex_normal[v] < 0) vertex_normal[v] = nrm;
      }
      AppendFan(corners, faces);
    }
    // o, g, s, usemtl, mtllib, l, p and unknown statements carry no geometry we keep.
  }
  Mesh mesh;
  mesh.vertices = RowsFromFlat(vertices);
  mesh.faces = FacesFromFlat(faces);
  const Eigen::Index nv = mesh.vertices.rows();
  if (all_colored && nv > 0) mesh.colors = RowsFromFlat(colors);
  // Keep per-vertex UVs / normals only when every vertex used by a face got one.
  std::vector<char> used(static_cast<size_t>(nv), 0);
  for (int32_t v : faces) used[v] = 1;
  bool all_uv = !uvs_v.empty(), all_normal = !normals_v.empty();
  for (Eigen::Index v = 0; v < nv; ++v) {
    if (!used[v]) continue;
    if (vertex_uv[v] < 0) all_uv = false;
    if (vertex_normal[v] < 0) all_normal = false;
  }
  if (uv_identity && static_cast<Eigen::Index>(uvs_v.size() / 2) == nv && nv > 0) {
    mesh.uvs.resize(nv, 2);
    std::memcpy(mesh.uvs.data(), uvs_v.data(), uvs_v.size() * sizeof(double));
  } else if (all_uv && nv > 0) {
    mesh.uvs = MatX2d::Zero(nv, 2);
    for (Eigen::Index v = 0; v < nv; ++v)
      if (vertex_uv[v] >= 0) mesh.uvs.row(v) << uvs_v[2 * vertex_uv[v]], uvs_v[2 * vertex_uv[v] + 1];
  }
  if (normal_identity && static_cast<Eigen::Index>(normals_v.size() / 3) == nv && nv > 0) {
    mesh.normals = RowsFromFlat(normals_v);
  } else if (all_normal && nv > 0) {
    mesh.normals = MatX3d::Zero(nv, 3);
    for (Eigen::Index v = 0; v < nv; ++v)
      if (vertex_normal[v] >= 0)
        for (int k = 0; k < 3; ++k) mesh.normals(v, k) = normals_v[3 * vertex_normal[v] + k];
  }
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// PLY

enum class PlyType { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

bool ParsePlyType(std::string_view name, PlyType& type) {
  static const std::pair<std::string_view, PlyType> kTypes[] = {
      {"char", PlyType::kInt8},     {"int8", PlyType::kInt8},      {"uchar", PlyType::kUInt8},
      {"uint8", PlyType::kUInt8},   {"short", PlyType::kInt16},    {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUInt16}, {"uint16", PlyType::kUInt16},  {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},   {"uint", PlyType::kUInt32},    {"uint32", PlyType::kUInt32},
      {"float", PlyType::kFloat32}, {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [n, t] : kTypes)
    if (n == name) {
      type = t;
      return true;
    }
  return false;
}

size_t PlyTypeSize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUInt8: return 1;
    case PlyType::kInt16:
    case PlyType::kUInt16: return 2;
    case PlyType::kInt32:
    case PlyType::kUInt32:
    case PlyType::kFloat32: return 4;
    case PlyType::kFloat64: return 8;
  }
  return 0;
}

bool PlyTypeIsInteger(PlyType t) { return t != PlyType::kFloat32 && t != PlyType::kFloat64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUInt8;
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyFormat { kAscii, kBinaryLittle, kBinaryBig };

// Reads values one by one from the body of a PLY file, binary or ASCII.
class PlyBodyReader {
 public:
  PlyBodyReader(std::string_view body, PlyFormat format, const std::string& file)
      : body_(body), format_(format), file_(file) {}

  // Throws the "file ends inside element ..." error.
  [[noreturn]] void Truncated() const {
    throw FormatError(file_, fmt::format("file ends inside element '{}' (row {} of {})", *element_, row_, count_),
                      "the PLY file is truncated or its header counts are wrong; re-export it");
  }
  void SetContext(const std::string& element, uint64_t row, uint64_t count) {
    element_ = &element;
    row_ = row;
    count_ = count;
  }

  double ReadDouble(PlyType type) {
    if (format_ == PlyFormat::kAscii) return ReadAsciiNumber();
    size_t size = PlyTypeSize(type);
    if (pos_ + size > body_.size()) Truncated();
    unsigned char bytes[8];
    std::memcpy(bytes, body_.data() + pos_, size);
    pos_ += size;
    if (format_ == PlyFormat::kBinaryBig) std::reverse(bytes, bytes + size);
    switch (type) {
      case PlyType::kInt8: return static_cast<int8_t>(bytes[0]);
      case PlyType::kUInt8: return bytes[0];
      case PlyType::kInt16: return Load<int16_t>(bytes);
      case PlyType::kUInt16: return Load<uint16_t>(bytes);
      case PlyType::kInt32: return Load<int32_t>(bytes);
      case PlyType::kUInt32: return Load<uint32_t>(bytes);
      case PlyType::kFloat32: return Load<float>(bytes);
      case PlyType::kFloat64: return Load<double>(bytes);
    }
    return 0;
  }

  // An integer value (list counts, indices): ASCII tokens must be integral.
  int64_t ReadInteger(PlyType type) {
    double v = ReadDouble(type);
    if (!(v == std::floor(v)) || std::abs(v) > 9.0e15)
      throw FormatError(file_, fmt::format("element '{}' row {}: expected an integer, got {}", *element_, row_, v));
    return static_cast<int64_t>(v);
  }

  size_t remaining_bytes() const { return body_.size() - pos_; }
  // True when only whitespace (or NUL padding) is left.
  bool AtEnd() {
    while (pos_ < body_.size() && (IsSpace(body_[pos_]) || body_[pos_] == '\0')) ++pos_;
    return pos_ >= body_.size();
  }

 private:
  template <typename T>
  static T Load(const unsigned char* bytes) {
    T v;
    std::memcpy(&v, bytes, sizeof(T));
    return v;
  }

  double ReadAsciiNumber() {
    while (pos_ < body_.size() && IsSpace(body_[pos_])) ++pos_;
    size_t start = pos_;
    while (pos_ < body_.size() && !IsSpace(body_[pos_])) ++pos_;
    if (pos_ == start) Truncated();
    double v;
    std::string_view token = body_.substr(start, pos_ - start);
    if (!ParseDouble(token, v))
      throw FormatError(file_, fmt::format("element '{}' row {}: bad number '{}'", *element_, row_, token),
                        "the ASCII PLY body is malformed");
    return v;
  }

  std::string_view body_;
  PlyFormat format_;
  const std::string& file_;
  size_t pos_ = 0;
  static inline const std::string kNoElement = "header";
  const std::string* element_ = &kNoElement;
  uint64_t row_ = 0, count_ = 0;
};

Mesh ParsePly(std::string_view data, const std::string& file) {
  auto header_error = [&](const std::string& problem) {
    return FormatError(file, "PLY header: " + problem, "the file is not a valid PLY file");
  };
  LineReader reader(data);
  std::string_view line;
  if (!reader.Next(line) || line != "ply") throw header_error("the file does not start with 'ply'");
  PlyFormat format = PlyFormat::kAscii;
  bool have_format = false, have_end = false;
  std::vector<PlyElement> elements;
  std::vector<std::string_view> tokens;
  while (reader.Next(line)) {
    Tokenize(line, tokens);
    if (tokens.empty()) continue;
    std::string_view key = tokens[0];
    if (key == "end_header") {
      have_end = true;
      break;
    }
    if (key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      if (tokens.size() < 3) throw header_error("bad format line");
      if (tokens[1] == "ascii") format = PlyFormat::kAscii;
      else if (tokens[1] == "binary_little_endian") format = PlyFormat::kBinaryLittle;
      else if (tokens[1] == "binary_big_endian") format = PlyFormat::kBinaryBig;
      else throw header_error(fmt::format("unknown format '{}'", tokens[1]));
      if (tokens[2] != "1.0") throw header_error(fmt::format("unsupported version '{}'", tokens[2]));
      have_format = true;
    } else if (key == "element") {
      int64_t count;
      if (tokens.size() != 3 || !ParseInt(tokens[2], count) || count < 0)
        throw header_error(fmt::format("bad element line '{}'", line));
      elements.push_back(PlyElement{std::string(tokens[1]), static_cast<uint64_t>(count), {}});
    } else if (key == "property") {
      if (elements.empty()) throw header_error("property before any element");
      PlyProperty p;
      if (tokens.size() == 5 && tokens[1] == "list") {
        p.is_list = true;
        if (!ParsePlyType(tokens[2], p.count_type) || !ParsePlyType(tokens[3], p.type) ||
            !PlyTypeIsInteger(p.count_type))
          throw header_error(fmt::format("bad list property '{}'", line));
        p.name = std::string(tokens[4]);
      } else if (tokens.size() == 3) {
        if (!ParsePlyType(tokens[1], p.type)) throw header_error(fmt::format("unknown type in '{}'", line));
        p.name = std::string(tokens[2]);
      } else {
        throw header_error(fmt::format("bad property line '{}'", line));
      }
      elements.back().properties.push_back(p);
    } else {
      throw header_error(fmt::format("unknown header line '{}'", line));
    }
  }
  if (!have_end) throw header_error("no 'end_header' line (truncated header?)");
  if (!have_format) throw header_error("no 'format' line");

  PlyBodyReader body(data.substr(reader.position() <= data.size() ? reader.position() : data.size()), format, file);
  Mesh mesh;
  std::vector<int32_t> faces;
  std::vector<int32_t> corners;
  bool have_vertices = false;
  for (const PlyElement& element : elements) {
    // Before allocating, check that the body can hold the counts at all (a corrupt header
    // must give an error, not an allocation failure).
    size_t min_row = 0;
    for (const PlyProperty& p : element.properties)
      min_row += format == PlyFormat::kAscii ? 2 : PlyTypeSize(p.is_list ? p.count_type : p.type);
    if (min_row > 0 && element.count > body.remaining_bytes() / min_row + 1) {
      body.SetContext(element.name, 0, element.count);
      body.Truncated();
    }
    const bool is_vertex = element.name == "vertex", is_face = element.name == "face";
    if (is_vertex && have_vertices) throw header_error("more than one 'vertex' element");
    int ix = -1, iy = -1, iz = -1, inx = -1, iny = -1, inz = -1, ir = -1, ig = -1, ib = -1, iu = -1, iv = -1;
    int iface = -1;
    const auto& props = element.properties;
    for (int i = 0; i < static_cast<int>(props.size()); ++i) {
      const std::string& n = props[i].name;
      if (props[i].is_list) {
        if (is_face && (n == "vertex_indices" || n == "vertex_index" || iface < 0)) iface = i;
        continue;
      }
      if (n == "x") ix = i;
      else if (n == "y") iy = i;
      else if (n == "z") iz = i;
      else if (n == "nx") inx = i;
      else if (n == "ny") iny = i;
      else if (n == "nz") inz = i;
      else if (n == "red" || n == "diffuse_red" || n == "r") ir = i;
      else if (n == "green" || n == "diffuse_green" || n == "g") ig = i;
      else if (n == "blue" || n == "diffuse_blue" || n == "b") ib = i;
      else if (n == "s" || n == "u" || n == "texture_u" || n == "texture_s") iu = i;
      else if (n == "t" || n == "v" || n == "texture_v" || n == "texture_t") iv = i;
    }
    if (is_vertex) {
      if (ix < 0 || iy < 0 || iz < 0) throw header_error("element 'vertex' lacks x, y or z");
      have_vertices = true;
    }
    const bool normals = is_vertex && inx >= 0 && iny >= 0 && inz >= 0;
    const bool colors = is_vertex && ir >= 0 && ig >= 0 && ib >= 0;
    const bool uvs = is_vertex && iu >= 0 && iv >= 0;
    const Eigen::Index n = static_cast<Eigen::Index>(element.count);
    if (is_vertex || is_face) CheckMeshCounts(is_vertex ? element.count : 0, is_face ? element.count : 0, file);
    if (is_vertex) {
      mesh.vertices.resize(n, 3);
      if (normals) mesh.normals.resize(n, 3);
      if (colors) mesh.colors.resize(n, 3);
      if (uvs) mesh.uvs.resize(n, 2);
    }
    if (is_face && iface < 0) throw header_error("element 'face' has no vertex_indices list");
    if (props.empty()) continue;  // an element without properties occupies no bytes
    // Colour scale: integers are divided by their type's maximum.
    double color_scale = 1.0;
    if (colors) {
      PlyType t = props[ir].type;
      color_scale = t == PlyType::kUInt8 ? 1.0 / 255 : t == PlyType::kUInt16 ? 1.0 / 65535 : 1.0;
    }
    if (is_vertex && props.size() > 64) throw header_error("more than 64 vertex properties");
    double values[64];
    for (uint64_t row = 0; row < element.count; ++row) {
      body.SetContext(element.name, row, element.count);
      for (int i = 0; i < static_cast<int>(props.size()); ++i) {
        const PlyProperty& p = props[i];
        if (p.is_list) {
          int64_t count = body.ReadInteger(p.count_type);
          if (count < 0) throw FormatError(file, fmt::format("element '{}' row {}: negative list size", element.name, row));
          if (i == iface) {
            if (count < 3)
              throw FormatError(file, fmt::format("face {} has {} vertices, needs at least 3", row, count),
                                "the mesh must consist of polygons");
            corners.clear();
            for (int64_t k = 0; k < count; ++k) {
              int64_t index = body.ReadInteger(p.type);
              if (index < 0 || index >= mesh.vertices.rows())
                throw FormatError(file,
                                  fmt::format("face {} refers to vertex {}, the file has {} vertices", row, index,
                                              mesh.vertices.rows()),
                                  "the face indices must be 0-based and below the vertex count");
              corners.push_back(static_cast<int32_t>(index));
            }
            AppendFan(corners, faces);
          } else {
            for (int64_t k = 0; k < count; ++k) body.ReadDouble(p.type);
          }
        } else {
          double v = body.ReadDouble(p.type);
          if (i < 64) values[i] = v;
        }
      }
      if (is_vertex) {
        const Eigen::Index r = static_cast<Eigen::Index>(row);
        mesh.vertices.row(r) << values[ix], values[iy], values[iz];
        if (normals) mesh.normals.row(r) << values[inx], values[iny], values[inz];
        if (colors) mesh.colors.row(r) << values[ir] * color_scale, values[ig] * color_scale, values[ib] * color_scale;
        if (uvs) mesh.uvs.row(r) << values[iu], values[iv];
      }
    }
  }
  if (!body.AtEnd())
    throw FormatError(file, fmt::format("{} unexpected bytes after the last element", body.remaining_bytes()),
                      "the header counts do not match the body; re-export the file");
  mesh.faces = FacesFromFlat(faces);
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// OFF (Geomview): [ST][C][N]OFF, vertex lines "x y z [nx ny nz] [r g b [a]] [s t]".

Mesh ParseOff(std::string_view text, const std::string& file) {
  LineReader reader(text);
  std::string_view line;
  std::vector<std::string_view> tokens;
  auto fail = [&](const std::string& problem) {
    return FormatError(file, fmt::format("line {}: {}", reader.line_number(), problem),
                       "check the OFF file (it may be truncated or not an OFF)");
  };
  // Next non-empty line without comments, tokenised.
  auto next = [&]() -> bool {
    while (reader.Next(line)) {
      size_t hash = line.find('#');
      if (hash != std::string_view::npos) line = line.substr(0, hash);
      Tokenize(line, tokens);
      if (!tokens.empty()) return true;
    }
    return false;
  };
  if (!next()) throw FormatError(file, "empty OFF file", "the file holds no mesh");
  std::string_view magic = tokens[0];
  if (magic.size() < 3 || magic.substr(magic.size() - 3) != "OFF") throw fail("the file does not start with OFF");
  std::string_view prefix = magic.substr(0, magic.size() - 3);
  bool has_st = false, has_c = false, has_n = false;
  if (prefix.substr(0, 2) == "ST") {
    has_st = true;
    prefix.remove_prefix(2);
  }
  if (!prefix.empty() && prefix.front() == 'C') {
    has_c = true;
    prefix.remove_prefix(1);
  }
  if (!prefix.empty() && prefix.front() == 'N') {
    has_n = true;
    prefix.remove_prefix(1);
  }
  if (!prefix.empty()) throw fail(fmt::format("unsupported OFF variant '{}'", magic));
  if (tokens.size() > 1 && tokens[1] == "BINARY") throw fail("binary OFF is not supported; convert to ASCII or PLY");
  std::vector<std::string_view> counts(tokens.begin() + 1, tokens.end());
  if (counts.empty()) {
    if (!next()) throw fail("missing vertex/face counts");
    counts = tokens;
  }
  int64_t nv = -1, nf = -1;
  if (counts.size() < 2 || !ParseInt(counts[0], nv) || !ParseInt(counts[1], nf) || nv < 0 || nf < 0)
    throw fail("expected 'num_vertices num_faces num_edges'");
  if (static_cast<uint64_t>(nv) > text.size() || static_cast<uint64_t>(nf) > text.size())
    throw fail("counts exceed the file size (truncated file?)");
  CheckMeshCounts(static_cast<uint64_t>(nv), static_cast<uint64_t>(nf), file);
  Mesh mesh;
  mesh.vertices.resize(nv, 3);
  if (has_n) mesh.normals.resize(nv, 3);
  if (has_c) mesh.colors.resize(nv, 3);
  if (has_st) mesh.uvs.resize(nv, 2);
  for (int64_t v = 0; v < nv; ++v) {
    if (!next()) throw FormatError(file, fmt::format("file ends after {} of {} vertices", v, nv), "the file is truncated");
    std::vector<double> x(tokens.size());
    for (size_t i = 0; i < tokens.size(); ++i)
      if (!ParseDouble(tokens[i], x[i])) throw fail(fmt::format("bad number '{}'", tokens[i]));
    size_t need = 3 + (has_n ? 3 : 0) + (has_c ? 3 : 0) + (has_st ? 2 : 0);
    if (x.size() < need) throw fail(fmt::format("vertex line has {} values, needs {}", x.size(), need));
    mesh.vertices.row(v) << x[0], x[1], x[2];
    size_t k = 3;
    if (has_n) {
      mesh.normals.row(v) << x[3], x[4], x[5];
      k = 6;
    }
    if (has_c) {
      size_t nc = x.size() - k - (has_st ? 2 : 0);  // 3 or 4 (RGBA)
      bool bytes = x[k] > 1 || x[k + 1] > 1 || x[k + 2] > 1;
      double s = bytes ? 1.0 / 255 : 1.0;
      mesh.colors.row(v) << x[k] * s, x[k + 1] * s, x[k + 2] * s;
      k += nc >= 4 ? 4 : 3;
    }
    if (has_st) mesh.uvs.row(v) << x[x.size() - 2], x[x.size() - 1];
  }
  std::vector<int32_t> faces, corners;
  for (int64_t f = 0; f < nf; ++f) {
    if (!next()) throw FormatError(file, fmt::format("file ends after {} of {} faces", f, nf), "the file is truncated");
    int64_t n;
    if (!ParseInt(tokens[0], n) || n < 3) throw fail(fmt::format("face {} must start with its corner count >= 3", f));
    if (static_cast<int64_t>(tokens.size()) < n + 1) throw fail(fmt::format("face {} lists fewer than {} indices", f, n));
    corners.clear();
    for (int64_t k = 1; k <= n; ++k) {
      int64_t index;
      if (!ParseInt(tokens[k], index)) throw fail(fmt::format("bad index '{}'", tokens[k]));
      if (index < 0 || index >= nv) throw fail(fmt::format("face {} refers to vertex {}, the file has {} vertices", f, index, nv));
      corners.push_back(static_cast<int32_t>(index));
    }
    AppendFan(corners, faces);  // trailing per-face colours are ignored
  }
  if (next()) throw fail("unexpected content after the last face (wrong counts in the header?)");
  mesh.faces = FacesFromFlat(faces);
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// glTF / GLB / FBX through assimp

void CollectNodeTransforms(const aiNode* node, const aiMatrix4x4& parent, std::vector<aiMatrix4x4>& transforms,
                           std::vector<char>& seen) {
  aiMatrix4x4 world = parent * node->mTransformation;
  for (unsigned i = 0; i < node->mNumMeshes; ++i) {
    unsigned m = node->mMeshes[i];
    if (m < transforms.size() && !seen[m]) {
      transforms[m] = world;
      seen[m] = 1;
    }
  }
  for (unsigned i = 0; i < node->mNumChildren; ++i) CollectNodeTransforms(node->mChildren[i], world, transforms, seen);
}

Mesh ReadWithAssimp(const fs::path& path, const std::string& file) {
  Assimp::Importer importer;
  // No post-processing at all: nothing merges, splits or reorders vertices.
  const aiScene* scene = importer.ReadFile(path.string(), 0u);
  if (!scene) throw FormatError(file, fmt::format("assimp cannot read the file: {}", importer.GetErrorString()));
  std::vector<aiMatrix4x4> transforms(scene->mNumMeshes);
  std::vector<char> seen(scene->mNumMeshes, 0);
  if (scene->mRootNode) CollectNodeTransforms(scene->mRootNode, aiMatrix4x4(), transforms, seen);

  std::vector<double> vertices, normals, colors;
  std::vector<double> uvs;
  std::vector<int32_t> faces, corners;
  bool all_normals = true, all_colors = true, all_uvs = true;
  uint64_t declared_vertices = 0, declared_faces = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    declared_vertices += scene->mMeshes[m]->mNumVertices;
    declared_faces += scene->mMeshes[m]->mNumFaces;
  }
  CheckMeshCounts(declared_vertices, declared_faces, file);
  int64_t total = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    bool has_polygons = false;
    for (unsigned f = 0; f < am->mNumFaces; ++f) has_polygons |= am->mFaces[f].mNumIndices >= 3;
    if (!has_polygons) continue;  // points and lines
    const aiMatrix4x4& T = transforms[m];
    aiMatrix3x3 normal_matrix = aiMatrix3x3(T);
    normal_matrix.Inverse().Transpose();
    if (total + am->mNumVertices > std::numeric_limits<int32_t>::max())
      throw FormatError(file, "too many vertices for 32-bit indices");
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      aiVector3D p = T * am->mVertices[v];
      vertices.insert(vertices.end(), {p.x, p.y, p.z});
      if (am->mNormals) {
        aiVector3D n = normal_matrix * am->mNormals[v];
        n.Normalize();
        normals.insert(normals.end(), {n.x, n.y, n.z});
      } else {
        normals.insert(normals.end(), {0.0, 0.0, 0.0});
      }
      if (am->mColors[0]) {
        const aiColor4D& c = am->mColors[0][v];
        colors.insert(colors.end(), {c.r, c.g, c.b});
      } else {
        colors.insert(colors.end(), {0.0, 0.0, 0.0});
      }
      if (am->mTextureCoords[0]) {
        const aiVector3D& t = am->mTextureCoords[0][v];
        uvs.insert(uvs.end(), {t.x, t.y});
      } else {
        uvs.insert(uvs.end(), {0.0, 0.0});
      }
    }
    all_normals &= am->mNormals != nullptr;
    all_colors &= am->mColors[0] != nullptr;
    all_uvs &= am->mTextureCoords[0] != nullptr;
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices < 3) continue;
      corners.clear();
      for (unsigned k = 0; k < face.mNumIndices; ++k) {
        if (face.mIndices[k] >= am->mNumVertices)
          throw FormatError(file, fmt::format("mesh {} face {} refers to vertex {} of {}", m, f, face.mIndices[k],
                                              am->mNumVertices));
        corners.push_back(static_cast<int32_t>(total + face.mIndices[k]));
      }
      AppendFan(corners, faces);
    }
    total += am->mNumVertices;
  }
  Mesh mesh;
  mesh.vertices = RowsFromFlat(vertices);
  mesh.faces = FacesFromFlat(faces);
  if (total > 0) {
    if (all_normals) mesh.normals = RowsFromFlat(normals);
    if (all_colors) mesh.colors = RowsFromFlat(colors);
    if (all_uvs) {
      mesh.uvs.resize(total, 2);
      std::memcpy(mesh.uvs.data(), uvs.data(), uvs.size() * sizeof(double));
    }
  }
  return mesh;
}

void CheckMeshImpl(const Mesh& mesh, const std::string& file, bool from_file) {
  auto value_error = [&](const std::string& problem, const std::string& hint) {
    if (from_file) throw FormatError(file, problem, hint);
    throw ValueError(file, problem, hint);
  };
  if (mesh.vertices.rows() == 0) throw FormatError(file, "mesh has no vertices", "the file holds no geometry");
  if (mesh.faces.rows() == 0)
    throw FormatError(file, "mesh has no faces (a point cloud?)", "ReadMesh needs a triangle or polygon mesh");
  const Eigen::Index nv = mesh.vertices.rows();
  auto check_rows = [&](Eigen::Index rows, const char* what) {
    if (rows != 0 && rows != nv)
      throw FormatError(file, fmt::format("{} has {} rows, the mesh has {} vertices", what, rows, nv),
                        "attributes must be per vertex");
  };
  check_rows(mesh.normals.rows(), "normals");
  check_rows(mesh.colors.rows(), "colors");
  check_rows(mesh.uvs.rows(), "uvs");
  for (Eigen::Index v = 0; v < nv; ++v)
    if (!mesh.vertices.row(v).allFinite()) {
      Eigen::Index bad = 0;
      for (Eigen::Index w = v; w < nv; ++w) bad += !mesh.vertices.row(w).allFinite();
      value_error(fmt::format("vertex {} is not finite ({}, {}, {}); {} non-finite vertices in all", v,
                                    mesh.vertices(v, 0), mesh.vertices(v, 1), mesh.vertices(v, 2), bad),
                        "the mesh contains NaN or infinite coordinates");
    }
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int32_t i = mesh.faces(f, k);
      if (i < 0 || i >= nv)
        value_error(fmt::format("face {} refers to vertex {}, the mesh has {} vertices", f, i, nv),
                          "face indices must be 0-based and below the vertex count");
    }
}

}  // namespace

BaseColorTexture ReadBaseColorTexture(const fs::path& path) {
  const std::string file = path.string();
  RequireFile(path, "mesh file");
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(file, 0u);
  if (!scene) throw FormatError(file, fmt::format("assimp cannot read the file: {}", importer.GetErrorString()));
  // The texture path of every material that polygon meshes use ("*N" names embedded image N).
  std::string path_used;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    if (am->mMaterialIndex >= scene->mNumMaterials) continue;
    const aiMaterial* material = scene->mMaterials[am->mMaterialIndex];
    aiString texture;
    if (material->GetTexture(aiTextureType_BASE_COLOR, 0, &texture) != AI_SUCCESS &&
        material->GetTexture(aiTextureType_DIFFUSE, 0, &texture) != AI_SUCCESS)
      continue;
    if (!path_used.empty() && path_used != texture.C_Str())
      throw FormatError(file, fmt::format("its meshes use different base-colour textures ('{}' and '{}')", path_used,
                                          texture.C_Str()),
                        "bake the textures into one image (one texture atlas per mesh file)");
    path_used = texture.C_Str();
  }
  BaseColorTexture out;
  if (path_used.empty()) return out;
  const aiTexture* embedded = scene->GetEmbeddedTexture(path_used.c_str());
  if (!embedded) {
    out.uri = path_used;
    return out;
  }
  if (embedded->mHeight != 0)
    throw FormatError(file, "its embedded base-colour texture is stored as raw texels, not as an encoded image",
                      "embed the texture as PNG or JPEG, or put it next to the mesh as texture.png");
  out.embedded_bytes.assign(reinterpret_cast<const char*>(embedded->pcData), embedded->mWidth);
  const std::string hint = Lower(embedded->achFormatHint);
  out.extension = hint == "jpeg" ? ".jpg" : "." + hint;
  return out;
}

Mesh ReadMesh(const fs::path& path) {
  const std::string file = path.string();
  const std::string ext = Lower(path.extension().string());
  Mesh mesh;
  if (ext == ".obj" || ext == ".ply" || ext == ".off") {
    std::string bytes = ReadFileBytes(path);
    if (bytes.empty()) throw FormatError(file, "the file is empty", "the file holds no mesh");
    if (ext == ".obj") mesh = ParseObj(bytes, file);
    else if (ext == ".ply") mesh = ParsePly(bytes, file);
    else mesh = ParseOff(bytes, file);
  } else if (ext == ".gltf" || ext == ".glb" || ext == ".fbx") {
    RequireFile(path, "mesh file");
    if (fs::file_size(path) == 0) throw FormatError(file, "the file is empty", "the file holds no mesh");
    mesh = ReadWithAssimp(path, file);
  } else {
    throw FormatError(file, fmt::format("unknown mesh extension '{}'", path.extension().string()),
                      "supported: .obj .ply .off .gltf .glb .fbx");
  }
  // Fans of large polygons (OBJ, PLY, OFF) may hold more triangles than the header's faces.
  CheckMeshCounts(static_cast<uint64_t>(mesh.vertices.rows()), static_cast<uint64_t>(mesh.faces.rows()), file);
  CheckMeshImpl(mesh, file, /*from_file=*/true);
  return mesh;
}

void WritePly(const fs::path& path, const Mesh& mesh, bool double_precision) {
  CheckMesh(mesh, path.string());
  const Eigen::Index nv = mesh.vertices.rows(), nf = mesh.faces.rows();
  const bool normals = mesh.normals.rows() == nv, colors = mesh.colors.rows() == nv, uvs = mesh.uvs.rows() == nv;
  std::string header = "ply\nformat binary_little_endian 1.0\ncomment written by paw4d\n";
  header += fmt::format("element vertex {}\n", nv);
  const char* ft = double_precision ? "double" : "float";
  header += fmt::format("property {0} x\nproperty {0} y\nproperty {0} z\n", ft);
  if (normals) header += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colors) header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (uvs) header += "property float s\nproperty float t\n";
  header += fmt::format("element face {}\nproperty list uchar int vertex_indices\nend_header\n", nf);
  const size_t vertex_size =
      (double_precision ? 24 : 12) + (normals ? 12 : 0) + (colors ? 3 : 0) + (uvs ? 8 : 0);
  std::string out;
  out.resize(header.size() + vertex_size * nv + 13 * nf);
  std::memcpy(out.data(), header.data(), header.size());
  char* p = out.data() + header.size();
  auto put_float = [&p](double v) {
    float f = static_cast<float>(v);
    std::memcpy(p, &f, 4);
    p += 4;
  };
  for (Eigen::Index v = 0; v < nv; ++v) {
    if (double_precision) {
      std::memcpy(p, mesh.vertices.row(v).data(), 24);
      p += 24;
    } else {
      for (int k = 0; k < 3; ++k) put_float(mesh.vertices(v, k));
    }
    if (normals)
      for (int k = 0; k < 3; ++k) put_float(mesh.normals(v, k));
    if (colors)
      for (int k = 0; k < 3; ++k) {
        double c = mesh.colors(v, k);
        c = std::isfinite(c) ? std::clamp(c, 0.0, 1.0) : 0.0;
        *p++ = static_cast<char>(static_cast<unsigned char>(std::lround(c * 255.0)));
      }
    if (uvs)
      for (int k = 0; k < 2; ++k) put_float(mesh.uvs(v, k));
  }
  for (Eigen::Index f = 0; f < nf; ++f) {
    *p++ = 3;
    std::memcpy(p, mesh.faces.row(f).data(), 12);
    p += 12;
  }
  PAW4D_CHECK(p == out.data() + out.size(), "PLY size mismatch");
  WriteFileAtomic(path, out);
}

void WriteObj(const fs::path& path, const Mesh& mesh) {
  CheckMesh(mesh, path.string());
  const Eigen::Index nv = mesh.vertices.rows(), nf = mesh.faces.rows();
  const bool normals = mesh.normals.rows() == nv, colors = mesh.colors.rows() == nv, uvs = mesh.uvs.rows() == nv;
  fmt::memory_buffer out;
  fmt::format_to(std::back_inserter(out), "# written by paw4d: {} vertices, {} faces\n", nv, nf);
  // fmt's "{}" writes the shortest representation that reads back to the same double, with the
  // classic locale.
  for (Eigen::Index v = 0; v < nv; ++v) {
    if (colors)
      fmt::format_to(std::back_inserter(out), "v {} {} {} {} {} {}\n", mesh.vertices(v, 0), mesh.vertices(v, 1),
                     mesh.vertices(v, 2), mesh.colors(v, 0), mesh.colors(v, 1), mesh.colors(v, 2));
    else
      fmt::format_to(std::back_inserter(out), "v {} {} {}\n", mesh.vertices(v, 0), mesh.vertices(v, 1),
                     mesh.vertices(v, 2));
  }
  if (uvs)
    for (Eigen::Index v = 0; v < nv; ++v)
      fmt::format_to(std::back_inserter(out), "vt {} {}\n", mesh.uvs(v, 0), mesh.uvs(v, 1));
  if (normals)
    for (Eigen::Index v = 0; v < nv; ++v)
      fmt::format_to(std::back_inserter(out), "vn {} {} {}\n", mesh.normals(v, 0), mesh.normals(v, 1),
                     mesh.normals(v, 2));
  for (Eigen::Index f = 0; f < nf; ++f) {
    int a = mesh.faces(f, 0) + 1, b = mesh.faces(f, 1) + 1, c = mesh.faces(f, 2) + 1;
    if (uvs && normals) fmt::format_to(std::back_inserter(out), "f {0}/{0}/{0} {1}/{1}/{1} {2}/{2}/{2}\n", a, b, c);
    else if (uvs) fmt::format_to(std::back_inserter(out), "f {0}/{0} {1}/{1} {2}/{2}\n", a, b, c);
    else if (normals) fmt::format_to(std::back_inserter(out), "f {0}//{0} {1}//{1} {2}//{2}\n", a, b, c);
    else fmt::format_to(std::back_inserter(out), "f {} {} {}\n", a, b, c);
  }
  WriteFileAtomic(path, std::string_view(out.data(), out.size()));
}

void WriteMesh(const fs::path& path, const Mesh& mesh) {
  const std::string ext = Lower(path.extension().string());
  if (ext == ".ply") WritePly(path, mesh);
  else if (ext == ".obj") WriteObj(path, mesh);
  else throw ValueError(path.string(), fmt::format("cannot write meshes with extension '{}'", path.extension().string()),
                        "use .ply or .obj");
}

std::string MeshReport::Summary() const {
  return fmt::format(
      "{} vertices, {} faces; {} non-finite vertices, {} bad indices, {} degenerate faces, {} boundary edges, "
      "{} non-manifold edges; {}",
      num_vertices, num_faces, non_finite_vertices, bad_indices, degenerate_faces, boundary_edges,
      non_manifold_edges, watertight() ? "watertight" : "not watertight");
}

MeshReport ValidateMesh(const Mesh& mesh) {
  MeshReport report;
  const Eigen::Index nv = mesh.vertices.rows(), nf = mesh.faces.rows();
  report.num_vertices = static_cast<int>(nv);
  report.num_faces = static_cast<int>(nf);
  for (Eigen::Index v = 0; v < nv; ++v) report.non_finite_vertices += !mesh.vertices.row(v).allFinite();
  std::vector<uint64_t> edges;
  edges.reserve(static_cast<size_t>(3 * nf));
  for (Eigen::Index f = 0; f < nf; ++f) {
    const int32_t i[3] = {mesh.faces(f, 0), mesh.faces(f, 1), mesh.faces(f, 2)};
    bool valid = true;
    for (int k = 0; k < 3; ++k) valid &= i[k] >= 0 && i[k] < nv;
    if (!valid) {
      ++report.bad_indices;
      continue;
    }
    if (i[0] == i[1] || i[1] == i[2] || i[0] == i[2]) {
      ++report.degenerate_faces;  // repeated index: not counted in the edge statistics
      continue;
    }
    const Vec3d a = mesh.vertices.row(i[0]), b = mesh.vertices.row(i[1]), c = mesh.vertices.row(i[2]);
    const double longest = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    const double area2 = (b - a).cross(c - a).norm();
    // Zero area (faces with a non-finite corner are counted in non_finite_vertices only).
    if (a.allFinite() && b.allFinite() && c.allFinite() && !(area2 > 1e-12 * longest)) ++report.degenerate_faces;
    for (int k = 0; k < 3; ++k) {
      uint32_t p = static_cast<uint32_t>(i[k]), q = static_cast<uint32_t>(i[(k + 1) % 3]);
      if (p > q) std::swap(p, q);
      edges.push_back((static_cast<uint64_t>(p) << 32) | q);
    }
  }
  std::sort(edges.begin(), edges.end());
  for (size_t s = 0; s < edges.size();) {
    size_t e = s;
    while (e < edges.size() && edges[e] == edges[s]) ++e;
    size_t uses = e - s;
    if (uses == 1) ++report.boundary_edges;
    else if (uses > 2) ++report.non_manifold_edges;
    s = e;
  }
  return report;
}

void CheckMesh(const Mesh& mesh, const std::string& file) { CheckMeshImpl(mesh, file, /*from_file=*/false); }

MatX3d ComputeVertexNormals(const MatX3d& vertices, const MatX3i& faces) {
  const Eigen::Index nv = vertices.rows();
  MatX3d normals = MatX3d::Zero(nv, 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const int32_t i0 = faces(f, 0), i1 = faces(f, 1), i2 = faces(f, 2);
    PAW4D_CHECK_VALUE(i0 >= 0 && i0 < nv && i1 >= 0 && i1 < nv && i2 >= 0 && i2 < nv,
                      "face {} refers to a vertex outside [0, {})", f, nv);
    const Vec3d a = vertices.row(i0), b = vertices.row(i1), c = vertices.row(i2);
    const Vec3d n = (b - a).cross(c - a);  // length = 2 × area: area weighting
    normals.row(i0) += n;
    normals.row(i1) += n;
    normals.row(i2) += n;
  }
  for (Eigen::Index v = 0; v < nv; ++v) {
    const double len = normals.row(v).norm();
    if (len > 0 && std::isfinite(len)) normals.row(v) /= len;
    else normals.row(v).setZero();
  }
  return normals;
}

}  // namespace paw4d
