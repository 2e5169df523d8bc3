// File: grpc_status.h
//
// The one mapping from absl::Status (core's error type) to grpc::Status.
// absl::StatusCode mirrors google.rpc.Code number for number, so the code is
// carried over unchanged and the message kept; an OK status never comes from
// a failure (an unknown code becomes UNKNOWN, not OK). The message leaves
// through SafeText (safe_text.h): at most kMaxStatusMessageBytes, control
// characters escaped.
#ifndef MOTIONPRIOR_SERVER_GRPC_STATUS_H_
#define MOTIONPRIOR_SERVER_GRPC_STATUS_H_

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace motionprior::server {

grpc::Status ToGrpcStatus(const absl::Status& status);

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_GRPC_STATUS_H_
