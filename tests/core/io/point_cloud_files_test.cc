// The completion input files of core/io/point_cloud_files.h: .npz (dense
// and ragged), folders of ASCII / binary PLY and XYZ files with timestamps.txt
// or a frame rate, and the errors that name the file and line.
#include "core/io/point_cloud_files.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/io/npz.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

using io::PointCloudFrame;

void WriteFile(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

template <typename T>
void Append(std::string* bytes, T value, bool big_endian = false) {
  char buffer[sizeof(T)];
  std::memcpy(buffer, &value, sizeof(T));
  if (big_endian) std::reverse(buffer, buffer + sizeof(T));
  bytes->append(buffer, sizeof(T));
}

std::vector<PointCloudFrame> MakeFrames(std::vector<int64_t> counts) {
  std::vector<PointCloudFrame> frames(counts.size());
  for (size_t f = 0; f < counts.size(); ++f) {
    frames[f].timestamp_s = 0.1 * f + 0.05;
    for (int64_t p = 0; p < counts[f]; ++p) {
      frames[f].points_m.insert(frames[f].points_m.end(), {0.01f * p, 1.0f + f, -0.5f * p});
    }
  }
  return frames;
}

void ExpectSameFrames(const std::vector<PointCloudFrame>& a, const std::vector<PointCloudFrame>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t f = 0; f < a.size(); ++f) {
    EXPECT_DOUBLE_EQ(a[f].timestamp_s, b[f].timestamp_s) << "frame " << f;
    EXPECT_EQ(a[f].points_m, b[f].points_m) << "frame " << f;
  }
}

void ExpectError(const absl::Status& status, absl::StatusCode code, const std::string& fragment) {
  EXPECT_EQ(status.code(), code) << status;
  EXPECT_NE(std::string(status.message()).find(fragment), std::string::npos)
      << "\"" << status.message() << "\" does not contain \"" << fragment << "\"";
}

TEST(PointCloudFilesTest, NpzDenseAndRaggedRoundTrip) {
  testing::TempDir dir;
  for (const std::vector<int64_t>& counts : {std::vector<int64_t>{4, 4, 4}, std::vector<int64_t>{3, 1, 5, 2}}) {
    const std::vector<PointCloudFrame> frames = MakeFrames(counts);
    ASSERT_TRUE(io::WritePointCloudsNpz(dir.File("c.npz"), frames).ok());
    absl::StatusOr<io::NpzArchive> archive = io::ReadNpz(dir.File("c.npz"));
    ASSERT_TRUE(archive.ok());
    EXPECT_EQ(archive->Find("counts") != nullptr, counts[0] != counts[1]);  // ragged only when needed
    absl::StatusOr<std::vector<PointCloudFrame>> read = io::ReadPointClouds(dir.File("c.npz"));
    ASSERT_TRUE(read.ok()) << read.status();
    ExpectSameFrames(*read, frames);
  }
}

TEST(PointCloudFilesTest, NpzTimestampsFromFpsAndItsErrors) {
  testing::TempDir dir;
  const std::vector<float> points = {0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3};
  std::map<std::string, io::NpyArray> arrays;
  arrays["points"] = io::NpyArray::FromFloat32({2, 2, 3}, points.data());
  ASSERT_TRUE(io::WriteNpz(dir.File("no_t.npz"), arrays).ok());
  ExpectError(io::ReadPointClouds(dir.File("no_t.npz")).status(), absl::StatusCode::kInvalidArgument,
              "no \"timestamps\"");
  absl::StatusOr<std::vector<PointCloudFrame>> read = io::ReadPointClouds(dir.File("no_t.npz"), {.input_fps = 10});
  ASSERT_TRUE(read.ok()) << read.status();
  ASSERT_EQ(read->size(), 2u);
  EXPECT_DOUBLE_EQ((*read)[1].timestamp_s, 0.1);

  const double duplicate[] = {0.0, 0.0};
  arrays["timestamps"] = io::NpyArray::FromFloat64({2}, duplicate);
  ASSERT_TRUE(io::WriteNpz(dir.File("dup.npz"), arrays).ok());
  ExpectError(io::ReadPointClouds(dir.File("dup.npz")).status(), absl::StatusCode::kInvalidArgument,
              "dup.npz:timestamps[1]: timestamp 0 s is not after");

  std::vector<float> nan_points = points;
  nan_points[7] = NAN;  // frame 1, point 0, y
  arrays["points"] = io::NpyArray::FromFloat32({2, 2, 3}, nan_points.data());
  ASSERT_TRUE(io::WriteNpz(dir.File("nan.npz"), arrays).ok());
  ExpectError(io::ReadPointClouds(dir.File("nan.npz")).status(), absl::StatusCode::kInvalidArgument,
              "nan.npz:points: frame 1 point 0: y is not a finite number");

  const int64_t bad_counts[] = {1, 2};  // sums to 3, points hold 4 rows
  arrays["points"] = io::NpyArray::FromFloat32({4, 3}, points.data());
  arrays["counts"] = io::NpyArray::FromInt64({2}, bad_counts);
  ASSERT_TRUE(io::WriteNpz(dir.File("counts.npz"), arrays).ok());
  ExpectError(io::ReadPointClouds(dir.File("counts.npz")).status(), absl::StatusCode::kInvalidArgument,
              "counts: sum to 3 points but points holds 4 rows");

  ExpectError(io::ReadPointClouds(dir.File("missing.npz")).status(), absl::StatusCode::kNotFound, "missing.npz");
}

TEST(PointCloudFilesTest, PlyAsciiWithExtraPropertiesAndFaces) {
  testing::TempDir dir;
  WriteFile(dir.File("a.ply"),
            "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nelement vertex 3\r\nproperty float nx\r\n"
            "property float x\r\nproperty float y\r\nproperty float z\r\nproperty uchar red\r\n"
            "element face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
            "9 0.5 1.5 -2 255\r\n9 1 2 3 0\r\n\r\n9 -1 -2 -3e-1 7\r\n3 0 1 2\r\n");
  absl::StatusOr<std::vector<float>> points = io::ReadPlyPoints(dir.File("a.ply"));
  ASSERT_TRUE(points.ok()) << points.status();
  EXPECT_EQ(*points, (std::vector<float>{0.5f, 1.5f, -2, 1, 2, 3, -1, -2, -0.3f}));

  WriteFile(dir.File("bad.ply"),
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
            "end_header\n0 0 0\n1 nan 1\n");
  ExpectError(io::ReadPlyPoints(dir.File("bad.ply")).status(), absl::StatusCode::kInvalidArgument,
              "bad.ply:9: vertex 1: y is not a finite number");
  WriteFile(dir.File("short.ply"),
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
            "end_header\n0 0 0\n1 1\n");
  ExpectError(io::ReadPlyPoints(dir.File("short.ply")).status(), absl::StatusCode::kInvalidArgument,
              "short.ply:9: vertex 1: property \"z\": expected a number, the line ends");
  WriteFile(dir.File("noz.ply"), "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                                 "end_header\n0 0\n");
  ExpectError(io::ReadPlyPoints(dir.File("noz.ply")).status(), absl::StatusCode::kInvalidArgument,
              "no scalar property \"z\"");
  WriteFile(dir.File("empty.ply"), "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                                   "property float z\nend_header\n");
  ExpectError(io::ReadPlyPoints(dir.File("empty.ply")).status(), absl::StatusCode::kInvalidArgument,
              "empty.ply: no vertices");
  WriteFile(dir.File("type.ply"), "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n");
  ExpectError(io::ReadPlyPoints(dir.File("type.ply")).status(), absl::StatusCode::kInvalidArgument,
              "type.ply:4: unknown PLY type \"float128\"");
}

// A binary PLY with an element before the vertices (skipped, lists
// included), double coordinates between other properties, faces after.
std::string BinaryPly(bool big_endian) {
  std::string bytes = absl::StrCat("ply\nformat ", big_endian ? "binary_big_endian" : "binary_little_endian",
                                   " 1.0\nelement camera 1\nproperty list uchar float params\n"
                                   "element vertex 2\nproperty double x\nproperty uchar alpha\nproperty double y\n"
                                   "property double z\nproperty float intensity\n"
                                   "element face 1\nproperty list uchar int vertex_indices\nend_header\n");
  Append<uint8_t>(&bytes, 2);
  Append<float>(&bytes, 7.0f, big_endian);
  Append<float>(&bytes, 8.0f, big_endian);
  const double xyz[2][3] = {{0.25, 1.0, -1.5}, {3.0, -0.125, 2.0}};
  for (const auto& p : xyz) {
    Append<double>(&bytes, p[0], big_endian);
    Append<uint8_t>(&bytes, 200);
    Append<double>(&bytes, p[1], big_endian);
    Append<double>(&bytes, p[2], big_endian);
    Append<float>(&bytes, 0.5f, big_endian);
  }
  Append<uint8_t>(&bytes, 3);
  for (int32_t i : {0, 1, 1}) Append<int32_t>(&bytes, i, big_endian);
  return bytes;
}

TEST(PointCloudFilesTest, PlyBinaryBothByteOrders) {
  testing::TempDir dir;
  for (bool big : {false, true}) {
    WriteFile(dir.File("b.ply"), BinaryPly(big));
    absl::StatusOr<std::vector<float>> points = io::ReadPlyPoints(dir.File("b.ply"));
    ASSERT_TRUE(points.ok()) << points.status();
    EXPECT_EQ(*points, (std::vector<float>{0.25f, 1, -1.5f, 3, -0.125f, 2})) << "big endian " << big;
  }
  std::string truncated = BinaryPly(false);
  truncated.resize(truncated.size() - 13 - 15);  // the face (13 bytes) and half of vertex 1 (29)
  WriteFile(dir.File("t.ply"), truncated);
  ExpectError(io::ReadPlyPoints(dir.File("t.ply")).status(), absl::StatusCode::kInvalidArgument,
              "t.ply: the binary data ends in vertex 1 of 2");
}

TEST(PointCloudFilesTest, XyzLinesAndErrors) {
  testing::TempDir dir;
  WriteFile(dir.File("a.xyz"), "# x y z nx ny nz\n0 1 2 0 0 1\n\n3,4,5\n\t6\t7\t8  \n");
  absl::StatusOr<std::vector<float>> points = io::ReadXyzPoints(dir.File("a.xyz"));
  ASSERT_TRUE(points.ok()) << points.status();
  EXPECT_EQ(*points, (std::vector<float>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
  WriteFile(dir.File("b.xyz"), "0 1 2\n3 four 5\n");
  ExpectError(io::ReadXyzPoints(dir.File("b.xyz")).status(), absl::StatusCode::kInvalidArgument,
              "b.xyz:2: expected \"x y z\", got \"3 four 5\"");
  WriteFile(dir.File("c.xyz"), "0 1 2\ninf 1 1\n");
  ExpectError(io::ReadXyzPoints(dir.File("c.xyz")).status(), absl::StatusCode::kInvalidArgument,
              "c.xyz:2: x is not a finite number");
  WriteFile(dir.File("d.xyz"), "# nothing\n");
  ExpectError(io::ReadXyzPoints(dir.File("d.xyz")).status(), absl::StatusCode::kInvalidArgument, "no points");
}

TEST(PointCloudFilesTest, FolderInNameOrderWithTimestampsFileOrFps) {
  testing::TempDir dir;
  const std::string folder = dir.File("clouds");
  std::filesystem::create_directories(folder);
  WriteFile(folder + "/frame_002.xyz", "2 2 2\n");
  WriteFile(folder + "/frame_000.xyz", "0 0 0\n0 1 0\n");
  WriteFile(folder + "/frame_001.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                       "property float y\nproperty float z\nend_header\n1 1 1\n");
  WriteFile(folder + "/notes.md", "not a frame");

  ExpectError(io::ReadPointClouds(folder).status(), absl::StatusCode::kInvalidArgument, "no timestamps.txt");
  absl::StatusOr<std::vector<PointCloudFrame>> by_fps = io::ReadPointClouds(folder, {.input_fps = 5});
  ASSERT_TRUE(by_fps.ok()) << by_fps.status();
  ASSERT_EQ(by_fps->size(), 3u);
  EXPECT_EQ((*by_fps)[0].points_m, (std::vector<float>{0, 0, 0, 0, 1, 0}));
  EXPECT_EQ((*by_fps)[1].points_m, (std::vector<float>{1, 1, 1}));
  EXPECT_EQ((*by_fps)[2].points_m, (std::vector<float>{2, 2, 2}));
  EXPECT_DOUBLE_EQ((*by_fps)[2].timestamp_s, 0.4);

  // Names with or without their extension; the file's times win over --input-fps.
  WriteFile(folder + "/timestamps.txt", "# name seconds\nframe_000.xyz 10.0\nframe_001 10.25\nframe_002.xyz\t10.5\n");
  absl::StatusOr<std::vector<PointCloudFrame>> by_file = io::ReadPointClouds(folder, {.input_fps = 5});
  ASSERT_TRUE(by_file.ok()) << by_file.status();
  EXPECT_DOUBLE_EQ((*by_file)[0].timestamp_s, 10.0);
  EXPECT_DOUBLE_EQ((*by_file)[1].timestamp_s, 10.25);
  EXPECT_DOUBLE_EQ((*by_file)[2].timestamp_s, 10.5);

  WriteFile(folder + "/timestamps.txt", "frame_000 1\nframe_001 3\nframe_002 2\n");
  ExpectError(io::ReadPointClouds(folder).status(), absl::StatusCode::kInvalidArgument,
              "frame_002.xyz: timestamp 2 s is not after");
  WriteFile(folder + "/timestamps.txt", "frame_000 1\nframe_002 2\n");
  ExpectError(io::ReadPointClouds(folder).status(), absl::StatusCode::kInvalidArgument,
              "frame_001.ply: no line for it in");
  WriteFile(folder + "/timestamps.txt", "frame_000 1\nframe_001 2\nframe_002 3\nframe_003 4\n");
  ExpectError(io::ReadPointClouds(folder).status(), absl::StatusCode::kInvalidArgument,
              "timestamps.txt:4: \"frame_003\" is not a .ply or .xyz file");
  WriteFile(folder + "/timestamps.txt", "frame_000 1\nframe_001 two\n");
  ExpectError(io::ReadPointClouds(folder).status(), absl::StatusCode::kInvalidArgument,
              "timestamps.txt:2: expected \"NAME SECONDS\"");
  WriteFile(folder + "/timestamps.txt", "frame_000 1\nframe_001 2\nframe_000.xyz 3\n");
  ExpectError(io::ReadPointClouds(folder).status(), absl::StatusCode::kInvalidArgument,
              "timestamps.txt:3: \"frame_000.xyz\" listed again");

  std::filesystem::create_directories(dir.File("empty"));
  ExpectError(io::ReadPointClouds(dir.File("empty")).status(), absl::StatusCode::kInvalidArgument,
              "no .ply or .xyz files");
  WriteFile(dir.File("x.txt"), "0 0 0\n");
  ExpectError(io::ReadPointClouds(dir.File("x.txt")).status(), absl::StatusCode::kInvalidArgument,
              "expected an .npz file or a folder");
}

TEST(PointCloudFilesTest, HeaderClaimsBeyondTheFileEndAsTruncatedNotBadAlloc) {
  testing::TempDir dir;
  // ASCII: 10^12 vertices promised, one line present (it died in bad_alloc).
  const std::string ascii = dir.File("huge.ply");
  WriteFile(ascii, "ply\nformat ascii 1.0\nelement vertex 1000000000000\nproperty float x\nproperty float y\n"
                   "property float z\nend_header\n0 0 0\n");
  ExpectError(io::ReadPlyPoints(ascii).status(), absl::StatusCode::kInvalidArgument,
              "the file ends after 1 of 1000000000000 vertex lines (truncated?)");
  // Binary: 4e9 vertices of 12 bytes in a file of one.
  std::string binary = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
                       "property float y\nproperty float z\nend_header\n";
  for (float v : {0.f, 1.f, 2.f}) Append(&binary, v);
  const std::string binary_path = dir.File("huge_binary.ply");
  WriteFile(binary_path, binary);
  ExpectError(io::ReadPlyPoints(binary_path).status(), absl::StatusCode::kInvalidArgument,
              "the binary data ends in vertex 1 of 4000000000");
}

TEST(PointCloudFilesTest, NpzCountsThatOverflowTheSumAreRefused) {
  testing::TempDir dir;
  const std::vector<float> points(6 * 3, 0.5f);
  // 2^62 + 2^62 + 2^62 + 2^62 + 6 wraps to 6 in int64: it used to pass the sum
  // check and then allocate 2^62 points.
  const int64_t huge = int64_t{1} << 62;
  const std::vector<int64_t> counts = {huge, huge, huge, huge, 6};
  std::map<std::string, io::NpyArray> arrays = {
      {"points", io::NpyArray::FromFloat32({6, 3}, points.data())},
      {"counts", io::NpyArray::FromInt64({5}, counts.data())},
      {"timestamps", io::NpyArray::FromFloat64({5}, std::vector<double>{0, 0.1, 0.2, 0.3, 0.4}.data())}};
  const std::string path = dir.File("overflow.npz");
  ASSERT_TRUE(io::WriteNpz(path, arrays).ok());
  ExpectError(io::ReadPointClouds(path).status(), absl::StatusCode::kInvalidArgument,
              "claim more points than the 6 rows of points");
}

}  // namespace
}  // namespace motionprior
