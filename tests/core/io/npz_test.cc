#include <ATen/ATen.h>
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "core/io/npy.h"
#include "core/io/npy_tensor.h"
#include "core/io/npz.h"
#include "tests/support/test_support.h"

namespace motionprior::io {
namespace {

// A hand-written .npy file (header as NumPy writes it) around raw bytes.
std::string MakeNpy(const std::string& descr, const std::string& shape, bool fortran, const void* data, size_t size) {
  std::string header = "{'descr': '" + descr + "', 'fortran_order': " + (fortran ? "True" : "False") +
                       ", 'shape': " + shape + ", }";
  while ((10 + header.size() + 1) % 64 != 0) header.push_back(' ');
  header.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  out.push_back(static_cast<char>(header.size() & 0xFF));
  out.push_back(static_cast<char>(header.size() >> 8));
  out += header;
  out.append(static_cast<const char*>(data), size);
  return out;
}

TEST(NpyTest, ParsesFortranOrderIntoCOrder) {
  // Column-major storage of [[1, 2, 3], [4, 5, 6]].
  const double column_major[] = {1, 4, 2, 5, 3, 6};
  const std::string bytes = MakeNpy("<f8", "(2, 3)", true, column_major, sizeof(column_major));
  auto array = ParseNpy(bytes, "test");
  ASSERT_TRUE(array.ok()) << array.status();
  auto tensor = NpyToFloat64(*array, "test", {2, 3});
  ASSERT_TRUE(tensor.ok()) << tensor.status();
  EXPECT_TRUE(at::equal(*tensor, at::tensor({1.0, 2.0, 3.0, 4.0, 5.0, 6.0}, at::kDouble).view({2, 3})));
}

TEST(NpyTest, ParsesBigEndianFloat32) {
  const float value = 1.5f;
  uint8_t be[4];
  std::memcpy(be, &value, 4);
  std::swap(be[0], be[3]);
  std::swap(be[1], be[2]);
  auto array = ParseNpy(MakeNpy(">f4", "(1,)", false, be, 4), "test");
  ASSERT_TRUE(array.ok()) << array.status();
  auto tensor = NpyToFloat64(*array, "test");
  ASSERT_TRUE(tensor.ok());
  EXPECT_DOUBLE_EQ((*tensor)[0].item<double>(), 1.5);
}

TEST(NpyTest, ReadsUnicodeScalar) {
  const uint32_t text[] = {'m', 'a', 'l', 'e'};
  auto array = ParseNpy(MakeNpy("<U4", "()", false, text, sizeof(text)), "gender");
  ASSERT_TRUE(array.ok()) << array.status();
  EXPECT_EQ(array->StringAt(0), "male");
}

TEST(NpyTest, RejectsPickledObjects) {
  auto array = ParseNpy(MakeNpy("|O", "(1,)", false, "xxxxxxxx", 8), "m.npz:poses");
  ASSERT_FALSE(array.ok());
  EXPECT_NE(array.status().message().find("m.npz:poses"), std::string::npos);
  EXPECT_NE(array.status().message().find("pickled"), std::string::npos);
}

TEST(NpyTest, RejectsTruncatedData) {
  const double values[] = {1, 2, 3};
  std::string bytes = MakeNpy("<f8", "(4,)", false, values, sizeof(values));
  auto array = ParseNpy(bytes, "m.npz:v_template");
  ASSERT_FALSE(array.ok());
  EXPECT_NE(array.status().message().find("truncated"), std::string::npos) << array.status();
}

TEST(NpyTest, RejectsBadMagic) {
  EXPECT_FALSE(ParseNpy("hello world, not numpy", "x").ok());
  EXPECT_FALSE(ParseNpy("", "x").ok());
}

TEST(NpyTest, NanIsReportedWithName) {
  const double values[] = {1, std::nan(""), 3};
  auto array = ParseNpy(MakeNpy("<f8", "(3,)", false, values, sizeof(values)), "m.npz:shapedirs");
  ASSERT_TRUE(array.ok());
  auto tensor = NpyToFloat64(*array, "m.npz:shapedirs");
  ASSERT_FALSE(tensor.ok());
  EXPECT_NE(tensor.status().message().find("m.npz:shapedirs"), std::string::npos);
  EXPECT_NE(tensor.status().message().find("NaN"), std::string::npos);
}

TEST(NpyTest, ShapeMismatchNamesExpectation) {
  const double values[] = {1, 2, 3, 4, 5, 6};
  auto array = ParseNpy(MakeNpy("<f8", "(2, 3)", false, values, sizeof(values)), "m.npz:v_template");
  ASSERT_TRUE(array.ok());
  auto tensor = NpyToFloat64(*array, "m.npz:v_template", {-1, 4});
  ASSERT_FALSE(tensor.ok());
  EXPECT_NE(tensor.status().message().find("expected shape (N, 4), got (2, 3)"), std::string::npos)
      << tensor.status();
}

TEST(NpzTest, WriteReadRoundTrip) {
  testing::TempDir dir;
  std::map<std::string, NpyArray> arrays;
  const at::Tensor a = at::randn({5, 3}, at::kDouble);
  const at::Tensor b = at::randn({2, 2, 2}, at::kFloat);
  const at::Tensor c = at::arange(7, at::kLong);
  arrays["a"] = TensorToNpy(a);
  arrays["b"] = TensorToNpy(b);
  arrays["c"] = TensorToNpy(c);
  arrays["name"] = NpyArray::FromString("female");
  for (bool compress : {false, true}) {
    const std::string path = dir.File(compress ? "z.npz" : "s.npz");
    ASSERT_TRUE(WriteNpz(path, arrays, compress).ok());
    auto archive = ReadNpz(path);
    ASSERT_TRUE(archive.ok()) << archive.status();
    ASSERT_EQ(archive->arrays.size(), 4u);
    EXPECT_TRUE(at::equal(*NpyToTensor(*archive->Find("a"), "a"), a));
    EXPECT_TRUE(at::equal(*NpyToTensor(*archive->Find("b"), "b"), b));
    EXPECT_TRUE(at::equal(*NpyToTensor(*archive->Find("c"), "c"), c));
    EXPECT_EQ(archive->Find("name")->StringAt(0), "female");
    EXPECT_EQ(archive->Get("missing").status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(archive->Get("missing").status().message().find("missing key 'missing'"), std::string::npos);
  }
}

TEST(NpzTest, TruncatedAndCorruptArchivesFailCleanly) {
  testing::TempDir dir;
  std::map<std::string, NpyArray> arrays;
  arrays["x"] = TensorToNpy(at::randn({100, 3}, at::kDouble));
  const std::string path = dir.File("x.npz");
  ASSERT_TRUE(WriteNpz(path, arrays).ok());
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  for (size_t cut : {bytes.size() / 2, bytes.size() - 10, size_t{30}}) {
    const std::string truncated = dir.File("cut.npz");
    std::ofstream(truncated, std::ios::binary) << bytes.substr(0, cut);
    auto archive = ReadNpz(truncated);
    EXPECT_FALSE(archive.ok()) << "cut at " << cut;
    if (!archive.ok()) {
      EXPECT_NE(archive.status().message().find(truncated), std::string::npos);
    }
  }
  // Flip bytes inside the compressed payload: CRC or inflate must catch it.
  std::string corrupt = bytes;
  for (size_t i = 60; i < 120 && i < corrupt.size(); ++i) corrupt[i] = static_cast<char>(corrupt[i] ^ 0x5A);
  const std::string corrupt_path = dir.File("corrupt.npz");
  std::ofstream(corrupt_path, std::ios::binary) << corrupt;
  EXPECT_FALSE(ReadNpz(corrupt_path).ok());
  EXPECT_EQ(ReadNpz(dir.File("does_not_exist.npz")).status().code(), absl::StatusCode::kNotFound);
  // A stored (uncompressed, numpy's default) member with one data byte
  // changed: only its CRC-32 tells.
  {
    const std::string stored_path = dir.File("stored.npz");
    const at::Tensor values = at::arange(64, at::kFloat);
    ASSERT_TRUE(WriteNpz(stored_path, {{"v", TensorToNpy(values)}}, /*compress=*/false).ok());
    std::string stored;
    {
      std::ifstream in(stored_path, std::ios::binary);
      stored.assign(std::istreambuf_iterator<char>(in), {});
    }
    ASSERT_TRUE(ReadNpz(stored_path).ok());
    // The last float of the payload sits just before the central directory.
    const size_t directory = stored.rfind(std::string("PK\x01\x02", 4));
    ASSERT_NE(directory, std::string::npos);
    stored[directory - 2] = static_cast<char>(stored[directory - 2] ^ 0x01);
    std::ofstream(stored_path, std::ios::binary | std::ios::trunc) << stored;
    const absl::Status status = ReadNpz(stored_path).status();
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
    EXPECT_NE(status.message().find("CRC"), std::string::npos) << status;
  }
  // In-memory parsing takes the same checks.
  EXPECT_TRUE(ParseNpz(bytes, "mem").ok());
  EXPECT_FALSE(ParseNpz(bytes.substr(0, bytes.size() / 2), "mem").ok());
}

}  // namespace
}  // namespace motionprior::io
