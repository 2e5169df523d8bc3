// File: request_log.h
//
// RequestLog: one spdlog line per RPC when it ends:
//   rpc id=42 method=Decode peer=ipv4:127.0.0.1:5890 status=OK latency_ms=1.23
//   rpc id=43 method=Encode ... status=INVALID_ARGUMENT latency_ms=0.10 error="motion.timestamps_s[3]: ..."
// The id is the client's "x-request-id" metadata when present, else a
// server-wide counter.
#ifndef MOTIONPRIOR_SERVER_REQUEST_LOG_H_
#define MOTIONPRIOR_SERVER_REQUEST_LOG_H_

#include <grpcpp/server_context.h>
#include <grpcpp/support/status.h>

#include <chrono>
#include <string>

#include "absl/status/status.h"

namespace motionprior::server {

class RequestLog {
 public:
  RequestLog(grpc::ServerContext* context, const char* method);
  // Converts, logs and returns the status of the call.
  grpc::Status Finish(const absl::Status& status);

 private:
  grpc::ServerContext* context_;  // Not owned.
  const char* method_;
  std::string id_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_REQUEST_LOG_H_
