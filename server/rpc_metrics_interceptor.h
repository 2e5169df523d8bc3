// File: rpc_metrics_interceptor.h
//
// Counts every RPC the server receives into ServerMetrics — started, in
// flight, ended by status code, latency — whatever service answers it
// (health and reflection included) and however it ends (a handler's status,
// a request gRPC could not parse, a client that went away). Installed after
// UnparsableRequestInterceptor, it sees the status the client gets.
#ifndef MOTIONPRIOR_SERVER_RPC_METRICS_INTERCEPTOR_H_
#define MOTIONPRIOR_SERVER_RPC_METRICS_INTERCEPTOR_H_

#include <grpcpp/support/server_interceptor.h>

#include "server/server_metrics.h"

namespace motionprior::server {

class RpcMetricsInterceptorFactory : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  // `metrics` must outlive the server (not owned).
  explicit RpcMetricsInterceptorFactory(ServerMetrics* metrics) : metrics_(metrics) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override;

 private:
  ServerMetrics* metrics_;
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_RPC_METRICS_INTERCEPTOR_H_
