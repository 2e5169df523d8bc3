#include "core/motion/text_input.h"

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace motionprior::motion {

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
