#include "server/rpc_metrics_interceptor.h"

#include <chrono>
#include <string>

namespace motionprior::server {
namespace {

using grpc::experimental::InterceptionHookPoints;

class RpcMetricsInterceptor : public grpc::experimental::Interceptor {
 public:
  RpcMetricsInterceptor(ServerMetrics* metrics, const char* method)
      : metrics_(metrics), method_(method != nullptr ? method : ""), start_(std::chrono::steady_clock::now()) {
    metrics_->RpcStarted(method_);
  }

  // gRPC destroys the interceptor when the call is over; a call that ended
  // without sending a status (the client cancelled it) counts as CANCELLED.
  ~RpcMetricsInterceptor() override {
    if (!finished_) Finish(static_cast<int>(grpc::StatusCode::CANCELLED));
  }

  void Intercept(grpc::experimental::InterceptorBatchMethods* methods) override {
    if (methods->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS) && !finished_) {
      Finish(static_cast<int>(methods->GetSendStatus().error_code()));
    }
    methods->Proceed();
  }

 private:
  void Finish(int code) {
    finished_ = true;
    metrics_->RpcFinished(method_, code,
                          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count());
  }

  ServerMetrics* metrics_;
  const std::string method_;
  const std::chrono::steady_clock::time_point start_;
  bool finished_ = false;
};

}  // namespace

grpc::experimental::Interceptor* RpcMetricsInterceptorFactory::CreateServerInterceptor(
    grpc::experimental::ServerRpcInfo* info) {
  return new RpcMetricsInterceptor(metrics_, info->method());
}

}  // namespace motionprior::server
