#include "core/npy.h"
#include "core/npz_members.h"

#include <zip.h>

#include <Imath/half.h>

#include <cmath>
#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <variant>

#include <fmt/format.h>

#include "core/errors.h"
#include "core/limits.h"

namespace paw4d {
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr std::size_t kMagicSize = 6;
constexpr const char* kNpyHint = "write it with numpy.save (C order, little-endian, a plain numeric dtype)";

// ---------------------------------------------------------------------------------------------
// Header: a Python dict literal, e.g. {'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }
// Only the subset numpy writes is parsed: strings, True/False, tuples of integers; a list
// (structured dtype) is recognised so that it can be refused clearly.

struct ListValue {};  // a '[...]' value (structured dtype descr), content skipped
using HeaderValue = std::variant<std::string, bool, std::vector<int64_t>, ListValue>;

class HeaderParser {
 public:
  HeaderParser(std::string_view text, const std::string& context) : text_(text), context_(context) {}

  std::map<std::string, HeaderValue> ParseDict() {
    std::map<std::string, HeaderValue> dict;
    SkipSpace();
    Expect('{');
    while (true) {
      SkipSpace();
      if (Peek() == '}') {
        ++pos_;
        break;
      }
      std::string key = ParseString();
      SkipSpace();
      Expect(':');
      SkipSpace();
      dict[key] = ParseValue();
      SkipSpace();
      if (Peek() == ',') {
        ++pos_;
        continue;
      }
      SkipSpace();
      Expect('}');
      break;
    }
    SkipSpace();
    if (pos_ != text_.size()) Fail(fmt::format("unexpected text after the header dict at byte {}", pos_));
    return dict;
  }

 private:
  [[noreturn]] void Fail(const std::string& problem) const {
    throw FormatError(context_, "bad .npy header: " + problem + fmt::format(" in \"{}\"", text_), kNpyHint);
  }
  char Peek() const { return pos_ < text_.size() ? text_[pos_] : '\0'; }
  void SkipSpace() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t' || text_[pos_] == '\n' ||
                                   text_[pos_] == '\r'))
      ++pos_;
  }
  void Expect(char c) {
    if (Peek() != c) Fail(fmt::format("expected '{}' at byte {}", c, pos_));
    ++pos_;
  }
  std::string ParseString() {
    char quote = Peek();
    if (quote != '\'' && quote != '"') Fail(fmt::format("expected a quoted string at byte {}", pos_));
    ++pos_;
    std::string out;
    while (pos_ < text_.size() && text_[pos_] != quote) {
      if (text_[pos_] == '\\') Fail("escaped characters are not supported");
      out += text_[pos_++];
    }
    Expect(quote);
    return out;
  }
  HeaderValue ParseValue() {
    char c = Peek();
    if (c == '\'' || c == '"') return ParseString();
    if (c == '(') return ParseTuple();
    if (c == '[') {
      int depth = 0;
      do {
        if (Peek() == '[') ++depth;
        if (Peek() == ']') --depth;
        if (pos_ >= text_.size()) Fail("unterminated list");
        ++pos_;
      } while (depth > 0);
      return ListValue{};
    }
    if (text_.substr(pos_, 4) == "True") {
      pos_ += 4;
      return true;
    }
    if (text_.substr(pos_, 5) == "False") {
      pos_ += 5;
      return false;
    }
    Fail(fmt::format("unsupported value at byte {}", pos_));
  }
  std::vector<int64_t> ParseTuple() {
    Expect('(');
    std::vector<int64_t> values;
    while (true) {
      SkipSpace();
      if (Peek() == ')') {
        ++pos_;
        return values;
      }
      if (Peek() < '0' || Peek() > '9') Fail(fmt::format("expected a non-negative integer at byte {}", pos_));
      int64_t v = 0;
      while (Peek() >= '0' && Peek() <= '9') {
        int digit = Peek() - '0';
        if (v > (std::numeric_limits<int64_t>::max() - digit) / 10) Fail("dimension too large");
        v = v * 10 + digit;
        ++pos_;
      }
      if (Peek() == 'L') ++pos_;  // Python 2 longs
      values.push_back(v);
      SkipSpace();
      if (Peek() == ',') {
        ++pos_;
        continue;
      }
      SkipSpace();
      Expect(')');
      return values;
    }
  }

  std::string_view text_;
  const std::string& context_;
  std::size_t pos_ = 0;
};

std::optional<DType> DTypeFromDescr(const std::string& descr) {
  static const std::pair<const char*, DType> kKnown[] = {
      {"<f4", DType::kFloat32}, {"<f8", DType::kFloat64}, {"<i4", DType::kInt32}, {"<i8", DType::kInt64},
      {"|u1", DType::kUInt8},   {"<u1", DType::kUInt8},   {"=u1", DType::kUInt8}, {"|b1", DType::kBool},
      {"<b1", DType::kBool},    {"=b1", DType::kBool},    {"<f2", DType::kFloat16}};
  for (const auto& [name, dtype] : kKnown)
    if (descr == name) return dtype;
  return std::nullopt;
}

// Product of the dimensions, or nullopt on overflow (limit: int64).
std::optional<int64_t> CheckedProduct(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (int64_t d : shape) {
    if (d < 0) return std::nullopt;
    if (d != 0 && n > std::numeric_limits<int64_t>::max() / d) return std::nullopt;
    n *= d;
  }
  return n;
}

std::string ShapeString(const std::vector<int64_t>& shape) {
  if (shape.size() == 1) return fmt::format("({},)", shape[0]);
  return fmt::format("({})", fmt::join(shape, ", "));
}

template <typename T>
T LoadLe(const uint8_t* p) {
  // The toolkit only runs on little-endian machines (x86-64, aarch64).
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}
template <typename T>
void StoreLe(uint8_t* p, T v) {
  std::memcpy(p, &v, sizeof(T));
}

void CheckShape(const std::vector<int64_t>& shape, std::size_t count, const char* what) {
  auto n = CheckedProduct(shape);
  if (!n) throw ValueError("", fmt::format("{}: invalid shape {}", what, ShapeString(shape)));
  if (static_cast<uint64_t>(*n) != count)
    throw ValueError("", fmt::format("{}: shape {} holds {} elements, {} values given", what, ShapeString(shape), *n,
                                     count));
}

// Stores one value into element k of a new array's bytes, checking that it fits.
void StoreDouble(NpyArray& a, int64_t k, double v) {
  uint8_t* p = a.bytes.data() + k * DTypeSize(a.dtype);
  auto integral_in = [&](double lo, double hi) {
    if (!(v == std::floor(v) && v >= lo && v <= hi))
      throw ValueError("", fmt::format("value {} at index {} does not fit dtype {}", v, k, DTypeDescr(a.dtype)));
  };
  switch (a.dtype) {
    case DType::kFloat64: StoreLe<double>(p, v); break;
    case DType::kFloat32: StoreLe<float>(p, static_cast<float>(v)); break;
    case DType::kFloat16: StoreLe<uint16_t>(p, imath_float_to_half(static_cast<float>(v))); break;
    case DType::kInt32: integral_in(-2147483648.0, 2147483647.0); StoreLe<int32_t>(p, static_cast<int32_t>(v)); break;
    // 2^63 is not representable as int64: the upper bound is exclusive.
    case DType::kInt64:
      integral_in(-9223372036854775808.0, 9223372036854774784.0);
      StoreLe<int64_t>(p, static_cast<int64_t>(v));
      break;
    case DType::kUInt8: integral_in(0, 255); p[0] = static_cast<uint8_t>(v); break;
    case DType::kBool: integral_in(0, 1); p[0] = static_cast<uint8_t>(v); break;
  }
}

void StoreInt64(NpyArray& a, int64_t k, int64_t v) {
  uint8_t* p = a.bytes.data() + k * DTypeSize(a.dtype);
  auto in_range = [&](int64_t lo, int64_t hi) {
    if (v < lo || v > hi)
      throw ValueError("", fmt::format("value {} at index {} does not fit dtype {}", v, k, DTypeDescr(a.dtype)));
  };
  switch (a.dtype) {
    case DType::kFloat64: StoreLe<double>(p, static_cast<double>(v)); break;
    case DType::kFloat32: StoreLe<float>(p, static_cast<float>(v)); break;
    case DType::kFloat16: StoreLe<uint16_t>(p, imath_float_to_half(static_cast<float>(v))); break;
    case DType::kInt32:
      in_range(std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::max());
      StoreLe<int32_t>(p, static_cast<int32_t>(v));
      break;
    case DType::kInt64: StoreLe<int64_t>(p, v); break;
    case DType::kUInt8: in_range(0, 255); p[0] = static_cast<uint8_t>(v); break;
    case DType::kBool: in_range(0, 1); p[0] = static_cast<uint8_t>(v); break;
  }
}

NpyArray NewArray(DType dtype, std::vector<int64_t> shape) {
  NpyArray a;
  a.dtype = dtype;
  a.shape = std::move(shape);
  a.bytes.assign(static_cast<std::size_t>(a.size()) * DTypeSize(dtype), 0);
  return a;
}

std::string ZipErrorString(int code) {
  zip_error_t error;
  zip_error_init_with_code(&error, code);
  std::string text = zip_error_strerror(&error);
  zip_error_fini(&error);
  return text;
}

}  // namespace

const char* DTypeDescr(DType dtype) {
  switch (dtype) {
    case DType::kFloat32: return "<f4";
    case DType::kFloat64: return "<f8";
    case DType::kInt32: return "<i4";
    case DType::kInt64: return "<i8";
    case DType::kUInt8: return "|u1";
    case DType::kBool: return "|b1";
    case DType::kFloat16: return "<f2";
  }
  return "?";
}

int DTypeSize(DType dtype) {
  switch (dtype) {
    case DType::kFloat32: return 4;
    case DType::kFloat64: return 8;
    case DType::kInt32: return 4;
    case DType::kInt64: return 8;
    case DType::kUInt8: return 1;
    case DType::kBool: return 1;
    case DType::kFloat16: return 2;
  }
  return 0;
}

int64_t NpyArray::size() const {
  auto n = CheckedProduct(shape);
  PAW4D_CHECK(n.has_value(), "invalid npy shape {}", ShapeString(shape));
  return *n;
}

namespace {
// out[k] = convert(element k) for the array's element type T (one loop per dtype, no switch per
// element: feature maps reach 10^8 elements).
template <typename T, typename Out, typename F>
void ConvertAll(const std::vector<uint8_t>& bytes, std::vector<Out>& out, F convert) {
  const uint8_t* p = bytes.data();
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = convert(LoadLe<T>(p + sizeof(T) * k), k);
}
}  // namespace

std::vector<double> NpyArray::ToDoubles() const {
  const int64_t n = size();
  PAW4D_CHECK(bytes.size() == static_cast<std::size_t>(n) * DTypeSize(dtype), "npy byte count {} != {}×{}",
              bytes.size(), n, DTypeSize(dtype));
  std::vector<double> out(n);
  auto same = [](auto v, std::size_t) { return static_cast<double>(v); };
  switch (dtype) {
    case DType::kFloat64: ConvertAll<double>(bytes, out, same); break;
    case DType::kFloat32: ConvertAll<float>(bytes, out, same); break;
    case DType::kFloat16:
      ConvertAll<uint16_t>(bytes, out, [](uint16_t h, std::size_t) { return double{imath_half_to_float(h)}; });
      break;
    case DType::kInt32: ConvertAll<int32_t>(bytes, out, same); break;
    case DType::kInt64: ConvertAll<int64_t>(bytes, out, same); break;
    case DType::kUInt8: ConvertAll<uint8_t>(bytes, out, same); break;
    case DType::kBool: ConvertAll<uint8_t>(bytes, out, [](uint8_t b, std::size_t) { return b != 0 ? 1.0 : 0.0; }); break;
  }
  return out;
}

std::vector<int64_t> NpyArray::ToInt64() const {
  const int64_t n = size();
  PAW4D_CHECK(bytes.size() == static_cast<std::size_t>(n) * DTypeSize(dtype), "npy byte count {} != {}×{}",
              bytes.size(), n, DTypeSize(dtype));
  std::vector<int64_t> out(n);
  auto from_float = [&](double v, std::size_t k) {
    if (!(v == std::floor(v) && v >= -9223372036854775808.0 && v < 9223372036854775808.0))
      throw ValueError("", fmt::format("element {} is {}, not an integer (dtype {})", k, v, DTypeDescr(dtype)),
                       "store integer data with an integer dtype");
    return static_cast<int64_t>(v);
  };
  auto same = [](auto v, std::size_t) { return static_cast<int64_t>(v); };
  switch (dtype) {
    case DType::kFloat64: ConvertAll<double>(bytes, out, from_float); break;
    case DType::kFloat32: ConvertAll<float>(bytes, out, from_float); break;
    case DType::kFloat16:
      ConvertAll<uint16_t>(bytes, out, [&](uint16_t h, std::size_t k) { return from_float(imath_half_to_float(h), k); });
      break;
    case DType::kInt32: ConvertAll<int32_t>(bytes, out, same); break;
    case DType::kInt64: ConvertAll<int64_t>(bytes, out, same); break;
    case DType::kUInt8: ConvertAll<uint8_t>(bytes, out, same); break;
    case DType::kBool: ConvertAll<uint8_t>(bytes, out, [](uint8_t b, std::size_t) { return int64_t{b != 0}; }); break;
  }
  return out;
}

NpyArray NpyArray::FromDoubles(const std::vector<double>& values, std::vector<int64_t> shape, DType dtype) {
  CheckShape(shape, values.size(), "NpyArray::FromDoubles");
  NpyArray a = NewArray(dtype, std::move(shape));
  for (std::size_t k = 0; k < values.size(); ++k) StoreDouble(a, static_cast<int64_t>(k), values[k]);
  return a;
}

NpyArray NpyArray::FromInt64(const std::vector<int64_t>& values, std::vector<int64_t> shape, DType dtype) {
  CheckShape(shape, values.size(), "NpyArray::FromInt64");
  NpyArray a = NewArray(dtype, std::move(shape));
  for (std::size_t k = 0; k < values.size(); ++k) StoreInt64(a, static_cast<int64_t>(k), values[k]);
  return a;
}

NpyArray NpyArray::FromMatrix(const MatXd& m, DType dtype) {
  NpyArray a = NewArray(dtype, {static_cast<int64_t>(m.rows()), static_cast<int64_t>(m.cols())});
  for (Eigen::Index k = 0; k < m.size(); ++k) StoreDouble(a, k, m.data()[k]);  // row-major
  return a;
}

NpyArray NpyArray::FromMatrix(const MatX3d& m, DType dtype) {
  NpyArray a = NewArray(dtype, {static_cast<int64_t>(m.rows()), 3});
  for (Eigen::Index k = 0; k < m.size(); ++k) StoreDouble(a, k, m.data()[k]);  // row-major
  return a;
}

NpyArray NpyArray::FromMatrix(const MatX3i& m) {
  NpyArray a = NewArray(DType::kInt32, {static_cast<int64_t>(m.rows()), 3});
  std::memcpy(a.bytes.data(), m.data(), a.bytes.size());
  return a;
}

MatXd NpyArray::ToMatrix(const std::string& context) const {
  if (ndim() != 2)
    throw FormatError(context, fmt::format("expected a 2-D array, found shape {}", ShapeString(shape)),
                      "reshape the array to (rows, columns)");
  std::vector<double> values = ToDoubles();
  MatXd m(shape[0], shape[1]);
  if (!values.empty()) std::memcpy(m.data(), values.data(), values.size() * sizeof(double));
  return m;
}

// ---------------------------------------------------------------------------------------------

namespace {

// Validates magic, version and header length in the first bytes of a .npy stream of
// `total_size` bytes; returns the offset of the data. `prefix` holds at least
// min(total_size, 12) bytes.
uint64_t NpyDataStart(std::string_view prefix, uint64_t total_size, const std::string& context) {
  if (total_size < kMagicSize || std::memcmp(prefix.data(), kMagic, kMagicSize) != 0)
    throw FormatError(context, "not a .npy file (missing the \\x93NUMPY magic)", kNpyHint);
  if (total_size < 8) throw FormatError(context, "truncated .npy header (no version)", kNpyHint);
  const int major = static_cast<unsigned char>(prefix[6]);
  const int minor = static_cast<unsigned char>(prefix[7]);
  std::size_t length_bytes = 0;
  if (major == 1 && minor == 0) {
    length_bytes = 2;
  } else if ((major == 2 || major == 3) && minor == 0) {
    length_bytes = 4;
  } else {
    throw FormatError(context, fmt::format(".npy format version {}.{} is not supported (reads 1.0, 2.0, 3.0)",
                                           major, minor),
                      kNpyHint);
  }
  if (total_size < 8 + length_bytes)
    throw FormatError(context, "truncated .npy header (no header length)", kNpyHint);
  uint64_t header_length = 0;
  for (std::size_t i = 0; i < length_bytes; ++i)
    header_length |= static_cast<uint64_t>(static_cast<unsigned char>(prefix[8 + i])) << (8 * i);
  const uint64_t data_start = 8 + length_bytes + header_length;
  if (data_start > total_size)
    throw FormatError(context,
                      fmt::format("truncated .npy header: header says {} bytes, file has {}", header_length,
                                  total_size - 8 - length_bytes),
                      kNpyHint);
  return data_start;
}

// Parses the header of a .npy stream of `total_size` bytes whose first bytes (at least up to the
// data) are `prefix`, and checks that the data size matches the shape exactly. Returns the array
// without its bytes; `*data_start` receives the data offset.
NpyArray ParseNpyHeader(std::string_view prefix, uint64_t total_size, const std::string& context,
                        uint64_t* data_start_out) {
  const uint64_t data_start = NpyDataStart(prefix, total_size, context);
  PAW4D_CHECK(prefix.size() >= data_start, "npy prefix of {} bytes ends before the data at {}", prefix.size(),
              data_start);
  const std::size_t header_begin = prefix[6] == 1 ? 10 : 12;
  std::string_view header = prefix.substr(header_begin, data_start - header_begin);
  auto dict = HeaderParser(header, context).ParseDict();

  auto get = [&](const char* key) -> const HeaderValue& {
    auto it = dict.find(key);
    if (it == dict.end()) throw FormatError(context, fmt::format("the .npy header has no '{}'", key), kNpyHint);
    return it->second;
  };
  const HeaderValue& descr_value = get("descr");
  if (std::holds_alternative<ListValue>(descr_value))
    throw FormatError(context, "structured dtypes (record arrays) are not supported", kNpyHint);
  if (!std::holds_alternative<std::string>(descr_value))
    throw FormatError(context, "the .npy header's 'descr' is not a string", kNpyHint);
  const std::string& descr = std::get<std::string>(descr_value);
  auto dtype = DTypeFromDescr(descr);
  if (!dtype) {
    std::string why = "unsupported dtype";
    if (!descr.empty() && descr[0] == '>') why = "big-endian data is not supported";
    if (descr.find('O') != std::string::npos) why = "object arrays (pickled Python objects) are not supported";
    throw FormatError(context,
                      fmt::format("{}: '{}' (reads <f2 <f4 <f8 <i4 <i8 |u1 |b1)", why, descr),
                      "convert with arr.astype('<f4') (or another supported dtype) before numpy.save");
  }
  const HeaderValue& fortran = get("fortran_order");
  if (!std::holds_alternative<bool>(fortran))
    throw FormatError(context, "the .npy header's 'fortran_order' is not True/False", kNpyHint);
  if (std::get<bool>(fortran))
    throw FormatError(context, "Fortran-order arrays are not supported",
                      "save numpy.ascontiguousarray(arr) instead");
  const HeaderValue& shape_value = get("shape");
  if (!std::holds_alternative<std::vector<int64_t>>(shape_value))
    throw FormatError(context, "the .npy header's 'shape' is not a tuple of integers", kNpyHint);

  NpyArray array;
  array.dtype = *dtype;
  array.shape = std::get<std::vector<int64_t>>(shape_value);
  auto count = CheckedProduct(array.shape);
  const uint64_t available = total_size - data_start;
  const uint64_t item = DTypeSize(array.dtype);
  if (!count || static_cast<uint64_t>(*count) > std::numeric_limits<uint64_t>::max() / item)
    throw FormatError(context, fmt::format("shape {} is too large", ShapeString(array.shape)), kNpyHint);
  const uint64_t expected = static_cast<uint64_t>(*count) * item;
  if (expected != available)
    throw FormatError(context,
                      fmt::format("shape {} of {} needs {} data bytes, file has {}", ShapeString(array.shape), descr,
                                  expected, available),
                      available < expected ? "the file is truncated" : "the file has trailing bytes");
  CheckCeiling(Ceiling::kNpyBytes, expected, context, fmt::format("array data of shape {}", ShapeString(array.shape)),
               "bytes");
  *data_start_out = data_start;
  return array;
}

}  // namespace

NpyArray ParseNpy(const std::string& bytes, const std::string& context) {
  uint64_t data_start = 0;
  NpyArray array = ParseNpyHeader(bytes, bytes.size(), context, &data_start);
  array.bytes.assign(bytes.begin() + static_cast<std::ptrdiff_t>(data_start), bytes.end());
  return array;
}

std::string SerializeNpy(const NpyArray& array) {
  auto count = CheckedProduct(array.shape);
  if (!count) throw ValueError("", fmt::format("cannot write an array of shape {}", ShapeString(array.shape)));
  PAW4D_CHECK(array.bytes.size() == static_cast<uint64_t>(*count) * DTypeSize(array.dtype),
              "npy array has {} bytes for shape {} of {}", array.bytes.size(), ShapeString(array.shape),
              DTypeDescr(array.dtype));
  std::string dict = fmt::format("{{'descr': '{}', 'fortran_order': False, 'shape': {}, }}", DTypeDescr(array.dtype),
                                 ShapeString(array.shape));
  // numpy pads magic + version + length + dict + '\n' with spaces to a multiple of 64 bytes.
  // Version 1.0 stores the header length in 2 bytes; longer headers (huge ndim) need 2.0.
  auto padded_size = [&](std::size_t prefix_size) { return (prefix_size + dict.size() + 1 + 63) / 64 * 64; };
  std::size_t prefix = kMagicSize + 2 + 2;
  int major = 1;
  if (padded_size(prefix) - prefix > 65535) {
    prefix = kMagicSize + 2 + 4;
    major = 2;
  }
  std::size_t total = prefix + dict.size() + 1;
  std::size_t padded = padded_size(prefix);
  std::string header = dict + std::string(padded - total, ' ') + "\n";
  std::string out(kMagic, kMagicSize);
  out += static_cast<char>(major);
  out += '\0';
  const std::size_t header_length = header.size();
  for (std::size_t i = 0; i < prefix - kMagicSize - 2; ++i) out += static_cast<char>((header_length >> (8 * i)) & 0xff);
  out += header;
  out.append(reinterpret_cast<const char*>(array.bytes.data()), array.bytes.size());
  return out;
}

NpyArray ReadNpy(const fs::path& path) {
  // Header first, then the data straight into the array: no second copy of large arrays.
  const std::string file = path.string();
  RequireFile(path, ".npy file");
  std::error_code ec;
  const uint64_t size = fs::file_size(path, ec);
  if (ec) throw IoError(file, "cannot read the file size: " + ec.message());
  const uint64_t data_start = NpyDataStart(ReadFileRange(path, 0, std::min<uint64_t>(size, 12)), size, file);
  uint64_t checked_start = 0;
  NpyArray array = ParseNpyHeader(ReadFileRange(path, 0, data_start), size, file, &checked_start);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(file, "cannot open for reading");
  in.seekg(static_cast<std::streamoff>(data_start));
  array.bytes.resize(size - data_start);
  in.read(reinterpret_cast<char*>(array.bytes.data()), static_cast<std::streamsize>(array.bytes.size()));
  if (static_cast<uint64_t>(in.gcount()) != array.bytes.size())
    throw IoError(file, "read failed (the file changed while being read?)");
  return array;
}

void WriteNpy(const fs::path& path, const NpyArray& array) { WriteFileAtomic(path, SerializeNpy(array)); }

// ---------------------------------------------------------------------------------------------
// .npz

NpzArchive ReadNpz(const fs::path& path) { return ReadNpzMembers(path, {}); }

NpzArchive ReadNpzMembers(const fs::path& path, const std::set<std::string>& keys) {
  const std::string file = path.string();
  RequireFile(path, ".npz file");
  int error_code = 0;
  zip_t* raw = zip_open(file.c_str(), ZIP_RDONLY, &error_code);
  if (!raw)
    throw FormatError(file, "cannot open as a zip archive (.npz): " + ZipErrorString(error_code),
                      "the file is truncated or not an .npz; write it with numpy.savez or numpy.savez_compressed");
  std::unique_ptr<zip_t, decltype(&zip_discard)> archive(raw, &zip_discard);
  std::error_code ec;
  const uint64_t file_size = fs::file_size(path, ec);

  NpzArchive out;
  const zip_int64_t n = zip_get_num_entries(archive.get(), 0);
  for (zip_int64_t i = 0; i < n; ++i) {
    zip_stat_t st;
    zip_stat_init(&st);
    if (zip_stat_index(archive.get(), i, 0, &st) != 0)
      throw FormatError(file, fmt::format("cannot read zip entry {}: {}", i, zip_strerror(archive.get())));
    std::string name = (st.valid & ZIP_STAT_NAME) ? st.name : "";
    if (!name.empty() && name.back() == '/') continue;  // a folder entry
    if (name.size() < 5 || name.compare(name.size() - 4, 4, ".npy") != 0)
      throw FormatError(file, fmt::format("member '{}' is not a .npy array", name),
                        "an .npz holds only '<name>.npy' members");
    std::string key = name.substr(0, name.size() - 4);
    if (!keys.empty() && !keys.count(key)) continue;  // not wanted: neither read nor parsed
    const std::string context = file + ":" + name;
    if (!(st.valid & ZIP_STAT_SIZE)) throw FormatError(context, "zip entry without a size");
    // Refuse a declared size that no deflate stream of this file can produce (zip bomb or
    // corrupt directory) before allocating it. Deflate's maximum ratio is about 1032:1. The
    // directory's compressed size is not trusted beyond the file's size (libFuzzer found a
    // 3 KB file whose entry declared 4 GB of both).
    const uint64_t declared_compressed = (st.valid & ZIP_STAT_COMP_SIZE) ? st.comp_size : file_size;
    const uint64_t compressed = std::min(declared_compressed, file_size);
    if (st.size > compressed * 1100 + 65536 || st.size > (uint64_t{1} << 40))
      throw FormatError(context, fmt::format("declared size {} bytes is impossible for {} compressed bytes", st.size,
                                             compressed),
                        "the archive is corrupt");
    CheckCeiling(Ceiling::kNpyBytes, st.size, context, "declared member size", "bytes");
    std::unique_ptr<zip_file_t, decltype(&zip_fclose)> member(zip_fopen_index(archive.get(), i, 0), &zip_fclose);
    if (!member)
      throw FormatError(context, fmt::format("cannot open zip member: {}", zip_strerror(archive.get())),
                        "members must be stored or deflated, unencrypted");
    std::string bytes(st.size, '\0');
    uint64_t done = 0;
    while (done < st.size) {
      zip_int64_t got = zip_fread(member.get(), bytes.data() + done, st.size - done);
      if (got < 0)
        throw FormatError(context, fmt::format("cannot read zip member: {}", zip_file_strerror(member.get())),
                          "the archive is corrupt or truncated");
      if (got == 0) break;
      done += static_cast<uint64_t>(got);
    }
    if (done != st.size)
      throw FormatError(context, fmt::format("zip member ends after {} of {} bytes", done, st.size),
                        "the archive is corrupt or truncated");
    if (out.count(key)) throw FormatError(file, fmt::format("member '{}' appears twice", name));
    out.emplace(key, ParseNpy(bytes, context));
  }
  return out;
}

void WriteNpz(const fs::path& path, const NpzArchive& archive, bool compress) {
  const std::string file = path.string();
  for (const auto& [name, array] : archive)
    if (name.empty()) throw ValueError(file, "an .npz member needs a non-empty name");
  // Serialise first: libzip reads the buffers when the archive is closed.
  std::vector<std::pair<std::string, std::string>> members;
  members.reserve(archive.size());
  for (const auto& [name, array] : archive) members.emplace_back(name + ".npy", SerializeNpy(array));

  if (members.empty()) {
    // libzip deletes an archive without entries; numpy writes the 22-byte empty zip.
    std::string eocd("PK\x05\x06", 4);
    eocd += std::string(18, '\0');
    WriteFileAtomic(path, eocd);
    return;
  }
  WriteAtomicWith(path, [&](const fs::path& tmp) {
    int error_code = 0;
    zip_t* za = zip_open(tmp.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error_code);
    if (!za) throw IoError(tmp.string(), "cannot create zip archive: " + ZipErrorString(error_code));
    auto fail = [&](const std::string& what) {
      std::string message = what + ": " + zip_strerror(za);
      zip_discard(za);
      throw IoError(file, message, "check free space and permissions");
    };
    for (const auto& [member_name, bytes] : members) {
      zip_source_t* source = zip_source_buffer(za, bytes.data(), bytes.size(), 0);
      if (!source) fail("cannot create zip source for " + member_name);
      zip_int64_t index = zip_file_add(za, member_name.c_str(), source, ZIP_FL_ENC_UTF_8 | ZIP_FL_OVERWRITE);
      if (index < 0) {
        zip_source_free(source);
        fail("cannot add " + member_name);
      }
      if (zip_set_file_compression(za, static_cast<zip_uint64_t>(index), compress ? ZIP_CM_DEFLATE : ZIP_CM_STORE,
                                   0) != 0)
        fail("cannot set compression of " + member_name);
      // A fixed timestamp (1980-01-02) keeps the bytes deterministic, so file hashes are stable.
      if (zip_file_set_mtime(za, static_cast<zip_uint64_t>(index), 315619200, 0) != 0)
        fail("cannot set time of " + member_name);
    }
    if (zip_close(za) != 0) fail("cannot write zip archive");
  });
}

}  // namespace paw4d
