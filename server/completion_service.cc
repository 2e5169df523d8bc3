#include "server/completion_service.h"

#include <ATen/ATen.h>

#include <optional>

#include "absl/strings/str_cat.h"
#include "core/motion/bvh_export.h"
#include "core/util/status_macros.h"
#include "server/safe_text.h"
#include "server/completion_input.h"
#include "server/completion_runner.h"
#include "server/convert.h"
#include "server/request_log.h"

namespace motionprior::server {
namespace {

constexpr int kDefaultPageSize = 50;
constexpr int kMaxPageSize = 1000;
constexpr double kDefaultUpdatesPerSecond = 10.0;
constexpr double kMaxUpdatesPerSecond = 100.0;
constexpr size_t kMaxJobIdBytes = 128;

// A job's progress.max_iterations, as the completer will count them (the
// per-frame start's full fit follows the facings', the repairs follow).
int64_t PlannedIterations(const v1::CompleteRequest& resolved, const JobInputSummary& input) {
  return CompletionOptionsFromProto(resolved.options()).PlannedIterations(input.duration_s);
}

absl::Status CheckJobId(const std::string& job_id) {
  if (job_id.empty()) return absl::InvalidArgumentError("job_id: empty");
  // Ids are "job-" and 16 hex digits: a longer one names no job, and is not
  // echoed whole (a 32 MB id came back as a 32 MB message).
  if (job_id.size() > kMaxJobIdBytes) {
    return absl::NotFoundError(absl::StrCat("job_id: no job \"", SafeText(job_id, 32), "\" (", job_id.size(),
                                            " bytes; ids are job- and 16 hex digits)"));
  }
  return absl::OkStatus();
}

// For waits: the call is over when the client cancels (the deadline is
// handled by the wait itself, with a message saying what the job is doing).
std::function<absl::Status()> CallAlive(grpc::ServerContext* context) {
  return [context] {
    return context->IsCancelled() ? absl::CancelledError("the client cancelled the call") : absl::OkStatus();
  };
}

}  // namespace

CompletionService::CompletionService(const CompletionConfig& config, const ServiceLimits& limits, JobManager* jobs,
                                     WorkLimiter* limiter, const TokenAuthenticator* auth)
    : config_(config), limits_(limits), jobs_(jobs), limiter_(limiter), auth_(auth) {}

void CompletionService::SetModel(std::shared_ptr<const model::MotionPriorRuntime> runtime,
                                 const std::string& init_encoder) {
  std::lock_guard<std::mutex> lock(mutex_);
  runtime_ = std::move(runtime);
  init_encoder_ = init_encoder;
}

absl::Status CompletionService::AuthorizeJob(grpc::ServerContext* context, const std::string& job_id) const {
  MP_ASSIGN_OR_RETURN(const Principal caller, auth_->Authorize(*context, Scope::kSubmit));
  MP_RETURN_IF_ERROR(CheckJobId(job_id));
  if (caller.Has(Scope::kAdmin)) return absl::OkStatus();
  // Another principal's job answers exactly as a job that does not exist: its
  // id tells a caller nothing.
  MP_ASSIGN_OR_RETURN(const v1::Job job, jobs_->Get(job_id));
  if (!caller.MaySee(job.owner())) return absl::NotFoundError(absl::StrCat("job ", job_id, ": not found"));
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<const model::MotionPriorRuntime>> CompletionService::Runtime() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (runtime_ == nullptr) return absl::UnavailableError("the model is still loading; retry shortly");
  return runtime_;
}

grpc::Status CompletionService::Complete(grpc::ServerContext* context, const v1::CompleteRequest* request,
                                         v1::Job* response) {
  RequestLog log(context, "Complete");
  absl::StatusOr<Principal> caller = auth_->Authorize(*context, Scope::kSubmit);
  if (!caller.ok()) return log.Finish(caller.status());
  return log.Finish(DoComplete(*request, *caller, response));
}

absl::Status CompletionService::DoComplete(v1::CompleteRequest request, const Principal& caller, v1::Job* response) {
  MP_RETURN_IF_ERROR(Runtime().status());
  MP_ASSIGN_OR_RETURN(JobInputSummary summary, CheckCompleteRequest(config_, &request));
  summary.max_iterations = PlannedIterations(request, summary);
  MP_ASSIGN_OR_RETURN(*response, jobs_->Submit(request, summary, caller.name));
  return absl::OkStatus();
}

grpc::Status CompletionService::UploadPointClouds(grpc::ServerContext* context,
                                                  grpc::ServerReader<v1::UploadPointCloudsRequest>* reader,
                                                  v1::Job* response) {
  RequestLog log(context, "UploadPointClouds");
  absl::StatusOr<Principal> caller = auth_->Authorize(*context, Scope::kSubmit);
  if (!caller.ok()) return log.Finish(caller.status());
  return log.Finish(DoUpload(context, reader, *caller, response));
}

absl::Status CompletionService::DoUpload(grpc::ServerContext* context,
                                         grpc::ServerReader<v1::UploadPointCloudsRequest>* reader,
                                         const Principal& caller, v1::Job* response) {
  MP_RETURN_IF_ERROR(Runtime().status());
  v1::CompleteRequest request;
  CompletionInputChecker checker(config_);
  int64_t messages = 0;
  v1::UploadPointCloudsRequest message;
  // Frames are named by their index in the whole stream: the first message's
  // request.frames, then every message's frames, in order.
  auto take_frames = [&](google::protobuf::RepeatedPtrField<v1::PointCloudFrame>* frames) -> absl::Status {
    for (v1::PointCloudFrame& frame : *frames) {
      MP_RETURN_IF_ERROR(checker.Add(frame, absl::StrCat("frames[", request.frames_size(), "]")));
      request.add_frames()->Swap(&frame);
    }
    return absl::OkStatus();
  };
  bool last = false;
  while (reader->Read(&message)) {
    if (last) {
      return absl::InvalidArgumentError(
          absl::StrCat("last: message ", messages, " follows the one marked last; no job was created"));
    }
    if (messages == 0) {
      if (!message.has_request()) {
        return absl::InvalidArgumentError(
            "request: missing in the first message (it carries the options and name; its frames are optional)");
      }
      google::protobuf::RepeatedPtrField<v1::PointCloudFrame> first_frames;
      first_frames.Swap(message.mutable_request()->mutable_frames());
      request.Swap(message.mutable_request());
      MP_RETURN_IF_ERROR(take_frames(&first_frames));
    } else if (message.has_request()) {
      return absl::InvalidArgumentError(
          absl::StrCat("request: set again in message ", messages, "; only the first message carries it"));
    }
    MP_RETURN_IF_ERROR(take_frames(message.mutable_frames()));
    last = message.last();
    ++messages;
  }
  if (context->IsCancelled()) return absl::CancelledError("the client cancelled the upload; no job was created");
  if (messages == 0) return absl::InvalidArgumentError("request: the stream closed without any message");
  if (!last) {
    // Read() also ends at a message that does not parse: the rest is lost.
    return absl::InvalidArgumentError(absl::StrCat(
        "last: the stream closed after ", messages, " messages (", request.frames_size(),
        " frames) without one marked last: a message could not be parsed, or the client stopped early; no job was "
        "created"));
  }
  MP_ASSIGN_OR_RETURN(JobInputSummary summary, checker.Finish("frames"));
  MP_RETURN_IF_ERROR(ResolveCompletionOptions(config_, request.mutable_options(), "request.options"));
  summary.max_iterations = PlannedIterations(request, summary);
  MP_ASSIGN_OR_RETURN(*response, jobs_->Submit(request, summary, caller.name));
  return absl::OkStatus();
}

grpc::Status CompletionService::GetJob(grpc::ServerContext* context, const v1::GetJobRequest* request,
                                       v1::Job* response) {
  RequestLog log(context, "GetJob");
  return log.Finish([&]() -> absl::Status {
    MP_RETURN_IF_ERROR(Runtime().status());
    MP_RETURN_IF_ERROR(AuthorizeJob(context, request->job_id()));
    MP_ASSIGN_OR_RETURN(*response, jobs_->Get(request->job_id()));
    return absl::OkStatus();
  }());
}

grpc::Status CompletionService::ListJobs(grpc::ServerContext* context, const v1::ListJobsRequest* request,
                                         v1::ListJobsResponse* response) {
  RequestLog log(context, "ListJobs");
  absl::StatusOr<Principal> caller = auth_->Authorize(*context, Scope::kSubmit);
  if (!caller.ok()) return log.Finish(caller.status());
  return log.Finish(DoListJobs(*request, *caller, response));
}

absl::Status CompletionService::DoListJobs(const v1::ListJobsRequest& request, const Principal& caller,
                                           v1::ListJobsResponse* response) {
  MP_RETURN_IF_ERROR(Runtime().status());
  std::vector<v1::JobState> states;
  for (int i = 0; i < request.states_size(); ++i) {
    const int state = request.states(i);
    if (!v1::JobState_IsValid(state) || state == v1::JOB_STATE_UNSPECIFIED) {
      return absl::InvalidArgumentError(absl::StrCat("states[", i, "]: ", state, " is not a job state"));
    }
    states.push_back(static_cast<v1::JobState>(state));
  }
  const int page_size = request.page_size() == 0 ? kDefaultPageSize : request.page_size();
  if (page_size < 1 || page_size > kMaxPageSize) {
    return absl::InvalidArgumentError(
        absl::StrCat("page_size: must be in [0, ", kMaxPageSize, "] (0: ", kDefaultPageSize, "), got ", page_size));
  }
  // Admins list every job; everyone else their own.
  const std::optional<std::string> owner =
      caller.Has(Scope::kAdmin) ? std::nullopt : std::optional<std::string>(caller.name);
  MP_ASSIGN_OR_RETURN(JobListPage page, jobs_->List(states, page_size, request.page_token(), owner));
  for (v1::Job& job : page.jobs) response->add_jobs()->Swap(&job);
  response->set_next_page_token(page.next_page_token);
  return absl::OkStatus();
}

grpc::Status CompletionService::WaitJob(grpc::ServerContext* context, const v1::WaitJobRequest* request,
                                        v1::Job* response) {
  RequestLog log(context, "WaitJob");
  return log.Finish([&]() -> absl::Status {
    MP_RETURN_IF_ERROR(Runtime().status());
    MP_RETURN_IF_ERROR(AuthorizeJob(context, request->job_id()));
    MP_ASSIGN_OR_RETURN(*response, jobs_->Wait(request->job_id(), context->deadline(), CallAlive(context)));
    return absl::OkStatus();
  }());
}

grpc::Status CompletionService::CancelJob(grpc::ServerContext* context, const v1::CancelJobRequest* request,
                                          v1::Job* response) {
  RequestLog log(context, "CancelJob");
  return log.Finish([&]() -> absl::Status {
    MP_RETURN_IF_ERROR(Runtime().status());
    MP_RETURN_IF_ERROR(AuthorizeJob(context, request->job_id()));
    MP_ASSIGN_OR_RETURN(*response, jobs_->Cancel(request->job_id()));
    return absl::OkStatus();
  }());
}

grpc::Status CompletionService::WatchJob(grpc::ServerContext* context, const v1::WatchJobRequest* request,
                                         grpc::ServerWriter<v1::Job>* writer) {
  RequestLog log(context, "WatchJob");
  return log.Finish(DoWatchJob(context, *request, writer));
}

absl::Status CompletionService::DoWatchJob(grpc::ServerContext* context, const v1::WatchJobRequest& request,
                                           grpc::ServerWriter<v1::Job>* writer) {
  MP_RETURN_IF_ERROR(Runtime().status());
  MP_RETURN_IF_ERROR(AuthorizeJob(context, request.job_id()));
  double rate = request.max_updates_per_s();
  if (!(rate >= 0) || !std::isfinite(rate)) {
    return absl::InvalidArgumentError(absl::StrCat("max_updates_per_s: must be >= 0 (0: ", kDefaultUpdatesPerSecond,
                                                   "), got ", rate));
  }
  rate = rate == 0 ? kDefaultUpdatesPerSecond : std::min(rate, kMaxUpdatesPerSecond);
  return jobs_->Watch(request.job_id(), rate, context->deadline(), CallAlive(context),
                      [writer](const v1::Job& job) { return writer->Write(job); });
}

grpc::Status CompletionService::GetJobResult(grpc::ServerContext* context, const v1::GetJobResultRequest* request,
                                             v1::JobResult* response) {
  RequestLog log(context, "GetJobResult");
  return log.Finish(DoGetJobResult(context, *request, response));
}

absl::Status CompletionService::DoGetJobResult(grpc::ServerContext* context, const v1::GetJobResultRequest& request,
                                               v1::JobResult* response) {
  MP_ASSIGN_OR_RETURN(auto runtime, Runtime());
  MP_RETURN_IF_ERROR(AuthorizeJob(context, request.job_id()));
  MP_ASSIGN_OR_RETURN(v1::Job job, jobs_->Result(request.job_id()));
  response->mutable_latents()->Swap(job.mutable_latents());
  job.clear_latents();  // Once, in JobResult.latents.
  *response->mutable_job() = std::move(job);
  if (request.timestamps_s_size() == 0 && request.fps() == 0) return absl::OkStatus();
  // Decoded like Decode decodes (same checks, limits and encoding).
  MP_ASSIGN_OR_RETURN(model::Latents latents,
                      LatentsFromProto(response->latents(), ShapeOf(*runtime), limits_, "latents"));
  v1::DecodeRequest decode;
  *decode.mutable_timestamps_s() = request.timestamps_s();
  decode.set_fps(request.fps());
  MP_ASSIGN_OR_RETURN(at::Tensor timestamps, DecodeTimestampsFromProto(decode, latents, limits_));
  MP_RETURN_IF_ERROR(CheckDecodeOutputs(request.outputs(), timestamps.size(0), runtime->body_model().num_vertices(),
                                        limits_, "outputs"));
  std::unique_ptr<WorkLimiter::Permit> permit;
  MP_RETURN_IF_ERROR(
      limiter_->Acquire(context, DecodeWorkSize(timestamps.size(0), request.outputs().vertices()), &permit));
  MP_ASSIGN_OR_RETURN(model::DecodedMotion decoded,
                      runtime->Decode(latents, timestamps, DecodeOptionsFromProto(request.outputs())));
  decoded.motion.fps = request.fps();
  v1::DecodedMotion* out = response->mutable_decoded();
  if (request.outputs().bvh()) {
    MP_ASSIGN_OR_RETURN(*out->mutable_bvh(), motion::BodyMotionToBvh(decoded.motion, runtime->body_model()));
  }
  return DecodedToProto(decoded, timestamps, request.outputs().rotation_format(), out);
}

grpc::Status CompletionService::GetCompletionInfo(grpc::ServerContext* context, const v1::GetCompletionInfoRequest*,
                                                  v1::CompletionInfo* response) {
  RequestLog log(context, "GetCompletionInfo");
  if (absl::Status s = auth_->Authorize(*context, Scope::kRead).status(); !s.ok()) return log.Finish(s);
  return log.Finish(DoGetCompletionInfo(response));
}

absl::Status CompletionService::DoGetCompletionInfo(v1::CompletionInfo* response) {
  MP_RETURN_IF_ERROR(Runtime().status());
  v1::CompletionLimits* l = response->mutable_limits();
  l->set_max_frames(config_.max_frames);
  l->set_max_points_per_frame(config_.max_points_per_frame);
  l->set_max_total_points(config_.max_total_points);
  l->set_max_duration_s(config_.max_duration_s);
  l->set_max_iterations(config_.max_iterations);
  response->set_queue_capacity(config_.queue_capacity);
  response->set_workers(config_.workers);
  response->set_torch_threads(config_.torch_threads);
  const JobCounts counts = jobs_->Counts();
  response->set_queued(counts.queued);
  response->set_running(counts.running);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    response->set_init_encoder(init_encoder_);
  }
  response->set_retention_s(config_.retention_s);
  response->set_default_iterations(config_.default_iterations);
  response->set_default_per_frame_start(config_.default_per_frame_start);
  response->set_default_repair_passes(config_.default_repair_passes);
  return absl::OkStatus();
}

}  // namespace motionprior::server
