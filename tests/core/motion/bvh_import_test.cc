#include "core/motion/bvh_import.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_replace.h"
#include "core/motion/motion_import.h"
#include "tests/support/test_support.h"

namespace motionprior::motion {
namespace {

// Root with 6 channels (ZXY), a zero-length joint, a chain with End Site,
// tabs after "Frames:" and a frame time without a leading zero.
constexpr char kBvh[] =
    "HIERARCHY\n"
    "ROOT Hips\n"
    "{\n"
    "\tOFFSET 0 1 0\n"
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
    "\tJOINT Zero\n"
    "\t{\n"
    "\t\tOFFSET 0 0 0\n"
    "\t\tCHANNELS 3 Zrotation Yrotation Xrotation\n"
    "\t\tJOINT Arm\n"
    "\t\t{\n"
    "\t\t\tOFFSET 2 0 0\n"
    "\t\t\tCHANNELS 3 Xrotation Yrotation Zrotation\n"
    "\t\t\tEnd Site\n"
    "\t\t\t{\n"
    "\t\t\t\tOFFSET 1 0 0\n"
    "\t\t\t}\n"
    "\t\t}\n"
    "\t}\n"
    "}\n"
    "MOTION\n"
    "Frames:\t2\n"
    "Frame Time:\t.0083333\n"
    "1 2 3 0 0 0 0 0 0 0 0 90\n"
    "0 0 0 90 0 0 0 0 0 0 0 0\n";

TEST(BvhImportTest, ParsesHierarchyChannelsAndEndSites) {
  auto m = ParseBvh(kBvh, "test.bvh");
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_EQ(m->num_joints(), 4);
  EXPECT_EQ(m->names[3], "Arm_end");
  EXPECT_EQ(m->parents, (std::vector<int64_t>{-1, 0, 1, 2}));
  EXPECT_NEAR(m->fps, 1.0 / 0.0083333, 1e-6);
  EXPECT_EQ(m->num_frames, 2);
  // Root position = OFFSET + channels.
  EXPECT_TRUE(m->root_positions[0].isApprox(Eigen::Vector3d(1, 3, 3)));
  SkeletonPose pose;
  ComputePose(*m, 0, &pose);
  // Frame 0: Arm rotates 90 degrees about Z: its End Site goes from +X to +Y.
  EXPECT_TRUE(pose.positions[2].isApprox(Eigen::Vector3d(3, 3, 3)));
  EXPECT_LT((pose.positions[3] - Eigen::Vector3d(3, 4, 3)).norm(), 1e-9);
  ComputePose(*m, 1, &pose);
  // Frame 1: root turns 90 degrees about Z: the arm points along +Y.
  EXPECT_LT((pose.positions[2] - Eigen::Vector3d(0, 3, 0)).norm(), 1e-9);
}

TEST(BvhImportTest, ChannelOrderComposesFirstOutermost) {
  const std::string text = absl::StrReplaceAll(kBvh, {{"1 2 3 0 0 0 0 0 0 0 0 90", "0 0 0 30 40 50 0 0 0 0 0 0"}});
  auto m = ParseBvh(text, "order.bvh");
  ASSERT_TRUE(m.ok()) << m.status();
  const double d = M_PI / 180;
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(30 * d, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(40 * d, Eigen::Vector3d::UnitX()) *
                                    Eigen::AngleAxisd(50 * d, Eigen::Vector3d::UnitY()))
                                       .toRotationMatrix();
  EXPECT_TRUE(m->rotation(0, 0).isApprox(expected, 1e-12));
}

TEST(BvhImportTest, AcceptsCrlf) {
  const std::string crlf = absl::StrReplaceAll(kBvh, {{"\n", "\r\n"}});
  auto m = ParseBvh(crlf, "crlf.bvh");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->num_frames, 2);
}

TEST(BvhImportTest, ReadsGzipAndPlainFiles) {
  testing::TempDir dir;
  const std::string gz = dir.File("clip.bvh.gz"), plain = dir.File("clip.bvh");
  gzFile f = gzopen(gz.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  gzwrite(f, kBvh, sizeof(kBvh) - 1);
  gzclose(f);
  std::ofstream(plain) << kBvh;
  for (const std::string& path : {gz, plain}) {
    auto m = ReadBvh(path);
    ASSERT_TRUE(m.ok()) << m.status();
    EXPECT_EQ(m->num_frames, 2);
  }
  EXPECT_FALSE(ReadBvh(dir.File("missing.bvh")).ok());
}

void ExpectError(const std::string& text, const std::string& needle) {
  auto m = ParseBvh(text, "bad.bvh");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(std::string(m.status().message()).find(needle), std::string::npos) << m.status();
}

TEST(BvhImportTest, MalformedInputNamesFileAndLine) {
  // Truncated: two frames promised, one present (line 24 is past the end).
  std::string truncated(kBvh);
  truncated.resize(truncated.rfind("0 0 0 90"));
  ExpectError(truncated, "bad.bvh:24: the header promises 2 frames but the file ends after 1");
  // Wrong channel count on a frame line.
  ExpectError(absl::StrReplaceAll(kBvh, {{"1 2 3 0 0 0 0 0 0 0 0 90", "1 2 3 0 0 0 0 0 0 0 0"}}),
              "bad.bvh:24: frame 0 has 11 values, expected 12");
  // NaN.
  ExpectError(absl::StrReplaceAll(kBvh, {{"1 2 3 0 0 0", "1 nan 3 0 0 0"}}), "bad.bvh:24: frame 0, value 2 ('nan'");
  // CHANNELS count disagrees with the names.
  ExpectError(absl::StrReplaceAll(kBvh, {{"CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 4 Zrotation Yrotation"
                                                                                       " Xrotation"}}),
              "bad.bvh:9: CHANNELS says 4 channels but names 3");
  // A count beyond any integer type (bvh_fuzzer: UBSan, a double converted out of size_t's range).
  ExpectError(absl::StrReplaceAll(kBvh, {{"CHANNELS 3 Zrotation Yrotation Xrotation",
                                          "CHANNELS 6333333333333333333333333333333333333333333333333333333310 "
                                          "Zrotation Yrotation Xrotation"}}),
              "bad.bvh:9: CHANNELS says 6.33333e+57 channels but names 3");
  // A missing brace runs into MOTION.
  ExpectError(absl::StrReplaceAll(kBvh, {{"\t\t\t}\n\t\t}\n", "\t\t\t}\n"}}), "unexpected 'MOTION'");
  ExpectError("", "unexpected end of file");
  // 100,000 nested joints: refused by depth (it overflowed the stack).
  std::string deep = "HIERARCHY\nROOT j\n{\nOFFSET 0 0 0\n";
  for (int i = 0; i < 100000; ++i) deep += "JOINT j\n{\nOFFSET 0 0 1\n";
  ExpectError(deep, "joints nest deeper than 256 levels");
}

TEST(MotionImportTest, FindsAsfByPrefix) {
  testing::TempDir dir;
  std::filesystem::create_directories(dir.File("amc"));
  std::filesystem::create_directories(dir.File("asf"));
  std::ofstream(dir.File("asf/HDM_bd.asf")) << "";
  std::ofstream(dir.File("asf/HDM_b.asf")) << "";
  auto asf = FindAsfForAmc(dir.File("amc/HDM_bd_kick_001_120.amc.gz"));
  ASSERT_TRUE(asf.ok()) << asf.status();
  EXPECT_EQ(std::filesystem::path(*asf).filename(), "HDM_bd.asf");
  EXPECT_FALSE(FindAsfForAmc(dir.File("amc/other.amc")).ok());
}

}  // namespace
}  // namespace motionprior::motion
