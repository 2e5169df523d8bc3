#include "server/unparsable_request_interceptor.h"

#include <spdlog/spdlog.h>

#include <string>

#include "server/safe_text.h"

namespace motionprior::server {
namespace {

using grpc::experimental::InterceptionHookPoints;

class UnparsableRequestInterceptor : public grpc::experimental::Interceptor {
 public:
  explicit UnparsableRequestInterceptor(grpc::experimental::ServerRpcInfo* info) : info_(info) {}

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    // A unary call always carries a message: none after receiving means it
    // did not parse.
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_MESSAGE) &&
        methods->GetRecvMessage() == nullptr) {
      unparsable_ = true;
    }
    if (unparsable_ && methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS)) {
      const grpc::Status status = methods->GetSendStatus();
      if (status.error_code() == grpc::StatusCode::INTERNAL && status.error_message().empty()) {
        const std::string method = info_->method();
        const std::string message =
            "the request could not be parsed as " + method +
            "'s request message: a string field holds invalid UTF-8 (send such text as bytes, or encode it), or "
            "the bytes are not that protobuf message";
        spdlog::info("rpc method={} status=INVALID_ARGUMENT error=\"{}\"", SafeText(method), message);
        methods->ModifySendStatus(grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, message));
      }
    }
    methods->Proceed();
  }

 private:
  grpc::experimental::ServerRpcInfo* info_;  // Owned by gRPC; outlives the interceptor.
  bool unparsable_ = false;
};

}  // namespace

grpc::experimental::Interceptor* UnparsableRequestInterceptorFactory::CreateServerInterceptor(
    grpc::experimental::ServerRpcInfo* info) {
  if (info->type() != grpc::experimental::ServerRpcInfo::Type::UNARY) return nullptr;
  return new UnparsableRequestInterceptor(info);
}

}  // namespace motionprior::server
