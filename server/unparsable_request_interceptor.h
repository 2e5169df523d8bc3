// File: unparsable_request_interceptor.h
//
// gRPC answers a unary request it cannot parse — bytes that are not the
// method's protobuf message, or a string field holding invalid UTF-8 — with
// INTERNAL and an empty message, before any handler runs (issue 18). That is
// the caller's mistake, not the server's: this interceptor turns exactly that
// answer into INVALID_ARGUMENT saying what went wrong, and logs it like the
// handled calls (request_log.h). Other answers pass unchanged.
#ifndef MOTIONPRIOR_SERVER_UNPARSABLE_REQUEST_INTERCEPTOR_H_
#define MOTIONPRIOR_SERVER_UNPARSABLE_REQUEST_INTERCEPTOR_H_

#include <grpcpp/support/server_interceptor.h>

namespace motionprior::server {

class UnparsableRequestInterceptorFactory : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  grpc::experimental::Interceptor* CreateServerInterceptor(grpc::experimental::ServerRpcInfo* info) override;
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_UNPARSABLE_REQUEST_INTERCEPTOR_H_
