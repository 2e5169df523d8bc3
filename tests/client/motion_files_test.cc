// The CLI's motion and latents readers (client/cli/motion_files.h) on
// malformed files: each is an INVALID_ARGUMENT naming the file and the field,
// never an abort (issue 18: "fps": "30", a numeric rotation_format or name,
// JSON nested 200,000 levels all crashed `motionprior encode`).
#include "client/cli/motion_files.h"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "tests/support/test_support.h"

namespace motionprior {
namespace {

// One frame of a valid 6D motion, as JSON members (without braces).
std::string ValidMembers() {
  std::string rotations = "[[";
  for (int j = 0; j < 20; ++j) rotations += std::string(j > 0 ? "," : "") + "[1,0,0,0,1,0]";
  rotations += "]]";
  return "\"rotations\": " + rotations + ", \"translation\": [[0, 0.9, 0]]";
}

class MotionFilesTest : public ::testing::Test {
 protected:
  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = dir_.File(name);
    std::ofstream(path, std::ios::binary) << text;
    return path;
  }
  void ExpectInvalid(const absl::Status& status, const std::string& fragment) {
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
    EXPECT_NE(std::string(status.message()).find(fragment), std::string::npos)
        << "\"" << status.message() << "\" does not contain \"" << fragment << "\"";
  }
  testing::TempDir dir_;
};

TEST_F(MotionFilesTest, ValidJsonMotionReads) {
  auto motion = cli::ReadMotionFile(Write("ok.json", "{" + ValidMembers() + ", \"fps\": 30, \"name\": \"walk\"}"));
  ASSERT_TRUE(motion.ok()) << motion.status();
  EXPECT_EQ(motion->name, "walk");
  EXPECT_DOUBLE_EQ(motion->fps, 30.0);
  EXPECT_EQ(motion->timestamps_s.size(), 1u);
}

TEST_F(MotionFilesTest, WrongTypesNameTheField) {
  ExpectInvalid(cli::ReadMotionFile(Write("fps.json", "{" + ValidMembers() + ", \"fps\": \"30\"}")).status(),
                "\"fps\" must be a number, got string");
  ExpectInvalid(
      cli::ReadMotionFile(Write("format.json", "{" + ValidMembers() + ", \"fps\": 30, \"rotation_format\": 6}"))
          .status(),
      "\"rotation_format\" must be a string, got number");
  ExpectInvalid(cli::ReadMotionFile(Write("name.json", "{" + ValidMembers() + ", \"fps\": 30, \"name\": 7}")).status(),
                "\"name\" must be a string, got number");
  ExpectInvalid(cli::ReadMotionFile(Write("betas.json", "{" + ValidMembers() + ", \"fps\": 30, \"betas\": \"x\"}"))
                    .status(),
                "betas");
  ExpectInvalid(cli::ReadMotionFile(Write("array.json", "[1, 2, 3]")).status(), "expected a JSON object");
}

TEST_F(MotionFilesTest, DeeplyNestedJsonIsRefused) {
  const int depth = 200000;
  const std::string nested = std::string(depth, '[') + "0" + std::string(depth, ']');
  const std::string path = Write("deep.json", "{\"rotations\": " + nested + ", \"translation\": [[0,0,0]], \"fps\": 30}");
  const absl::Status status = cli::ReadMotionFile(path).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
  EXPECT_NE(std::string(status.message()).find("deep.json"), std::string::npos) << status;
}

TEST_F(MotionFilesTest, LatentsJsonWrongTypesNameTheField) {
  const std::string z = "\"z\": {\"shape\": [1, 2], \"values\": [0.5, -0.5]}";
  auto ok = cli::ReadLatentsFile(Write("ok.json", "{" + z + ", \"duration_s\": 2, \"model_version\": \"v\"}"));
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_DOUBLE_EQ(ok->duration_s, 2.0);
  EXPECT_EQ(ok->model_version, "v");
  ExpectInvalid(cli::ReadLatentsFile(Write("dur.json", "{" + z + ", \"duration_s\": \"2\"}")).status(),
                "\"duration_s\" must be a number");
  ExpectInvalid(cli::ReadLatentsFile(Write("nodur.json", "{" + z + "}")).status(), "missing \"duration_s\"");
  ExpectInvalid(cli::ReadLatentsFile(Write("ver.json", "{" + z + ", \"duration_s\": 2, \"model_version\": 3}")).status(),
                "\"model_version\" must be a string");
  ExpectInvalid(cli::ReadLatentsFile(Write("shape.json", "{\"z\": {\"shape\": \"x\", \"values\": []}, \"duration_s\": 2}"))
                    .status(),
                "\"z\"");
}

}  // namespace
}  // namespace motionprior
