// File: text_input.h
//
// Reading capture files (whole files come from io::ReadMaybeGzippedFile in
// core/io/gzip_file.h, which gunzips `*.bvh.gz`, `*.amc.gz`): a line cursor that
// strips '\r' (CRLF files), tracks 1-based line numbers for messages and
// splits on spaces and tabs. Bytes are kept as they are, so a Latin-1 byte in
// a header (HDM05 AMC files) is harmless.
#ifndef MOTIONPRIOR_CORE_MOTION_TEXT_INPUT_H_
#define MOTIONPRIOR_CORE_MOTION_TEXT_INPUT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace motionprior::motion {


class LineCursor {
 public:
  explicit LineCursor(absl::string_view text) : text_(text) {}
  // Advances to the next line; false at the end of the text.
  bool Next();
  absl::string_view line() const { return line_; }
  int64_t line_number() const { return line_number_; }
  // The current line split on spaces and tabs.
  std::vector<absl::string_view> Tokens() const;

 private:
  absl::string_view text_;
  size_t pos_ = 0;
  absl::string_view line_;
  int64_t line_number_ = 0;
};

// Parses a decimal number (accepts ".5", "-.5", "1e-3"); false on garbage or
// a non-finite value.
bool ParseFiniteDouble(absl::string_view token, double* value);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_TEXT_INPUT_H_
