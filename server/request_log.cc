#include "server/request_log.h"

#include <spdlog/spdlog.h>

#include <atomic>

#include "absl/status/status.h"
#include "server/grpc_status.h"
#include "server/safe_text.h"

namespace motionprior::server {
namespace {
std::atomic<uint64_t> next_request_id{1};
}  // namespace

RequestLog::RequestLog(grpc::ServerContext* context, const char* method)
    : context_(context), method_(method), start_(std::chrono::steady_clock::now()) {
  const auto& metadata = context->client_metadata();
  if (auto it = metadata.find("x-request-id"); it != metadata.end()) {
    id_ = SafeText(absl::string_view(it->second.data(), it->second.size()), 64);
  } else {
    id_ = std::to_string(next_request_id.fetch_add(1));
  }
}

grpc::Status RequestLog::Finish(const absl::Status& status) {
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  const std::string code = absl::StatusCodeToString(status.code());
  if (status.ok()) {
    spdlog::info("rpc id={} method={} peer={} status=OK latency_ms={:.3f}", id_, method_, context_->peer(), ms);
  } else {
    spdlog::warn("rpc id={} method={} peer={} status={} latency_ms={:.3f} error=\"{}\"", id_, method_,
                 context_->peer(), code, ms, SafeText(status.message(), kMaxStatusMessageBytes));
  }
  return ToGrpcStatus(status);
}

}  // namespace motionprior::server
