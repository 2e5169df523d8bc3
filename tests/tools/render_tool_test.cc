// motionprior-render as a user runs it: a BodyMotion .npz and a BVH file of
// it become one PNG with a row per motion and view; a capture file without
// its rig is refused with the flag to give.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>

#include "core/body/body_model.h"
#include "core/body/smpl_skeleton.h"
#include "core/motion/body_motion_io.h"
#include "core/motion/bvh_export.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

const std::string kSource = MOTIONPRIOR_SOURCE_DIR;

// Width and height from a PNG's IHDR chunk.
std::pair<uint32_t, uint32_t> PngSize(const std::string& bytes) {
  auto be32 = [&](size_t at) {
    return (uint32_t(uint8_t(bytes[at])) << 24) | (uint32_t(uint8_t(bytes[at + 1])) << 16) |
           (uint32_t(uint8_t(bytes[at + 2])) << 8) | uint32_t(uint8_t(bytes[at + 3]));
  };
  EXPECT_GE(bytes.size(), 24u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
  return {be32(16), be32(20)};
}

TEST(RenderToolTest, DrawsARowPerMotionAndView) {
  testing::TempDir dir;
  auto body = body::BodyModel::Load(kSource + "/models/open_body.npz");
  ASSERT_TRUE(body.ok()) << body.status();
  const motion::BodyMotion m = testing::SyntheticMotion(31, 30.0, 5);
  ASSERT_TRUE(motion::WriteBodyMotionNpz(dir.File("m.npz"), m).ok());
  ASSERT_TRUE(motion::WriteBodyMotionBvh(dir.File("m.bvh"), m, *body).ok());
  // The BVH in the body's own skeleton, read with an identity joint map.
  std::string joints;
  for (const auto name : body::SmplJointNames()) {
    joints += (joints.empty() ? "\"" : ", \"") + std::string(name) + "\": \"" + std::string(name) + "\"";
  }
  ASSERT_EQ(testing::RunShell("mkdir -p " + dir.File("maps")), 0);
  std::ofstream(dir.File("maps/smpl_bvh.json"))
      << "{\"rig\": \"smpl_bvh\", \"units_to_metres\": 1.0, \"joints\": {" << joints << "}}";
  const std::string tool = std::string(MOTIONPRIOR_RENDER_BINARY) + " --model " + kSource + "/models/open_body.npz";
  std::string out;
  ASSERT_EQ(testing::RunShellLogged(tool + " " + dir.File("m.npz") + " " + dir.File("m.bvh") +
                                        " --rig smpl_bvh --joint-maps " + dir.File("maps") + " -o " +
                                        dir.File("strip.png") + " --frames 3 --tile-width 50 --tile-height 80",
                                    dir.File("log"), &out),
            0)
      << out;
  const auto [width, height] = PngSize(testing::ReadAll(dir.File("strip.png")));
  EXPECT_EQ(width, 150u);
  EXPECT_EQ(height, 2u * 2u * 80u) << "two motions, front and side";

  EXPECT_EQ(testing::RunShellLogged(tool + " " + dir.File("m.bvh") + " -o " + dir.File("x.png"), dir.File("log"), &out),
            2);
  EXPECT_NE(out.find("needs --rig"), std::string::npos) << out;
  EXPECT_EQ(testing::RunShellLogged(tool + " " + dir.File("m.npz") + " -o " + dir.File("x.png") + " --frames 0",
                                    dir.File("log"), &out),
            2);
  EXPECT_NE(out.find("frames"), std::string::npos) << out;
  EXPECT_EQ(testing::RunShellLogged(tool + " " + dir.File("m.npz") + " -o " + dir.File("x.png") + " --from 0.2 --to 0.6",
                                    dir.File("log"), &out),
            0)
      << out;
  EXPECT_EQ(testing::RunShellLogged(tool + " " + dir.File("m.npz") + " -o " + dir.File("x.png") + " --from 5",
                                    dir.File("log"), &out),
            2);
  EXPECT_NE(out.find("fewer than 2 frames between --from 5"), std::string::npos) << out;

  // The capture file's skeleton before its body, and the same as an animated
  // GIF: 31 frames at 30 fps is 1 s, 11 pictures at 10 fps, both motions' three
  // rows (skeleton, its body, the npz) side by side, front and side.
  ASSERT_EQ(testing::RunShellLogged(tool + " " + dir.File("m.bvh") + " " + dir.File("m.npz") +
                                        " --rig smpl_bvh --joint-maps " + dir.File("maps") + " --source -o " +
                                        dir.File("source.png") + " --gif " + dir.File("m.gif") +
                                        " --gif-fps 10 --frames 3 --tile-width 50 --tile-height 80",
                                    dir.File("log"), &out),
            0)
      << out;
  const auto [source_width, source_height] = PngSize(testing::ReadAll(dir.File("source.png")));
  EXPECT_EQ(source_width, 150u);
  EXPECT_EQ(source_height, 3u * 2u * 80u) << "the skeleton, its body and the npz, front and side";
  const std::string gif = testing::ReadAll(dir.File("m.gif"));
  ASSERT_GE(gif.size(), 13u);
  EXPECT_EQ(gif.substr(0, 6), "GIF89a");
  EXPECT_EQ(uint8_t(gif[6]) | (uint8_t(gif[7]) << 8), 3 * 2 * 50) << "three rows side by side, front and side";
  EXPECT_EQ(uint8_t(gif[8]) | (uint8_t(gif[9]) << 8), 80);
  EXPECT_NE(out.find("11 frames"), std::string::npos) << out;
  EXPECT_EQ(testing::RunShellLogged(tool + " " + dir.File("m.npz") + " --gif " + dir.File("y.gif") + " --gif-fps 100",
                                    dir.File("log"), &out),
            2);
  EXPECT_NE(out.find("--gif-fps: 2-50"), std::string::npos) << out;
  EXPECT_EQ(testing::RunShellLogged(tool + " " + dir.File("m.npz"), dir.File("log"), &out), 2);
  EXPECT_NE(out.find("nothing to write"), std::string::npos) << out;
}

}  // namespace
}  // namespace motionprior
