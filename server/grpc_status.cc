#include "server/grpc_status.h"

#include <string>

#include "server/safe_text.h"

namespace motionprior::server {

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  const int code = static_cast<int>(status.code());
  // grpc::StatusCode spans 0..16 (OK .. UNAUTHENTICATED), as absl's does.
  const grpc::StatusCode grpc_code =
      (code > 0 && code <= 16) ? static_cast<grpc::StatusCode>(code) : grpc::StatusCode::UNKNOWN;
  // Messages echo what callers sent: bounded and escaped on the way out.
  return grpc::Status(grpc_code, SafeText(status.message(), kMaxStatusMessageBytes));
}

}  // namespace motionprior::server
