// File: completion_service.h
//
// CompletionService: the motionprior.v1.MotionCompletion RPCs. Thin: each
// method checks its fields (completion_input.h, convert.h), then hands over to
// the JobManager (queue, workers, store) and converts back. Results decode
// through the prior like Decode does, under the same WorkLimiter.
//
// Until SetModel (the prior and the completer are loaded), every RPC answers
// UNAVAILABLE, which clients retry.
#ifndef MOTIONPRIOR_SERVER_COMPLETION_SERVICE_H_
#define MOTIONPRIOR_SERVER_COMPLETION_SERVICE_H_

#include <memory>
#include <mutex>
#include <string>

#include "absl/status/statusor.h"
#include "core/model/prior_runtime.h"
#include "motionprior/v1/motion_prior.grpc.pb.h"
#include "server/job_manager.h"
#include "server/server_config.h"
#include "server/token_auth.h"
#include "server/work_limiter.h"

namespace motionprior::server {

inline constexpr char kCompletionServiceName[] = "motionprior.v1.MotionCompletion";

class CompletionService final : public v1::MotionCompletion::Service {
 public:
  // `jobs`, `limiter` and `auth` must outlive the service (not owned).
  // Submitting and every job RPC need the "submit" scope and see only the
  // caller's own jobs unless it has "admin"; GetCompletionInfo needs "read".
  CompletionService(const CompletionConfig& config, const ServiceLimits& limits, JobManager* jobs,
                    WorkLimiter* limiter, const TokenAuthenticator* auth);

  // Ready to serve: `init_encoder` is the loaded encoder's file ("" = none).
  void SetModel(std::shared_ptr<const model::MotionPriorRuntime> runtime, const std::string& init_encoder);

  grpc::Status Complete(grpc::ServerContext* context, const v1::CompleteRequest* request, v1::Job* response) override;
  grpc::Status UploadPointClouds(grpc::ServerContext* context,
                                 grpc::ServerReader<v1::UploadPointCloudsRequest>* reader,
                                 v1::Job* response) override;
  grpc::Status GetJob(grpc::ServerContext* context, const v1::GetJobRequest* request, v1::Job* response) override;
  grpc::Status ListJobs(grpc::ServerContext* context, const v1::ListJobsRequest* request,
                        v1::ListJobsResponse* response) override;
  grpc::Status WaitJob(grpc::ServerContext* context, const v1::WaitJobRequest* request, v1::Job* response) override;
  grpc::Status CancelJob(grpc::ServerContext* context, const v1::CancelJobRequest* request,
                         v1::Job* response) override;
  grpc::Status WatchJob(grpc::ServerContext* context, const v1::WatchJobRequest* request,
                        grpc::ServerWriter<v1::Job>* writer) override;
  grpc::Status GetJobResult(grpc::ServerContext* context, const v1::GetJobResultRequest* request,
                            v1::JobResult* response) override;
  grpc::Status GetCompletionInfo(grpc::ServerContext* context, const v1::GetCompletionInfoRequest* request,
                                 v1::CompletionInfo* response) override;

 private:
  absl::StatusOr<std::shared_ptr<const model::MotionPriorRuntime>> Runtime() const;
  // OK when the caller holds "submit" and may see job `job_id` (NOT_FOUND for
  // another principal's job, as for a missing one).
  absl::Status AuthorizeJob(grpc::ServerContext* context, const std::string& job_id) const;
  absl::Status DoComplete(v1::CompleteRequest request, const Principal& caller, v1::Job* response);
  absl::Status DoUpload(grpc::ServerContext* context, grpc::ServerReader<v1::UploadPointCloudsRequest>* reader,
                        const Principal& caller, v1::Job* response);
  absl::Status DoListJobs(const v1::ListJobsRequest& request, const Principal& caller,
                          v1::ListJobsResponse* response);
  absl::Status DoWatchJob(grpc::ServerContext* context, const v1::WatchJobRequest& request,
                          grpc::ServerWriter<v1::Job>* writer);
  absl::Status DoGetJobResult(grpc::ServerContext* context, const v1::GetJobResultRequest& request,
                              v1::JobResult* response);
  absl::Status DoGetCompletionInfo(v1::CompletionInfo* response);

  const CompletionConfig config_;
  const ServiceLimits limits_;
  JobManager* const jobs_;
  WorkLimiter* const limiter_;
  const TokenAuthenticator* const auth_;
  mutable std::mutex mutex_;
  std::shared_ptr<const model::MotionPriorRuntime> runtime_;  // Guarded by mutex_.
  std::string init_encoder_;                                  // Guarded by mutex_.
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_COMPLETION_SERVICE_H_
