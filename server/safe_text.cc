#include "server/safe_text.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace motionprior::server {

std::string SafeText(absl::string_view text, size_t max_bytes) {
  size_t keep = std::min(text.size(), max_bytes);
  // Do not split a UTF-8 sequence: back up over continuation bytes.
  if (keep < text.size()) {
    while (keep > 0 && (static_cast<unsigned char>(text[keep]) & 0xC0) == 0x80) --keep;
  }
  std::string out;
  out.reserve(keep + 16);
  for (size_t i = 0; i < keep; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c < 0x20 || c == 0x7F) {
      absl::StrAppendFormat(&out, "\\x%02x", c);
    } else {
      out.push_back(static_cast<char>(c));
    }
  }
  if (keep < text.size()) absl::StrAppend(&out, "... (", text.size() - keep, " more bytes)");
  return out;
}

}  // namespace motionprior::server
