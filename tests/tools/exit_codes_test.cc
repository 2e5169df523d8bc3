// Every program keeps the documented exit codes (docs/api.md "Exit codes"):
// a file that is not there exits 3, a flag that does not exist exits 2, and
// the snake_case spelling of a flag still parses (it reaches the same missing
// file, so it exits 3, not 2).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "absl/strings/str_replace.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

struct Program {
  std::string binary;        // as built
  std::string missing_file;  // arguments that name a file that is not there ({missing}, {dir})
};

std::vector<Program> Programs() {
  const std::string tools = MOTIONPRIOR_TOOLS_DIR;
  return {
      {MOTIONPRIOR_CLI_BINARY, "--target 127.0.0.1:1 encode {missing}.json -o {dir}/x.npz"},
      {MOTIONPRIOR_SERVER_BINARY, "--address 127.0.0.1:0 --config {missing}.json"},
      {tools + "/motionprior-body", "--model {missing}.npz"},
      {tools + "/motionprior-build-body-model", "--data {missing} --out {dir}/body.npz"},
      {tools + "/motionprior-render-body", "--model {missing}.npz --out {dir}/body.png"},
      {tools + "/motionprior-import", "{missing}.bvh --npz {dir}/x.npz"},
      {tools + "/motionprior-build-corpus", "--inspect {missing}.npz"},
      {tools + "/motionprior-corpus-stats", "--corpus {missing}.npz"},
      {tools + "/motionprior-train", "--body-model {missing}.npz --out {dir}/run"},
      {tools + "/motionprior-export-weights", "{missing}.ckpt {dir}/out.ckpt"},
      {tools + "/motionprior-evaluate", "--body-model {missing}.npz --checkpoint {missing}.ckpt"},
      {tools + "/motionprior-encode-file", "{missing}.bvh -o {dir}/z.npz --target 127.0.0.1:1"},
      {tools + "/motionprior-train-init-encoder", "--prior {missing}.ckpt --out {dir}/init"},
      {tools + "/motionprior-evaluate-completion", "--body-model {missing}.npz"},
      {tools + "/motionprior-sample-clouds", "{missing}.npz -o {dir}/clouds.npz"},
      {tools + "/motionprior-complete", "{missing}.npz -o {dir}/x.npz"},
      {tools + "/motionprior-train-sequence-prior", "--body-model {missing}.npz --out {dir}/seq"},
      {tools + "/motionprior-evaluate-sampling", "--checkpoint {missing}.ckpt --body-model {missing}.npz"},
      {tools + "/motionprior-render", "{missing}.npz -o {dir}/x.png"},
  };
}

class ExitCodesTest : public ::testing::Test {
 protected:
  int Run(const std::string& binary, const std::string& arguments) {
    const std::string expanded =
        absl::StrReplaceAll(arguments, {{"{missing}", dir_.File("not_here")}, {"{dir}", dir_.path()}});
    return testing::RunShell(binary + " " + expanded + " > " + dir_.File("out.txt") + " 2>&1");
  }
  std::string Output() { return testing::ReadAll(dir_.File("out.txt")); }

  testing::TempDir dir_;
};

TEST_F(ExitCodesTest, AMissingFileExitsThree) {
  for (const Program& p : Programs()) {
    EXPECT_EQ(Run(p.binary, p.missing_file), 3) << p.binary << " " << p.missing_file << "\n" << Output();
  }
}

TEST_F(ExitCodesTest, AnUnknownFlagExitsTwo) {
  for (const Program& p : Programs()) {
    EXPECT_EQ(Run(p.binary, "--no-such-flag 1"), 2) << p.binary << "\n" << Output();
  }
}

TEST_F(ExitCodesTest, HelpExitsZero) {
  for (const Program& p : Programs()) {
    EXPECT_EQ(Run(p.binary, "--help"), 0) << p.binary << "\n" << Output();
    EXPECT_NE(Output().find("Usage"), std::string::npos) << p.binary << "\n" << Output();
  }
}

TEST_F(ExitCodesTest, OldSnakeCaseSpellingsStillParse) {
  const std::string tools = MOTIONPRIOR_TOOLS_DIR;
  // Each reaches the missing file named through the old spelling: 3, not an unknown flag's 2.
  EXPECT_EQ(Run(tools + "/motionprior-train", "--body_model {missing}.npz --out {dir}/run"), 3) << Output();
  EXPECT_EQ(Run(tools + "/motionprior-train-sequence-prior", "--body_model {missing}.npz"), 3) << Output();
  EXPECT_EQ(Run(MOTIONPRIOR_CLI_BINARY, "--target 127.0.0.1:1 --timeout_s 1 encode {missing}.json -o {dir}/x.npz"), 3)
      << Output();
  EXPECT_EQ(Run(MOTIONPRIOR_SERVER_BINARY, "--address 127.0.0.1:0 --log_level warn --config {missing}.json"), 3)
      << Output();
}

}  // namespace
}  // namespace motionprior
