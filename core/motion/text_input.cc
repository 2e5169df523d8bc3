#include "core/motion/text_input.h"

#include <zlib.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace motionprior::motion {

absl::StatusOr<std::string> ReadMaybeGzippedFile(const std::string& path) {
  // gzread passes files without the gzip header through unchanged.
  gzFile file = gzopen(path.c_str(), "rb");
  if (file == nullptr) {
    return absl::NotFoundError(absl::StrCat(path, ": cannot open (", std::strerror(errno), ")"));
  }
  gzbuffer(file, 1 << 17);
  std::string out;
  char buffer[1 << 16];
  while (true) {
    const int n = gzread(file, buffer, sizeof(buffer));
    if (n < 0) {
      int code = 0;
      const std::string message = gzerror(file, &code);
      gzclose(file);
      return absl::DataLossError(absl::StrCat(path, ": read failed (", message, ")"));
    }
    if (n == 0) break;
    out.append(buffer, n);
  }
  // A truncated gzip stream reads as a short file; gzclose reports it.
  const int close_code = gzclose(file);
  if (close_code != Z_OK && close_code != Z_BUF_ERROR) {
    return absl::DataLossError(absl::StrCat(path, ": gzip stream is damaged (code ", close_code, ")"));
  }
  return out;
}

bool LineCursor::Next() {
  if (pos_ >= text_.size()) return false;
  size_t end = text_.find('\n', pos_);
  if (end == absl::string_view::npos) end = text_.size();
  line_ = text_.substr(pos_, end - pos_);
  while (!line_.empty() && (line_.back() == '\r' || line_.back() == ' ' || line_.back() == '\t'))
    line_.remove_suffix(1);
  pos_ = end + 1;
  ++line_number_;
  return true;
}

std::vector<absl::string_view> LineCursor::Tokens() const {
  return absl::StrSplit(line_, absl::ByAnyChar(" \t"), absl::SkipEmpty());
}

bool ParseFiniteDouble(absl::string_view token, double* value) {
  if (token.empty() || token.size() > 64) return false;
  char buffer[65];
  std::memcpy(buffer, token.data(), token.size());
  buffer[token.size()] = '\0';
  char* end = nullptr;
  *value = std::strtod(buffer, &end);
  return end == buffer + token.size() && std::isfinite(*value);
}

}  // namespace motionprior::motion
