#include "core/motion/asf_amc_import.h"

#include <gtest/gtest.h>

#include <cmath>

#include "absl/strings/str_replace.h"

namespace motionprior::motion {
namespace {

// Root, a leg bone straight down and a foot bone with a rotated axis.
constexpr char kAsf[] =
    "# comment\r\n"
    ":version 1.10\r\n"
    ":units\r\n  mass 1.0\r\n  length 0.45\r\n  angle deg\r\n"
    ":root\r\n   order TX TY TZ RX RY RZ\r\n   axis XYZ\r\n   position 0 0 0\r\n   orientation 0 0 0\r\n"
    ":bonedata\r\n"
    "  begin\r\n     id 1\r\n     name femur\r\n     direction 0 -1 0\r\n     length 4\r\n"
    "     axis 0 0 90 XYZ\r\n    dof rx rz\r\n    limits (-160.0 20.0)\r\n           (-70.0 70.0)\r\n  end\r\n"
    "  begin\r\n     id 2\r\n     name foot\r\n     direction 0 0 1\r\n     length 1\r\n"
    "     axis 0 0 0 XYZ\r\n    dof rx\r\n    limits (-45.0 90.0)\r\n  end\r\n"
    ":hierarchy\r\n  begin\r\n    root femur\r\n    femur foot\r\n  end\r\n";

// Header with the Latin-1 byte 0xFC of HDM05 files, LF and CRLF mixed.
const std::string kAmc = std::string("#!OML:ASF X:\\f\xfcr Bonn\\x.ASF\r\n") +
                         ":FULLY-SPECIFIED\r\n:DEGREES\r\n"
                         "1\n"
                         "root 1 10 2 0 0 0\r\nfemur 0 0\r\nfoot 0\r\n"
                         "2\r\n"
                         "root 1 10 2 0 90 0\r\nfemur 90 0\r\nfoot 0\r\n";

TEST(AsfAmcImportTest, ParsesSkeletonUnitsAndHierarchy) {
  auto skel = ParseAsf(kAsf, "test.asf");
  ASSERT_TRUE(skel.ok()) << skel.status();
  EXPECT_NEAR(skel->metres_per_unit, 0.056444, 1e-5);
  ASSERT_EQ(skel->bones.size(), 2u);
  EXPECT_EQ(skel->bones[1].parent, 0);
  EXPECT_EQ(skel->bones[0].dofs, (std::vector<int>{0, 2}));
}

TEST(AsfAmcImportTest, MotionFollowsAcclaimConvention) {
  auto skel = ParseAsf(kAsf, "test.asf");
  ASSERT_TRUE(skel.ok()) << skel.status();
  auto m = ParseAmc(kAmc, *skel, "test.amc");
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_EQ(m->num_frames, 2);
  // root, femur, foot, foot_end.
  ASSERT_EQ(m->num_joints(), 4);
  EXPECT_EQ(m->names[3], "foot_end");
  EXPECT_EQ(m->fps, 120.0);
  SkeletonPose pose;
  ComputePose(*m, 0, &pose);
  EXPECT_LT((pose.positions[0] - Eigen::Vector3d(1, 10, 2)).norm(), 1e-12);
  EXPECT_LT((pose.positions[2] - Eigen::Vector3d(1, 6, 2)).norm(), 1e-12);  // femur end
  EXPECT_LT((pose.positions[3] - Eigen::Vector3d(1, 6, 3)).norm(), 1e-12);  // toe
  // Frame 1: femur rx = 90 in its axis frame C = Rz(90), i.e. a rotation of
  // 90 degrees about world +Y; the root also turns 90 about Y. The bone
  // direction (down) is unchanged by both; the foot (+Z) turns twice: -Z.
  ComputePose(*m, 1, &pose);
  EXPECT_LT((pose.positions[2] - Eigen::Vector3d(1, 6, 2)).norm(), 1e-9);
  EXPECT_LT((pose.positions[3] - Eigen::Vector3d(1, 6, 1)).norm(), 1e-9);
}

TEST(AsfAmcImportTest, MalformedInputNamesFileAndLine) {
  auto skel = ParseAsf(kAsf, "test.asf");
  ASSERT_TRUE(skel.ok()) << skel.status();
  const std::string wrong_count = absl::StrReplaceAll(kAmc, {{"femur 90 0\r\n", "femur 90\r\n"}});
  auto m = ParseAmc(wrong_count, *skel, "bad.amc");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(std::string(m.status().message()).find("bad.amc:10: bone 'femur' has 1 values, expected 2"),
            std::string::npos)
      << m.status();
  const std::string nan = absl::StrReplaceAll(kAmc, {{"femur 90 0", "femur nan 0"}});
  m = ParseAmc(nan, *skel, "bad.amc");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(std::string(m.status().message()).find("bad.amc:10: 'nan' is not a finite number"), std::string::npos)
      << m.status();
  const std::string unknown = absl::StrReplaceAll(kAmc, {{"foot 0\r\n2", "tibia 0\r\n2"}});
  m = ParseAmc(unknown, *skel, "bad.amc");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(std::string(m.status().message()).find("bone 'tibia' is not in the skeleton"), std::string::npos);
  auto bad_asf = ParseAsf(absl::StrReplaceAll(kAsf, {{"femur foot", "femur shin"}}), "bad.asf");
  ASSERT_FALSE(bad_asf.ok());
  EXPECT_NE(std::string(bad_asf.status().message()).find("unknown bone 'shin'"), std::string::npos);
}

}  // namespace
}  // namespace motionprior::motion
