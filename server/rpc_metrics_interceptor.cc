#include "server/rpc_metrics_interceptor.h"

#include <chrono>

namespace motionprior::server {
namespace {

using grpc::experimental::InterceptionHookPoints;

class RpcMetricsInterceptor : public grpc::experimental::Interceptor {
 public:
  RpcMetricsInterceptor(ServerMetrics* metrics, const char* method)
      : metrics_(metrics),
        labels_(ServerMetrics::RpcLabels(method != nullptr ? method : "")),
        start_(std::chrono::steady_clock::now()) {
    metrics_->RpcStarted(labels_);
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
    metrics_->RpcFinished(labels_, code,
                          std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count());
  }

  ServerMetrics* metrics_;
  const LabelValues labels_;  // Parsed once per call.
  const std::chrono::steady_clock::time_point start_;
  bool finished_ = false;
};

}  // namespace

grpc::experimental::Interceptor* RpcMetricsInterceptorFactory::CreateServerInterceptor(
    grpc::experimental::ServerRpcInfo* info) {
  return new RpcMetricsInterceptor(metrics_, info->method());
}

}  // namespace motionprior::server
