// File: safe_text.h
//
// Text that came from a caller, made fit to echo in an error message or a log
// line: control characters (a newline would forge a log line) escaped as
// \xNN, and anything past `max_bytes` cut at a UTF-8 boundary with a note of
// how much was left out (a 32 MB job_id used to come back as a 32 MB message,
// which the client then refused as oversized metadata, and as a 32 MB log
// line per call).
//
//   spdlog::info("job name={}", SafeText(request.name()));
//   return grpc::Status(code, SafeText(status.message(), kMaxStatusMessageBytes));
#ifndef MOTIONPRIOR_SERVER_SAFE_TEXT_H_
#define MOTIONPRIOR_SERVER_SAFE_TEXT_H_

#include <cstddef>
#include <string>

#include "absl/strings/string_view.h"

namespace motionprior::server {

// Status messages stay well inside gRPC's default 8 KiB metadata limit.
inline constexpr size_t kMaxStatusMessageBytes = 2048;

std::string SafeText(absl::string_view text, size_t max_bytes = 256);

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_SAFE_TEXT_H_
