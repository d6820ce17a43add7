// Tests of .npy / .npz (core/npy.h): round trips of every dtype, byte-exact headers as numpy
// writes them, cross-checks with the system numpy in both directions, and bad input.
#include "core/npy.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "core/errors.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::RunCommand;
using testing::SystemPythonWith;
using testing::TempDir;

const DType kAllDTypes[] = {DType::kFloat32, DType::kFloat64, DType::kInt32, DType::kInt64,
                            DType::kUInt8,   DType::kBool,    DType::kFloat16};

// Values every dtype represents exactly.
std::vector<double> SampleValues(DType dtype, int n) {
  std::vector<double> v(n);
  for (int k = 0; k < n; ++k) {
    switch (dtype) {
      case DType::kBool: v[k] = k % 3 == 0; break;
      case DType::kUInt8: v[k] = (37 * k) % 256; break;
      case DType::kFloat16: v[k] = 0.25 * k - 3.0; break;
      case DType::kInt32: v[k] = (k % 2 ? -1 : 1) * 1000003.0 * k; break;
      case DType::kInt64: v[k] = (k % 2 ? -1 : 1) * 1099511627776.0 * k; break;
      default: v[k] = (k % 2 ? -1 : 1) * (0.5 * k + 0.125); break;
    }
  }
  return v;
}

using paw4d::testing::ExpectError;

TEST(NpyTest, DescrAndSize) {
  EXPECT_STREQ(DTypeDescr(DType::kFloat32), "<f4");
  EXPECT_STREQ(DTypeDescr(DType::kUInt8), "|u1");
  EXPECT_STREQ(DTypeDescr(DType::kFloat16), "<f2");
  EXPECT_EQ(DTypeSize(DType::kInt64), 8);
  EXPECT_EQ(DTypeSize(DType::kBool), 1);
  EXPECT_EQ(DTypeSize(DType::kFloat16), 2);
}

TEST(NpyTest, HeaderIsByteExactAsNumpyWritesIt) {
  // magic, version 1.0, uint16 length, dict, spaces, '\n': 10 + 59 + 1 = 70 bytes padded to 128.
  NpyArray a = NpyArray::FromDoubles(std::vector<double>(6, 0.0), {2, 3}, DType::kFloat32);
  std::string bytes = SerializeNpy(a);
  std::string expected_dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }";
  ASSERT_EQ(bytes.size(), 128u + 24u);
  EXPECT_EQ(bytes.substr(0, 6), std::string("\x93NUMPY"));
  EXPECT_EQ(bytes[6], 1);
  EXPECT_EQ(bytes[7], 0);
  EXPECT_EQ(static_cast<unsigned char>(bytes[8]) | static_cast<unsigned char>(bytes[9]) << 8, 128 - 10);
  EXPECT_EQ(bytes.substr(10, expected_dict.size()), expected_dict);
  EXPECT_EQ(bytes[127], '\n');
  EXPECT_EQ(bytes.substr(10 + expected_dict.size(), 127 - 10 - expected_dict.size()),
            std::string(127 - 10 - expected_dict.size(), ' '));
  // 1-D and 0-D shapes use Python's tuple syntax.
  EXPECT_NE(SerializeNpy(NpyArray::FromDoubles({1, 2, 3}, {3})).find("'shape': (3,), }"), std::string::npos);
  EXPECT_NE(SerializeNpy(NpyArray::FromDoubles({1}, {})).find("'shape': (), }"), std::string::npos);
}

TEST(NpyTest, RoundTripEveryDType) {
  TempDir dir;
  for (DType dtype : kAllDTypes) {
    std::vector<double> values = SampleValues(dtype, 24);
    NpyArray a = NpyArray::FromDoubles(values, {2, 3, 4}, dtype);
    fs::path path = dir / (std::string("a") + std::to_string(static_cast<int>(dtype)) + ".npy");
    WriteNpy(path, a);
    NpyArray b = ReadNpy(path);
    EXPECT_EQ(b.dtype, dtype);
    EXPECT_EQ(b.shape, (std::vector<int64_t>{2, 3, 4}));
    EXPECT_EQ(b.bytes, a.bytes);
    EXPECT_EQ(b.ToDoubles(), values) << DTypeDescr(dtype);
    EXPECT_EQ(b.size(), 24);
    EXPECT_EQ(b.ndim(), 3);
  }
}

TEST(NpyTest, EmptyAndScalarArrays) {
  NpyArray empty = NpyArray::FromDoubles({}, {0, 3}, DType::kFloat32);
  NpyArray back = ParseNpy(SerializeNpy(empty), "empty");
  EXPECT_EQ(back.shape, (std::vector<int64_t>{0, 3}));
  EXPECT_EQ(back.size(), 0);
  NpyArray scalar = NpyArray::FromInt64({42}, {});
  back = ParseNpy(SerializeNpy(scalar), "scalar");
  EXPECT_EQ(back.ndim(), 0);
  EXPECT_EQ(back.ToInt64(), std::vector<int64_t>{42});
}

TEST(NpyTest, Conversions) {
  NpyArray i64 = NpyArray::FromInt64({-5, 0, std::numeric_limits<int64_t>::max()}, {3});
  EXPECT_EQ(i64.ToInt64()[2], std::numeric_limits<int64_t>::max());
  EXPECT_THROW(NpyArray::FromInt64({300}, {1}, DType::kUInt8), ValueError);
  EXPECT_THROW(NpyArray::FromInt64({1LL << 40}, {1}, DType::kInt32), ValueError);
  EXPECT_THROW(NpyArray::FromDoubles({0.5}, {1}, DType::kInt32), ValueError);
  EXPECT_THROW(NpyArray::FromDoubles({2.0}, {1}, DType::kBool), ValueError);
  EXPECT_THROW(NpyArray::FromDoubles({1, 2, 3}, {2, 2}), ValueError);  // wrong element count
  EXPECT_THROW(NpyArray::FromDoubles({1, 2, 3}, {-1, -3}), ValueError);
  // Floats convert to int64 only when integral.
  EXPECT_EQ(NpyArray::FromDoubles({3.0, -2.0}, {2}, DType::kFloat32).ToInt64(), (std::vector<int64_t>{3, -2}));
  EXPECT_THROW(NpyArray::FromDoubles({2.5}, {1}).ToInt64(), ValueError);
  EXPECT_THROW(NpyArray::FromDoubles({std::nan("")}, {1}).ToInt64(), ValueError);
  // Half precision rounds to nearest: 0.1 -> 0.0999755859375.
  EXPECT_EQ(NpyArray::FromDoubles({0.1}, {1}, DType::kFloat16).ToDoubles()[0], 0.0999755859375);
  EXPECT_EQ(NpyArray::FromDoubles({70000}, {1}, DType::kFloat16).ToDoubles()[0],
            std::numeric_limits<double>::infinity());

  MatXd m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  NpyArray fm = NpyArray::FromMatrix(m, DType::kFloat32);
  EXPECT_EQ(fm.shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(fm.ToDoubles(), (std::vector<double>{1, 2, 3, 4, 5, 6}));  // row-major
  EXPECT_EQ(fm.ToMatrix(), m);
  MatX3d v(2, 3);
  v << 0.5, 1.5, 2.5, -1, -2, -3;
  EXPECT_EQ(NpyArray::FromMatrix(v).ToMatrix(), MatXd(v));
  MatX3i f(1, 3);
  f << 7, 8, 9;
  NpyArray fi = NpyArray::FromMatrix(f);
  EXPECT_EQ(fi.dtype, DType::kInt32);
  EXPECT_EQ(fi.ToInt64(), (std::vector<int64_t>{7, 8, 9}));
  ExpectError<FormatError>([] { NpyArray::FromDoubles({1, 2}, {2}).ToMatrix("joints.npy"); },
                           "expected a 2-D array, found shape (2,)");
}

// A .npy byte stream with a custom header dict (padded like numpy) and `data_bytes` zero bytes.
std::string NpyWithHeader(const std::string& dict, std::size_t data_bytes, int major = 1) {
  std::string header = dict;
  std::size_t prefix = major == 1 ? 10 : 12;
  while ((prefix + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string out("\x93NUMPY", 6);
  out += static_cast<char>(major);
  out += '\0';
  for (std::size_t i = 0; i < prefix - 8; ++i) out += static_cast<char>((header.size() >> (8 * i)) & 0xff);
  return out + header + std::string(data_bytes, '\0');
}

TEST(NpyTest, ReadsVersion2And3Headers) {
  for (int major : {2, 3}) {
    NpyArray a = ParseNpy(NpyWithHeader("{'descr': '<i8', 'fortran_order': False, 'shape': (2,), }", 16, major), "v");
    EXPECT_EQ(a.dtype, DType::kInt64);
    EXPECT_EQ(a.ToInt64(), (std::vector<int64_t>{0, 0}));
  }
  // Key order and spacing do not matter; double quotes and a missing trailing comma are fine.
  NpyArray a = ParseNpy(NpyWithHeader("{\"shape\":(1,2),\"fortran_order\":False,\"descr\":\"<f8\"}", 16), "v");
  EXPECT_EQ(a.shape, (std::vector<int64_t>{1, 2}));
}

// Bad .npy bytes give the same FormatError from ParseNpy (in memory) and ReadNpy (from a file,
// which reads the header first and the data separately).
void ExpectBad(const std::string& bytes, const std::string& needle) {
  ExpectError<FormatError>([&] { ParseNpy(bytes, "x.npy"); }, "x.npy: ");
  ExpectError<FormatError>([&] { ParseNpy(bytes, "x.npy"); }, needle);
  TempDir dir;
  WriteFileAtomic(dir / "x.npy", bytes);
  ExpectError<FormatError>([&] { ReadNpy(dir / "x.npy"); }, (dir / "x.npy").string() + ": ");
  ExpectError<FormatError>([&] { ReadNpy(dir / "x.npy"); }, needle);
}

TEST(NpyTest, BadInput) {
  const std::string good_dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }";
  ExpectBad("PK\x03\x04 not npy", "not a .npy file");
  ExpectBad("\x93NUM", "not a .npy file");
  ExpectBad(std::string("\x93NUMPY\x01\x00\x10", 9), "no header length");
  ExpectBad(std::string("\x93NUMPY\x04\x00", 8), "version 4.0 is not supported");
  ExpectBad(NpyWithHeader(good_dict, 24 - 4), "needs 24 data bytes, file has 20");
  ExpectBad(NpyWithHeader(good_dict, 28), "trailing bytes");
  ExpectBad(NpyWithHeader(good_dict, 24).substr(0, 40), "truncated .npy header");
  ExpectBad(NpyWithHeader("{'descr': '>f4', 'fortran_order': False, 'shape': (2,), }", 8), "big-endian");
  ExpectBad(NpyWithHeader("{'descr': '|O', 'fortran_order': False, 'shape': (2,), }", 16), "object arrays");
  ExpectBad(NpyWithHeader("{'descr': '<c16', 'fortran_order': False, 'shape': (2,), }", 32),
            "unsupported dtype: '<c16'");
  ExpectBad(NpyWithHeader("{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }", 24), "Fortran-order");
  ExpectBad(NpyWithHeader("{'descr': [('a', '<f4')], 'fortran_order': False, 'shape': (2,), }", 8),
            "structured dtypes");
  ExpectBad(NpyWithHeader("{'descr': '<f4', 'shape': (2,), }", 8), "no 'fortran_order'");
  ExpectBad(NpyWithHeader("{'descr': '<f4', 'fortran_order': False, 'shape': (-2,), }", 8), "bad .npy header");
  ExpectBad(NpyWithHeader("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3) ", 24), "bad .npy header");
  // Huge shapes: a size mismatch (or overflow), never an allocation.
  ExpectBad(NpyWithHeader("{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296), }", 8),
            "too large");
  ExpectBad(NpyWithHeader("{'descr': '<f8', 'fortran_order': False, 'shape': (100000, 100000), }", 8),
            "needs 80000000000 data bytes");
  TempDir dir;
  EXPECT_THROW(ReadNpy(dir / "missing.npy"), IoError);
}

TEST(NpzTest, RoundTripStoredAndDeflated) {
  TempDir dir;
  NpzArchive archive;
  archive["betas"] = NpyArray::FromDoubles(SampleValues(DType::kFloat64, 41), {41});
  archive["faces"] = NpyArray::FromInt64({0, 1, 2, 2, 3, 0}, {2, 3}, DType::kInt32);
  archive["mask"] = NpyArray::FromDoubles(SampleValues(DType::kBool, 10), {10}, DType::kBool);
  archive["depth"] = NpyArray::FromDoubles(std::vector<double>(4096, 1.5), {64, 64}, DType::kFloat16);
  for (bool compress : {true, false}) {
    fs::path path = dir / (compress ? "c.npz" : "s.npz");
    WriteNpz(path, archive, compress);
    NpzArchive back = ReadNpz(path);
    ASSERT_EQ(back.size(), archive.size());
    for (const auto& [name, array] : archive) {
      ASSERT_TRUE(back.count(name)) << name;
      EXPECT_EQ(back[name].dtype, array.dtype);
      EXPECT_EQ(back[name].shape, array.shape);
      EXPECT_EQ(back[name].bytes, array.bytes);
    }
  }
  // Deflate pays off on the constant depth map; stored files hold the raw bytes.
  EXPECT_LT(fs::file_size(dir / "c.npz"), fs::file_size(dir / "s.npz"));
  EXPECT_GT(fs::file_size(dir / "s.npz"), 8192u);
  // Deterministic bytes (fixed timestamps): same archive, same hash.
  WriteNpz(dir / "c2.npz", archive, true);
  EXPECT_EQ(Sha256File(dir / "c.npz"), Sha256File(dir / "c2.npz"));
}

TEST(NpzTest, EmptyArchive) {
  TempDir dir;
  WriteNpz(dir / "empty.npz", {});
  EXPECT_TRUE(ReadNpz(dir / "empty.npz").empty());
}

TEST(NpzTest, BadArchives) {
  TempDir dir;
  std::ofstream(dir / "junk.npz") << "this is not a zip file at all";
  ExpectError<FormatError>([&] { ReadNpz(dir / "junk.npz"); }, "cannot open as a zip archive");
  NpzArchive archive;
  archive["x"] = NpyArray::FromDoubles(SampleValues(DType::kFloat64, 1000), {1000});
  WriteNpz(dir / "good.npz", archive, true);
  std::string bytes = ReadFileBytes(dir / "good.npz");
  WriteFileAtomic(dir / "truncated.npz", bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW(ReadNpz(dir / "truncated.npz"), FormatError);
  // Corrupt the deflate stream in the middle of the member data.
  std::string corrupt = bytes;
  for (std::size_t i = 80; i < 200; ++i) corrupt[i] = static_cast<char>(corrupt[i] ^ 0x5a);
  WriteFileAtomic(dir / "corrupt.npz", corrupt);
  EXPECT_THROW(ReadNpz(dir / "corrupt.npz"), FormatError);
  EXPECT_THROW(ReadNpz(dir / "missing.npz"), IoError);
  EXPECT_THROW(WriteNpz(dir / "x.npz", {{"", archive["x"]}}), ValueError);
}

// ---- cross-checks with numpy (skipped when /usr/bin/python3 has no numpy) ----

TEST(NumpyCrossCheck, NumpyReadsOurFiles) {
  std::string python = SystemPythonWith("numpy");
  if (python.empty()) GTEST_SKIP() << "system python3 with numpy not available";
  TempDir dir;
  for (DType dtype : kAllDTypes)
    WriteNpy(dir / (std::string("t_") + (DTypeDescr(dtype) + 1) + ".npy"),
             NpyArray::FromDoubles(SampleValues(dtype, 6), {3, 2}, dtype));
  NpzArchive archive;
  archive["a"] = NpyArray::FromInt64({1, 2, 3}, {3}, DType::kInt64);
  archive["b"] = NpyArray::FromDoubles({0.5, -0.25}, {1, 2}, DType::kFloat32);
  WriteNpz(dir / "c.npz", archive, true);
  WriteNpz(dir / "s.npz", archive, false);
  std::string script = R"PY(
import sys, numpy as np
d = sys.argv[1]
def sample(kind, n):
    k = np.arange(n)
    if kind == 'b1': return k % 3 == 0
    if kind == 'u1': return (37 * k) % 256
    if kind == 'f2': return 0.25 * k - 3.0
    if kind == 'i4': return np.where(k % 2 == 1, -1, 1) * 1000003 * k
    if kind == 'i8': return np.where(k % 2 == 1, -1, 1) * 1099511627776 * k
    return np.where(k % 2 == 1, -1, 1) * (0.5 * k + 0.125)
for kind, descr in [('f4','<f4'),('f8','<f8'),('i4','<i4'),('i8','<i8'),('u1','|u1'),('b1','|b1'),('f2','<f2')]:
    a = np.load(f'{d}/t_{kind}.npy')
    assert a.dtype.str == descr, (kind, a.dtype.str)
    assert a.shape == (3, 2), a.shape
    assert np.array_equal(a.ravel(), sample(kind, 6).astype(descr)), (kind, a)
for name in ['c.npz', 's.npz']:
    z = np.load(f'{d}/{name}')
    assert sorted(z.files) == ['a', 'b'], z.files
    assert z['a'].dtype == np.int64 and list(z['a']) == [1, 2, 3]
    assert z['b'].dtype == np.float32 and z['b'].shape == (1, 2) and z['b'][0, 1] == -0.25
print('ok')
)PY";
  std::ofstream(dir / "check.py") << script;
  EXPECT_EQ(RunCommand(python + " " + (dir / "check.py").string() + " " + dir.path().string()), 0);
}

TEST(NumpyCrossCheck, WeReadNumpyFiles) {
  std::string python = SystemPythonWith("numpy");
  if (python.empty()) GTEST_SKIP() << "system python3 with numpy not available";
  TempDir dir;
  std::string script = R"PY(
import sys, numpy as np
d = sys.argv[1]
np.save(f'{d}/f4.npy', np.arange(12, dtype='<f4').reshape(3, 4) / 8)
np.save(f'{d}/f8.npy', np.array([[1e-300, -2.5], [np.pi, 1e300]]))
np.save(f'{d}/i4.npy', np.array([-7, 0, 2**31 - 1], dtype='<i4'))
np.save(f'{d}/i8.npy', np.array([-2**63, 2**63 - 1], dtype='<i8'))
np.save(f'{d}/u1.npy', np.arange(256, dtype=np.uint8).reshape(16, 16))
np.save(f'{d}/b1.npy', np.array([True, False, True]))
np.save(f'{d}/f2.npy', np.array([0.1, 65504, -1e-3], dtype='<f2'))
np.save(f'{d}/scalar.npy', np.float64(2.75))
np.save(f'{d}/fortran.npy', np.asfortranarray(np.ones((2, 3))))
np.save(f'{d}/big.npy', np.arange(3, dtype='>f4'))
np.save(f'{d}/obj.npy', np.array([{'a': 1}], dtype=object), allow_pickle=True)
np.save(f'{d}/sliced.npy', np.arange(20.0).reshape(4, 5)[:, ::2])
np.savez(f'{d}/stored.npz', depths=np.linspace(0.5, 3, 6, dtype=np.float16).reshape(2, 3), K=np.eye(3))
np.savez_compressed(f'{d}/deflated.npz', images=np.full((2, 4, 4, 3), 200, np.uint8), cam=np.eye(4)[None].repeat(2, 0))
)PY";
  std::ofstream(dir / "make.py") << script;
  ASSERT_EQ(RunCommand(python + " " + (dir / "make.py").string() + " " + dir.path().string()), 0);

  NpyArray f4 = ReadNpy(dir / "f4.npy");
  EXPECT_EQ(f4.dtype, DType::kFloat32);
  EXPECT_EQ(f4.shape, (std::vector<int64_t>{3, 4}));
  EXPECT_EQ(f4.ToMatrix()(2, 3), 11.0 / 8);
  MatXd f8 = ReadNpy(dir / "f8.npy").ToMatrix();
  EXPECT_EQ(f8(0, 0), 1e-300);
  EXPECT_EQ(f8(1, 0), M_PI);
  EXPECT_EQ(ReadNpy(dir / "i4.npy").ToInt64(), (std::vector<int64_t>{-7, 0, 2147483647}));
  EXPECT_EQ(ReadNpy(dir / "i8.npy").ToInt64(),
            (std::vector<int64_t>{std::numeric_limits<int64_t>::min(), std::numeric_limits<int64_t>::max()}));
  NpyArray u1 = ReadNpy(dir / "u1.npy");
  EXPECT_EQ(u1.dtype, DType::kUInt8);
  EXPECT_EQ(u1.ToInt64()[255], 255);
  NpyArray b1 = ReadNpy(dir / "b1.npy");
  EXPECT_EQ(b1.dtype, DType::kBool);
  EXPECT_EQ(b1.ToInt64(), (std::vector<int64_t>{1, 0, 1}));
  std::vector<double> f2 = ReadNpy(dir / "f2.npy").ToDoubles();
  EXPECT_EQ(f2[0], 0.0999755859375);  // numpy's float16(0.1)
  EXPECT_EQ(f2[1], 65504.0);
  EXPECT_NEAR(f2[2], -1e-3, 1e-6);
  NpyArray scalar = ReadNpy(dir / "scalar.npy");
  EXPECT_EQ(scalar.ndim(), 0);
  EXPECT_EQ(scalar.ToDoubles(), std::vector<double>{2.75});
  // A non-contiguous slice is saved in C order by numpy.
  EXPECT_EQ(ReadNpy(dir / "sliced.npy").ToDoubles(), (std::vector<double>{0, 2, 4, 5, 7, 9, 10, 12, 14, 15, 17, 19}));
  ExpectError<FormatError>([&] { ReadNpy(dir / "fortran.npy"); }, "Fortran-order");
  ExpectError<FormatError>([&] { ReadNpy(dir / "big.npy"); }, "big-endian");
  ExpectError<FormatError>([&] { ReadNpy(dir / "obj.npy"); }, "object arrays");

  NpzArchive stored = ReadNpz(dir / "stored.npz");
  ASSERT_EQ(stored.size(), 2u);
  EXPECT_EQ(stored["depths"].dtype, DType::kFloat16);
  EXPECT_EQ(stored["depths"].ToDoubles(), (std::vector<double>{0.5, 1.0, 1.5, 2.0, 2.5, 3.0}));
  EXPECT_EQ(stored["K"].ToMatrix(), MatXd(Mat3d::Identity()));
  NpzArchive deflated = ReadNpz(dir / "deflated.npz");
  EXPECT_EQ(deflated["images"].shape, (std::vector<int64_t>{2, 4, 4, 3}));
  EXPECT_EQ(deflated["images"].ToInt64(), std::vector<int64_t>(96, 200));
  EXPECT_EQ(deflated["cam"].shape, (std::vector<int64_t>{2, 4, 4}));
  EXPECT_EQ(deflated["cam"].ToDoubles()[5], 1.0);
}

}  // namespace
}  // namespace paw4d
