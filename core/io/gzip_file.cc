#include "core/io/gzip_file.h"

#include <zlib.h>

#include <cerrno>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace motionprior::io {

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

}  // namespace motionprior::io
