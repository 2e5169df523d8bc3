// What every program shares (tools/support/program.h): the exit-code table,
// the flag spelling, the progress line.
#include "tools/support/program.h"

#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "tests/support/test_support.h"

namespace motionprior::program {
namespace {

TEST(ProgramTest, ExitCodesFollowTheDocumentedTable) {
  EXPECT_EQ(ExitCodeFor(absl::OkStatus()), 0);
  EXPECT_EQ(ExitCodeFor(absl::UnknownError("x")), 1);
  EXPECT_EQ(ExitCodeFor(absl::InvalidArgumentError("x")), 2);
  EXPECT_EQ(ExitCodeFor(absl::FailedPreconditionError("x")), 2);
  EXPECT_EQ(ExitCodeFor(absl::OutOfRangeError("x")), 2);
  EXPECT_EQ(ExitCodeFor(absl::DataLossError("x")), 2);  // a corrupt file is bad input
  EXPECT_EQ(ExitCodeFor(absl::InternalError("x")), 1);
  EXPECT_EQ(ExitCodeFor(absl::NotFoundError("x")), 3);
  EXPECT_EQ(ExitCodeFor(absl::UnavailableError("x")), 4);
  EXPECT_EQ(ExitCodeFor(absl::DeadlineExceededError("x")), 4);
  EXPECT_EQ(ExitCodeFor(absl::ResourceExhaustedError("x")), 5);
}

TEST(ProgramTest, SnakeCaseLongFlagsBecomeKebabCase) {
  EXPECT_EQ(CanonicalFlagSpelling("--per_frame_start"), "--per-frame-start");
  EXPECT_EQ(CanonicalFlagSpelling("--body_model=models/open_body.npz"), "--body-model=models/open_body.npz");
  EXPECT_EQ(CanonicalFlagSpelling("--out=runs/my_run"), "--out=runs/my_run");  // values keep their underscores
  EXPECT_EQ(CanonicalFlagSpelling("runs/my_run"), "runs/my_run");
  EXPECT_EQ(CanonicalFlagSpelling("-q"), "-q");
  EXPECT_EQ(CanonicalFlagSpelling("--"), "--");
  EXPECT_EQ(CanonicalFlagSpelling("--already-kebab"), "--already-kebab");
}

// Runs ParseCommandLine on `arguments` (without the program name).
std::optional<int> Parse(CLI::App& app, std::vector<std::string> arguments) {
  arguments.insert(arguments.begin(), "program");
  std::vector<char*> argv;
  for (std::string& a : arguments) argv.push_back(a.data());
  return ParseCommandLine(app, static_cast<int>(argv.size()), argv.data());
}

TEST(ProgramTest, ParsesBothSpellingsAndRefusesUnknownFlagsWithCodeTwo) {
  CLI::App app{"test"};
  std::string body_model, positional;
  int threads = 0;
  app.add_option("--body-model", body_model);
  app.add_option("--threads", threads);
  app.add_option("input", positional);
  EXPECT_FALSE(Parse(app, {"--body_model", "a_b.npz", "--threads=3", "x_y"}).has_value());
  EXPECT_EQ(body_model, "a_b.npz");
  EXPECT_EQ(threads, 3);
  EXPECT_EQ(positional, "x_y");
  EXPECT_FALSE(Parse(app, {"--body-model=c.npz"}).has_value());
  EXPECT_EQ(body_model, "c.npz");
  EXPECT_EQ(Parse(app, {"--no-such-flag"}), std::optional<int>(kExitInvalid));
  EXPECT_EQ(Parse(app, {"--threads", "many"}), std::optional<int>(kExitInvalid));
  EXPECT_EQ(Parse(app, {"--help"}), std::optional<int>(kExitOk));
}

TEST(ProgramTest, OnOffFlagSetsEitherWayOrNotAtAllAndRefusesBoth) {
  std::optional<bool> value;
  auto make = [&value](CLI::App& app) {
    AddOnOffFlag(app, "per-frame-start", [&value](bool on) { value = on; }, "on", "off");
  };
  {
    CLI::App app{"test"};
    make(app);
    EXPECT_FALSE(Parse(app, {}).has_value());
    EXPECT_FALSE(value.has_value());  // neither given: the caller's default stands
    EXPECT_EQ(app.help().find("{false}"), std::string::npos) << app.help();
  }
  for (auto [flag, expected] : {std::pair{"--per-frame-start", true}, std::pair{"--no-per-frame-start", false},
                                std::pair{"--per_frame_start", true}}) {
    CLI::App app{"test"};
    make(app);
    value.reset();
    EXPECT_FALSE(Parse(app, {flag}).has_value()) << flag;
    EXPECT_EQ(value, std::optional<bool>(expected)) << flag;
  }
  CLI::App app{"test"};
  make(app);
  EXPECT_EQ(Parse(app, {"--per-frame-start", "--no-per-frame-start"}), std::optional<int>(kExitInvalid));
}

TEST(ProgramTest, ProgressLineInALogPrintsEachTenthOnceAndEachNewLabel) {
  testing::TempDir dir;
  const std::string path = dir.File("progress.txt");
  std::FILE* out = std::fopen(path.c_str(), "w");
  ASSERT_NE(out, nullptr);
  {
    ProgressBar bar(out);
    for (int i = 0; i <= 100; ++i) bar.Update(i / 100.0, "fit", "detail");
    bar.Update(1.0, "done");
    bar.Update(7.0, "done");  // clamped: still the end, not a new line
  }
  std::fclose(out);
  const std::string text = testing::ReadAll(path);
  int lines = 0;
  for (char c : text) lines += c == '\n';
  EXPECT_EQ(lines, 12) << text;  // 0 %, 10 %, ..., 100 % with "fit", then "done"
  EXPECT_NE(text.find("[###############...............]  50% fit detail\n"), std::string::npos) << text;
  EXPECT_NE(text.find("[##############################] 100% done\n"), std::string::npos) << text;
}

}  // namespace
}  // namespace motionprior::program
