// File: reflection_service.h
//
// gRPC server reflection (grpc.reflection.v1 and v1alpha, what grpcurl and
// grpc_cli ask) that answers from the proto files of the services this server
// offers and their imports, nothing else. gRPC's own reflection plugin answers
// from every descriptor linked into the binary — libtorch's caffe2 and onnx
// protos among them — and knew nothing of grpc.health.v1, whose descriptor the
// server did not link (issue 18).
#ifndef MOTIONPRIOR_SERVER_REFLECTION_SERVICE_H_
#define MOTIONPRIOR_SERVER_REFLECTION_SERVICE_H_

#include <grpcpp/server_builder.h>

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "server/token_auth.h"

namespace motionprior::server {

class ReflectionService {
 public:
  // `services`: the full names of the services the server offers; each must
  // be a service of the generated descriptor pool. The reflection services
  // themselves are added. Callers need the "read" scope of `auth` (not owned;
  // it must outlive the service).
  static absl::StatusOr<std::unique_ptr<ReflectionService>> Create(const std::vector<std::string>& services,
                                                                   const TokenAuthenticator* auth);
  ~ReflectionService();

  // Registers both reflection versions; this object must outlive the server.
  void RegisterOn(grpc::ServerBuilder* builder);

  struct Index;

 private:
  ReflectionService();
  std::unique_ptr<Index> index_;
  std::unique_ptr<grpc::Service> v1_;
  std::unique_ptr<grpc::Service> v1alpha_;
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_REFLECTION_SERVICE_H_
