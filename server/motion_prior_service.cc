#include "server/motion_prior_service.h"

#include <algorithm>
#include <chrono>
#include <optional>

#include <ATen/ATen.h>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/motion/bvh_export.h"
#include "core/util/status_macros.h"
#include "server/convert.h"
#include "server/request_log.h"

namespace motionprior::server {

MotionPriorService::MotionPriorService(const ServiceLimits& limits, WorkLimiter* limiter,
                                       const TokenAuthenticator* auth)
    : limits_(limits), limiter_(limiter), auth_(auth) {}

void MotionPriorService::SetModel(std::shared_ptr<const model::MotionPriorRuntime> runtime) {
  std::lock_guard<std::mutex> lock(mutex_);
  runtime_ = std::move(runtime);
}

absl::StatusOr<std::shared_ptr<const model::MotionPriorRuntime>> MotionPriorService::Runtime() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (runtime_ == nullptr) return absl::UnavailableError("the model is still loading; retry shortly");
  return runtime_;
}

grpc::Status MotionPriorService::Encode(grpc::ServerContext* context, const v1::EncodeRequest* request,
                                        v1::EncodeResponse* response) {
  RequestLog log(context, "Encode");
  if (absl::Status s = auth_->Authorize(*context, Scope::kRead).status(); !s.ok()) return log.Finish(s);
  return log.Finish(DoEncode(context, *request, response));
}

grpc::Status MotionPriorService::Decode(grpc::ServerContext* context, const v1::DecodeRequest* request,
                                        v1::DecodeResponse* response) {
  RequestLog log(context, "Decode");
  if (absl::Status s = auth_->Authorize(*context, Scope::kRead).status(); !s.ok()) return log.Finish(s);
  return log.Finish(DoDecode(context, *request, response));
}

grpc::Status MotionPriorService::Sample(grpc::ServerContext* context, const v1::SampleRequest* request,
                                        v1::SampleResponse* response) {
  RequestLog log(context, "Sample");
  if (absl::Status s = auth_->Authorize(*context, Scope::kRead).status(); !s.ok()) return log.Finish(s);
  return log.Finish(DoSample(context, *request, response));
}

grpc::Status MotionPriorService::GetModelInfo(grpc::ServerContext* context, const v1::GetModelInfoRequest*,
                                              v1::ModelInfo* response) {
  RequestLog log(context, "GetModelInfo");
  if (absl::Status s = auth_->Authorize(*context, Scope::kRead).status(); !s.ok()) return log.Finish(s);
  return log.Finish(DoGetModelInfo(response));
}

namespace {

// A budget in milliseconds for an optimization that must end in time for the
// answer to beat the call's deadline: 80 % of what is left once the work slot
// is ours, or `requested` (0 = none) when that is sooner.
double WithinDeadline(grpc::ServerContext* context, double requested_ms) {
  const double left_ms =
      std::chrono::duration<double, std::milli>(context->deadline() - std::chrono::system_clock::now()).count();
  if (left_ms >= 1e9) return requested_ms;  // No deadline.
  const double cap = std::max(1.0, 0.8 * left_ms);
  return requested_ms > 0 ? std::min(requested_ms, cap) : cap;
}

}  // namespace

absl::Status MotionPriorService::DoEncode(grpc::ServerContext* context, const v1::EncodeRequest& request,
                                          v1::EncodeResponse* response) {
  MP_ASSIGN_OR_RETURN(auto runtime, Runtime());
  if (!request.has_motion()) return absl::InvalidArgumentError("motion: missing");
  MP_ASSIGN_OR_RETURN(motion::BodyMotion motion, BodyMotionFromProto(request.motion(), limits_, "motion"));
  MP_ASSIGN_OR_RETURN(model::EncodeOptions options, EncodeOptionsFromProto(request, limits_));
  // The encoder sees at most model::kEncoderFrames frames: refinement is what
  // makes an Encode large.
  const WorkSize size = options.refine_iterations > 0 ? WorkSize::kLarge : WorkSize::kSmall;
  std::unique_ptr<WorkLimiter::Permit> permit;
  MP_RETURN_IF_ERROR(limiter_->Acquire(context, size, &permit));
  if (options.refine_iterations > 0) {
    options.refine_milliseconds = WithinDeadline(context, options.refine_milliseconds);
  }
  model::EncodeReport report;
  MP_ASSIGN_OR_RETURN(model::Latents latents, runtime->Encode(motion, options, &report));
  LatentsToProto(latents, runtime->metadata().model_version, response->mutable_latents());
  EncodeReportToProto(report, response->mutable_report());
  return absl::OkStatus();
}

absl::Status MotionPriorService::DecodeInto(const model::MotionPriorRuntime& runtime, const model::Latents& latents,
                                            const at::Tensor& timestamps, double fps,
                                            const v1::DecodeOutputs& outputs, v1::DecodedMotion* out) {
  MP_ASSIGN_OR_RETURN(model::DecodedMotion decoded,
                      runtime.Decode(latents, timestamps, DecodeOptionsFromProto(outputs)));
  decoded.motion.fps = fps;
  if (outputs.bvh()) {
    MP_ASSIGN_OR_RETURN(*out->mutable_bvh(), motion::BodyMotionToBvh(decoded.motion, runtime.body_model()));
  }
  return DecodedToProto(decoded, timestamps, outputs.rotation_format(), out);
}

absl::Status MotionPriorService::DoDecode(grpc::ServerContext* context, const v1::DecodeRequest& request,
                                          v1::DecodeResponse* response) {
  MP_ASSIGN_OR_RETURN(auto runtime, Runtime());
  if (!request.has_latents()) return absl::InvalidArgumentError("latents: missing");
  MP_ASSIGN_OR_RETURN(model::Latents latents, LatentsFromProto(request.latents(), ShapeOf(*runtime), limits_, "latents"));
  MP_ASSIGN_OR_RETURN(at::Tensor timestamps, DecodeTimestampsFromProto(request, latents, limits_));
  MP_RETURN_IF_ERROR(CheckDecodeOutputs(request.outputs(), timestamps.size(0), runtime->body_model().num_vertices(),
                                        limits_, "outputs"));
  std::unique_ptr<WorkLimiter::Permit> permit;
  MP_RETURN_IF_ERROR(
      limiter_->Acquire(context, DecodeWorkSize(timestamps.size(0), request.outputs().vertices()), &permit));
  return DecodeInto(*runtime, latents, timestamps, request.fps(), request.outputs(), response->mutable_decoded());
}

absl::Status MotionPriorService::DoSample(grpc::ServerContext* context, const v1::SampleRequest& request,
                                          v1::SampleResponse* response) {
  MP_ASSIGN_OR_RETURN(auto runtime, Runtime());
  MP_ASSIGN_OR_RETURN(model::SampleOptions options, SampleOptionsFromProto(request, ShapeOf(*runtime), limits_));
  std::optional<motion::BodyMotion> given_motion;
  model::ContinueOptions continuation;
  if (request.has_continue_from()) {
    MP_ASSIGN_OR_RETURN(continuation, ContinueOptionsFromProto(request, options, limits_));
    MP_ASSIGN_OR_RETURN(given_motion, BodyMotionFromProto(request.continue_from(), limits_, "continue_from"));
    // The result spans the given motion and the extra seconds.
    options.duration += given_motion->duration();
    MP_RETURN_IF_ERROR(CheckDuration(options.duration, limits_, "continue_from + duration_s"));
  }
  // A continuation fits latents by Adam steps: large whatever it decodes.
  WorkSize size = given_motion.has_value() ? WorkSize::kLarge : WorkSize::kSmall;
  if (request.decode_fps() > 0) {
    // Sizes checked before any work (every sample spans the same duration).
    MP_ASSIGN_OR_RETURN(const at::Tensor timestamps,
                        UniformTimestamps(0.0, options.duration, request.decode_fps(), limits_, "decode_fps"));
    const int64_t frames = timestamps.size(0) * options.count;
    MP_RETURN_IF_ERROR(CheckDecodeOutputs(request.decode_outputs(), frames, runtime->body_model().num_vertices(),
                                          limits_, "decode_outputs"));
    if (DecodeWorkSize(frames, request.decode_outputs().vertices()) == WorkSize::kLarge) size = WorkSize::kLarge;
  }
  std::unique_ptr<WorkLimiter::Permit> permit;
  MP_RETURN_IF_ERROR(limiter_->Acquire(context, size, &permit));
  if (given_motion.has_value()) continuation.fit_milliseconds = WithinDeadline(context, 0.0);
  model::SampleReport report;
  MP_ASSIGN_OR_RETURN(std::vector<model::Latents> samples,
                      given_motion.has_value() ? runtime->Continue(*given_motion, continuation, &report)
                                               : runtime->Sample(options, &report));
  response->set_prior(SamplePriorToProto(report.prior));
  response->set_sequence_prior_version(report.sequence_prior_version);
  for (const model::Latents& latents : samples) {
    LatentsToProto(latents, runtime->metadata().model_version, response->add_latents());
    if (request.decode_fps() <= 0) continue;
    MP_RETURN_IF_ERROR(CheckCallAlive(context));  // Stop between samples once the caller is gone.
    MP_ASSIGN_OR_RETURN(const at::Tensor timestamps, UniformTimestamps(latents.start_time, latents.duration,
                                                                       request.decode_fps(), limits_, "decode_fps"));
    MP_RETURN_IF_ERROR(DecodeInto(*runtime, latents, timestamps, request.decode_fps(), request.decode_outputs(),
                                  response->add_decoded()));
  }
  return absl::OkStatus();
}

absl::Status MotionPriorService::DoGetModelInfo(v1::ModelInfo* response) {
  MP_ASSIGN_OR_RETURN(auto runtime, Runtime());
  const model::CheckpointMetadata& meta = runtime->metadata();
  const body::BodyModel& body = runtime->body_model();
  response->set_model_version(meta.model_version);
  response->set_num_primitives(meta.options.num_primitives);
  response->set_latent_dim(meta.options.latent_dim);
  response->set_num_betas(meta.options.num_betas);
  for (int64_t j : body::ModelledJoints()) response->add_pose_joint_names(std::string(body::SmplJointNames()[j]));
  for (int64_t j = 0; j < body::kSmplNumBodyJoints; ++j) {
    response->add_output_joint_names(std::string(body::SmplJointNames()[j]));
  }
  v1::BodyModelInfo* b = response->mutable_body_model();
  b->set_name(body.name());
  b->set_fingerprint(body.fingerprint());
  b->set_num_vertices(body.num_vertices());
  b->set_num_joints(body.num_joints());
  b->set_num_betas(body.num_betas());
  v1::Limits* l = response->mutable_limits();
  l->set_max_frames(limits_.max_frames);
  l->set_max_timestamps(limits_.max_timestamps);
  l->set_max_vertices(limits_.max_vertices);
  l->set_max_message_bytes(limits_.max_message_bytes);
  l->set_max_sample_count(limits_.max_sample_count);
  l->set_max_duration_s(limits_.max_duration_s);
  l->set_max_refine_iterations(limits_.max_refine_iterations);
  l->set_max_refine_milliseconds(limits_.max_refine_milliseconds);
  response->set_default_refine_iterations(limits_.default_refine_iterations);
  if (runtime->has_sequence_prior()) {
    const model::SequencePriorMetadata& sequence = runtime->sequence_prior_metadata();
    v1::SequencePriorInfo* info = response->mutable_sequence_prior();
    info->set_version(sequence.version);
    info->set_prior_model_version(sequence.prior_model_version);
    info->set_training_step(sequence.step);
    info->set_validation_nll(sequence.validation_nll);
  }
  response->set_training_step(meta.step);
  response->set_validation_mpjpe_mm(meta.validation_mpjpe_mm);
  response->set_notes(meta.notes);
  response->set_server_version(kServerVersion);
  return absl::OkStatus();
}

}  // namespace motionprior::server
