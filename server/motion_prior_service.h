// File: motion_prior_service.h
//
// MotionPriorService: the motionprior.v1.MotionPrior RPCs. Each method is
// validate (convert.h) -> wait for a work slot (WorkLimiter) -> call core
// (MotionPriorRuntime) -> convert back; no math lives here.
//
// The model arrives after the server starts listening (loading takes seconds
// and health must say NOT_SERVING meanwhile): until SetModel, every RPC
// answers UNAVAILABLE, which clients retry.
#ifndef MOTIONPRIOR_SERVER_MOTION_PRIOR_SERVICE_H_
#define MOTIONPRIOR_SERVER_MOTION_PRIOR_SERVICE_H_

#include <memory>
#include <mutex>
#include <string>

#include "absl/status/statusor.h"
#include "core/model/prior_runtime.h"
#include "motionprior/v1/motion_prior.grpc.pb.h"
#include "server/server_config.h"
#include "server/token_auth.h"
#include "server/work_limiter.h"

namespace motionprior::server {

inline constexpr char kServerVersion[] = "motionprior-server 0.1.0";

class MotionPriorService final : public v1::MotionPrior::Service {
 public:
  // `limiter` and `auth` must outlive the service (not owned); every RPC
  // needs the "read" scope.
  MotionPriorService(const ServiceLimits& limits, WorkLimiter* limiter, const TokenAuthenticator* auth);

  // Makes the service ready (thread-safe; may replace a model).
  void SetModel(std::shared_ptr<const model::MotionPriorRuntime> runtime);

  grpc::Status Encode(grpc::ServerContext* context, const v1::EncodeRequest* request,
                      v1::EncodeResponse* response) override;
  grpc::Status Decode(grpc::ServerContext* context, const v1::DecodeRequest* request,
                      v1::DecodeResponse* response) override;
  grpc::Status Sample(grpc::ServerContext* context, const v1::SampleRequest* request,
                      v1::SampleResponse* response) override;
  grpc::Status GetModelInfo(grpc::ServerContext* context, const v1::GetModelInfoRequest* request,
                            v1::ModelInfo* response) override;

 private:
  absl::StatusOr<std::shared_ptr<const model::MotionPriorRuntime>> Runtime() const;
  absl::Status DoEncode(grpc::ServerContext* context, const v1::EncodeRequest& request, v1::EncodeResponse* response);
  absl::Status DoDecode(grpc::ServerContext* context, const v1::DecodeRequest& request, v1::DecodeResponse* response);
  absl::Status DoSample(grpc::ServerContext* context, const v1::SampleRequest& request, v1::SampleResponse* response);
  absl::Status DoGetModelInfo(v1::ModelInfo* response);
  // Decodes `latents` at `timestamps` into `out` (shared by Decode and Sample).
  absl::Status DecodeInto(const model::MotionPriorRuntime& runtime, const model::Latents& latents,
                          const at::Tensor& timestamps, double fps, const v1::DecodeOutputs& outputs,
                          v1::DecodedMotion* out);

  const ServiceLimits limits_;
  WorkLimiter* const limiter_;
  const TokenAuthenticator* const auth_;
  mutable std::mutex mutex_;
  std::shared_ptr<const model::MotionPriorRuntime> runtime_;  // Guarded by mutex_.
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_MOTION_PRIOR_SERVICE_H_
