// File: program.h
//
// What every motionprior program shares (the CLI, the server's main, the
// offline tools, the benchmarks): one table of exit codes, one way to report
// a failed status, one command-line parse, one progress line. Torch-free and
// gRPC-free, so the light client links it too.
//
//   int main(int argc, char** argv) {
//     CLI::App app{"..."};
//     ...
//     if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
//     auto corpus = motion::LoadCorpus(path);
//     if (!corpus.ok()) return program::Fail("motionprior-evaluate", corpus.status());
//   }
#ifndef MOTIONPRIOR_TOOLS_SUPPORT_PROGRAM_H_
#define MOTIONPRIOR_TOOLS_SUPPORT_PROGRAM_H_

#include <cstdio>
#include <functional>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace CLI {
class App;
}  // namespace CLI

namespace motionprior::program {

// Exit codes of every program, documented once in docs/api.md ("Exit codes").
enum ExitCode : int {
  kExitOk = 0,
  kExitError = 1,         // anything not below
  kExitInvalid = 2,       // INVALID_ARGUMENT, FAILED_PRECONDITION, OUT_OF_RANGE, DATA_LOSS: a bad flag, value or file
  kExitNotFound = 3,      // NOT_FOUND: a missing file
  kExitUnavailable = 4,   // UNAVAILABLE, DEADLINE_EXCEEDED: the server unreachable or too slow
  kExitLimit = 5,         // RESOURCE_EXHAUSTED: over a limit
  kExitNotServing = 6,    // health not SERVING
  kExitJobFailed = 7,     // a completion job FAILED
  kExitJobCancelled = 8,  // a completion job was CANCELLED
};

// The exit code for `status` (OK: 0).
int ExitCodeFor(const absl::Status& status);

// Prints "<program>: <CODE>: <message>" on stderr; returns ExitCodeFor(status).
int Fail(absl::string_view program, const absl::Status& status);

// Long option names have one spelling, kebab-case (--per-frame-start); the
// snake_case spelling of earlier releases (--per_frame_start) still parses,
// as a hidden alias. Returns the argument with '_' in its name (before any
// '=') turned into '-', or unchanged when it is not a long option.
std::string CanonicalFlagSpelling(absl::string_view argument);

// Parses argv into `app` (after CanonicalFlagSpelling of each argument up to
// a lone "--"). Returns nothing when the program should go on; otherwise the
// code to exit with: 0 after --help, kExitInvalid after a parse error (its
// message printed on stderr).
std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv);

// A switch with both spellings, --NAME and --no-NAME, that exclude each
// other; `set` is called with true or false for whichever is given and not at
// all when neither is (so the caller's default, or a server's, stands).
// CLI11's own "--NAME,!--no-NAME" prints a "{false}" default in the help
// whatever the default is.
void AddOnOffFlag(CLI::App& app, const std::string& name, std::function<void(bool)> set,
                  const std::string& on_help, const std::string& off_help);

// "1.23 0.98 0.75" from /proc/loadavg ("unknown" where there is none): the
// machine's load, printed beside timings.
std::string LoadAverage();

// One progress line: redrawn in place on a terminal; elsewhere (a log, a pipe)
// printed as a line per tenth of the work, per change of label and at the end.
class ProgressBar {
 public:
  explicit ProgressBar(std::FILE* out = stderr);
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;
  ~ProgressBar();

  // `fraction` of the work done (clamped to [0, 1]); `label` a short stage
  // name; `detail` the rest of the line (counts, losses, time left).
  void Update(double fraction, absl::string_view label, absl::string_view detail = "");
  // Ends the line (a no-op when nothing was drawn).
  void Done();

 private:
  std::FILE* out_;
  bool terminal_;
  bool drawn_ = false;
  int last_decile_ = -1;
  std::string last_label_;
};

}  // namespace motionprior::program

#endif  // MOTIONPRIOR_TOOLS_SUPPORT_PROGRAM_H_
