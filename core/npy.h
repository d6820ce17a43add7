#pragma once
// NumPy .npy / .npz (docs/formats/npy.md): read and write float16/32/64, int32/64, uint8, bool,
// C order, little-endian, format versions 1.0, 2.0 and 3.0 read (1.0 written, 2.0 for huge
// headers); .npz is a zip (stored or deflated) of .npy members, read and written with libzip.
// Files are readable by numpy.load.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/fs.h"
#include "core/types.h"

namespace paw4d {

// kFloat16 ("<f2", IEEE half) is read and written too: MegaSaM stores its depths as float16.
enum class DType { kFloat32, kFloat64, kInt32, kInt64, kUInt8, kBool, kFloat16 };
const char* DTypeDescr(DType dtype);  // "<f4", "<f8", "<i4", "<i8", "|u1", "|b1", "<f2"
int DTypeSize(DType dtype);

struct NpyArray {
  DType dtype = DType::kFloat64;
  std::vector<int64_t> shape;
  std::vector<uint8_t> bytes;  // C order, little-endian

  int64_t size() const;  // number of elements
  int ndim() const { return static_cast<int>(shape.size()); }
  // Every element converted to double / int64 (any dtype). ToInt64 throws ValueError for a
  // float element that is not an integer in int64 range (no silent truncation).
  std::vector<double> ToDoubles() const;
  std::vector<int64_t> ToInt64() const;

  // Throw ValueError when shape's product differs from values.size() or a value does not fit
  // the dtype (integer dtypes: integral and in range; bool: 0 or 1).
  static NpyArray FromDoubles(const std::vector<double>& values, std::vector<int64_t> shape,
                              DType dtype = DType::kFloat64);
  static NpyArray FromInt64(const std::vector<int64_t>& values, std::vector<int64_t> shape,
                            DType dtype = DType::kInt64);
  // Row-major N×C matrix (C = columns) as float32 or float64 / int32.
  static NpyArray FromMatrix(const MatXd& m, DType dtype = DType::kFloat64);
  static NpyArray FromMatrix(const MatX3d& m, DType dtype = DType::kFloat64);
  static NpyArray FromMatrix(const MatX3i& m);
  // Interprets a 2-D array as a matrix (throws FormatError naming `context` otherwise).
  MatXd ToMatrix(const std::string& context = {}) const;
};

NpyArray ReadNpy(const fs::path& path);
void WriteNpy(const fs::path& path, const NpyArray& array);
// Parses/serialises the .npy byte stream (header + data); `context` names the source in errors.
NpyArray ParseNpy(const std::string& bytes, const std::string& context);
std::string SerializeNpy(const NpyArray& array);

using NpzArchive = std::map<std::string, NpyArray>;  // member name without ".npy"
NpzArchive ReadNpz(const fs::path& path);
// Writes a zip of members "<name>.npy", deflate-compressed when `compress`, atomically.
void WriteNpz(const fs::path& path, const NpzArchive& archive, bool compress = true);

}  // namespace paw4d
