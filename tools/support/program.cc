#include "tools/support/program.h"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace motionprior::program {

int ExitCodeFor(const absl::Status& status) {
  switch (status.code()) {
    case absl::StatusCode::kOk:
      return kExitOk;
    case absl::StatusCode::kInvalidArgument:
    case absl::StatusCode::kFailedPrecondition:
    case absl::StatusCode::kOutOfRange:
    case absl::StatusCode::kDataLoss:  // a corrupt or truncated file
      return kExitInvalid;
    case absl::StatusCode::kNotFound:
      return kExitNotFound;
    case absl::StatusCode::kUnavailable:
    case absl::StatusCode::kDeadlineExceeded:
      return kExitUnavailable;
    case absl::StatusCode::kResourceExhausted:
      return kExitLimit;
    default:
      return kExitError;
  }
}

int Fail(absl::string_view program, const absl::Status& status) {
  std::fprintf(stderr, "%.*s: %s: %.*s\n", static_cast<int>(program.size()), program.data(),
               absl::StatusCodeToString(status.code()).c_str(), static_cast<int>(status.message().size()),
               status.message().data());
  return ExitCodeFor(status);
}

std::string CanonicalFlagSpelling(absl::string_view argument) {
  std::string out(argument);
  if (out.size() < 3 || out[0] != '-' || out[1] != '-') return out;
  const size_t name_end = std::min(out.find('='), out.size());
  std::replace(out.begin() + 2, out.begin() + static_cast<std::ptrdiff_t>(name_end), '_', '-');
  return out;
}

void AddOnOffFlag(CLI::App& app, const std::string& name, std::function<void(bool)> set,
                  const std::string& on_help, const std::string& off_help) {
  CLI::Option* on = app.add_flag_callback("--" + name, [set] { set(true); }, on_help);
  app.add_flag_callback("--no-" + name, [set] { set(false); }, off_help)->excludes(on);
}

std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  // CLI11 takes the arguments in reverse order, without the program name.
  std::vector<std::string> arguments;
  bool options_ended = false;
  for (int i = 1; i < argc; ++i) {
    const absl::string_view argument = argv[i];
    if (argument == "--") options_ended = true;
    arguments.push_back(options_ended ? std::string(argument) : CanonicalFlagSpelling(argument));
  }
  std::reverse(arguments.begin(), arguments.end());
  if (app.get_name().empty() && argc > 0) app.name(argv[0]);  // the usage line names the program
  try {
    app.parse(arguments);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitInvalid;
  }
  return std::nullopt;
}

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string one, five, fifteen;
  in >> one >> five >> fifteen;
  return in ? absl::StrCat(one, " ", five, " ", fifteen) : "unknown";
}

ProgressBar::ProgressBar(std::FILE* out) : out_(out), terminal_(isatty(fileno(out)) != 0) {}

ProgressBar::~ProgressBar() { Done(); }

void ProgressBar::Update(double fraction, absl::string_view label, absl::string_view detail) {
  fraction = std::isfinite(fraction) ? std::clamp(fraction, 0.0, 1.0) : 0.0;
  const int decile = static_cast<int>(std::floor(fraction * 10));
  if (!terminal_ && decile == last_decile_ && label == last_label_) return;
  last_decile_ = decile;
  last_label_ = std::string(label);
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(std::round(fraction * kWidth));
  std::string line =
      absl::StrFormat("[%s%s] %3.0f%%", std::string(filled, '#'), std::string(kWidth - filled, '.'), fraction * 100);
  if (!label.empty()) absl::StrAppend(&line, " ", label);
  if (!detail.empty()) absl::StrAppend(&line, " ", detail);
  if (terminal_) {
    std::fprintf(out_, "\r%-100s", line.c_str());
  } else {
    std::fprintf(out_, "%s\n", line.c_str());
  }
  std::fflush(out_);
  drawn_ = true;
}

void ProgressBar::Done() {
  if (terminal_ && drawn_) std::fprintf(out_, "\n");
  drawn_ = false;
}

}  // namespace motionprior::program
