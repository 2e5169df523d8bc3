#include "server/grpc_status.h"

#include <string>

namespace motionprior::server {

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  const int code = static_cast<int>(status.code());
  // grpc::StatusCode spans 0..16 (OK .. UNAUTHENTICATED), as absl's does.
  const grpc::StatusCode grpc_code =
      (code > 0 && code <= 16) ? static_cast<grpc::StatusCode>(code) : grpc::StatusCode::UNKNOWN;
  return grpc::Status(grpc_code, std::string(status.message()));
}

}  // namespace motionprior::server
