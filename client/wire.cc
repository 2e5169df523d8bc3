#include "client/wire.h"

namespace motionprior::client {

void ToProto(const FloatArray& in, v1::FloatArray* out) {
  out->mutable_shape()->Assign(in.shape.begin(), in.shape.end());
  out->mutable_values()->Assign(in.values.begin(), in.values.end());
}

FloatArray FromProto(const v1::FloatArray& in) {
  return {std::vector<int64_t>(in.shape().begin(), in.shape().end()),
          std::vector<float>(in.values().begin(), in.values().end())};
}

v1::RotationFormat ToProto(RotationFormat format) {
  switch (format) {
    case RotationFormat::kAxisAngle:
      return v1::ROTATION_FORMAT_AXIS_ANGLE;
    case RotationFormat::kMatrix:
      return v1::ROTATION_FORMAT_MATRIX;
    default:
      return v1::ROTATION_FORMAT_SIX_D;
  }
}

RotationFormat FromProto(v1::RotationFormat format) {
  switch (format) {
    case v1::ROTATION_FORMAT_AXIS_ANGLE:
      return RotationFormat::kAxisAngle;
    case v1::ROTATION_FORMAT_MATRIX:
      return RotationFormat::kMatrix;
    default:
      return RotationFormat::kSixD;
  }
}

void ToProto(const PoseSequence& in, v1::PoseSequence* out) {
  out->set_rotation_format(ToProto(in.rotation_format));
  ToProto(in.rotations, out->mutable_rotations());
  ToProto(in.translation_m, out->mutable_translation_m());
  out->mutable_timestamps_s()->Assign(in.timestamps_s.begin(), in.timestamps_s.end());
  out->mutable_betas()->Assign(in.betas.begin(), in.betas.end());
  out->set_fps(in.fps);
  out->set_name(in.name);
}

PoseSequence FromProto(const v1::PoseSequence& in) {
  PoseSequence out;
  out.rotation_format = FromProto(in.rotation_format());
  out.rotations = FromProto(in.rotations());
  out.translation_m = FromProto(in.translation_m());
  out.timestamps_s.assign(in.timestamps_s().begin(), in.timestamps_s().end());
  out.betas.assign(in.betas().begin(), in.betas().end());
  out.fps = in.fps();
  out.name = in.name();
  return out;
}

void ToProto(const Latents& in, v1::Latents* out) {
  ToProto(in.z, out->mutable_z());
  if (!in.mu.values.empty()) ToProto(in.mu, out->mutable_mu());
  if (!in.sigma.values.empty()) ToProto(in.sigma, out->mutable_sigma());
  out->mutable_betas()->Assign(in.betas.begin(), in.betas.end());
  out->set_duration_s(in.duration_s);
  out->set_start_time_s(in.start_time_s);
  out->mutable_origin_m()->Assign(in.origin_m.begin(), in.origin_m.end());
  out->set_model_version(in.model_version);
  out->set_heading_rad(in.heading_rad);
}

Latents FromProto(const v1::Latents& in) {
  Latents out;
  out.z = FromProto(in.z());
  out.mu = FromProto(in.mu());
  out.sigma = FromProto(in.sigma());
  out.betas.assign(in.betas().begin(), in.betas().end());
  out.duration_s = in.duration_s();
  out.start_time_s = in.start_time_s();
  out.origin_m.assign(in.origin_m().begin(), in.origin_m().end());
  out.model_version = in.model_version();
  out.heading_rad = in.heading_rad();
  return out;
}

void ToProto(const DecodeOutputs& in, v1::DecodeOutputs* out) {
  out->set_rotation_format(ToProto(in.rotation_format));
  out->set_joints(in.joints);
  out->set_vertices(in.vertices);
  out->set_bvh(in.bvh);
}

DecodedMotion FromProto(const v1::DecodedMotion& in) {
  return {FromProto(in.motion()), FromProto(in.joints_m()), FromProto(in.vertices_m()), in.bvh()};
}

EncodeReport FromProto(const v1::EncodeReport& in) {
  return {in.refine_iterations(), in.stop_reason(),  in.mpjpe_before_mm(),    in.mpjpe_after_mm(),
          in.loss_before(),       in.loss_after(),   in.refine_milliseconds()};
}

ModelInfo FromProto(const v1::ModelInfo& in) {
  ModelInfo out;
  out.model_version = in.model_version();
  out.num_primitives = in.num_primitives();
  out.latent_dim = in.latent_dim();
  out.num_betas = in.num_betas();
  out.pose_joint_names.assign(in.pose_joint_names().begin(), in.pose_joint_names().end());
  out.output_joint_names.assign(in.output_joint_names().begin(), in.output_joint_names().end());
  const v1::BodyModelInfo& b = in.body_model();
  out.body_model = {b.name(), b.fingerprint(), b.num_vertices(), b.num_joints(), b.num_betas()};
  const v1::Limits& l = in.limits();
  out.limits = {l.max_frames(),        l.max_timestamps(),   l.max_vertices(),
                l.max_message_bytes(), l.max_sample_count(), l.max_duration_s(),
                l.max_refine_iterations(), l.max_refine_milliseconds()};
  out.default_refine_iterations = in.default_refine_iterations();
  if (in.has_sequence_prior()) {
    out.sequence_prior_version = in.sequence_prior().version();
    out.sequence_prior_step = in.sequence_prior().training_step();
    out.sequence_prior_validation_nll = in.sequence_prior().validation_nll();
  }
  out.training_step = in.training_step();
  out.validation_mpjpe_mm = in.validation_mpjpe_mm();
  out.notes = in.notes();
  out.server_version = in.server_version();
  return out;
}

void ToProto(const PointCloudFrame& in, v1::PointCloudFrame* out) {
  out->set_timestamp_s(in.timestamp_s);
  out->mutable_points_m()->add_shape(in.num_points());
  out->mutable_points_m()->add_shape(3);
  out->mutable_points_m()->mutable_values()->Assign(in.points_m.begin(), in.points_m.end());
}

void ToProto(const CompletionOptions& in, v1::CompletionOptions* out) {
  out->set_max_iterations(in.max_iterations);
  out->set_learning_rate(in.learning_rate);
  if (in.prior_weight) out->set_prior_weight(*in.prior_weight);
  if (in.function_tolerance) out->set_function_tolerance(*in.function_tolerance);
  out->set_patience(in.patience);
  if (in.optimize_betas) out->set_optimize_betas(*in.optimize_betas);
  out->set_starts(in.starts);
  if (in.chamfer_vertices) out->set_chamfer_vertices(*in.chamfer_vertices);
  if (in.per_frame_start) out->set_per_frame_start(*in.per_frame_start);
  out->set_finalists(in.finalists);
  if (in.repair_passes) out->set_repair_passes(*in.repair_passes);
}

v1::JobState ToProto(JobState state) {
  switch (state) {
    case JobState::kQueued:
      return v1::JOB_STATE_QUEUED;
    case JobState::kRunning:
      return v1::JOB_STATE_RUNNING;
    case JobState::kSucceeded:
      return v1::JOB_STATE_SUCCEEDED;
    case JobState::kFailed:
      return v1::JOB_STATE_FAILED;
    case JobState::kCancelled:
      return v1::JOB_STATE_CANCELLED;
    default:
      return v1::JOB_STATE_UNSPECIFIED;
  }
}

JobState FromProto(v1::JobState state) {
  switch (state) {
    case v1::JOB_STATE_QUEUED:
      return JobState::kQueued;
    case v1::JOB_STATE_RUNNING:
      return JobState::kRunning;
    case v1::JOB_STATE_SUCCEEDED:
      return JobState::kSucceeded;
    case v1::JOB_STATE_FAILED:
      return JobState::kFailed;
    case v1::JOB_STATE_CANCELLED:
      return JobState::kCancelled;
    default:
      return JobState::kUnspecified;
  }
}

Job FromProto(const v1::Job& in) {
  Job out;
  out.job_id = in.job_id();
  out.state = FromProto(in.state());
  out.name = in.name();
  out.request_id = in.request_id();
  out.owner = in.owner();
  out.create_time_s = in.create_time_s();
  out.start_time_s = in.start_time_s();
  out.end_time_s = in.end_time_s();
  out.num_frames = in.num_frames();
  out.num_points = in.num_points();
  out.duration_s = in.duration_s();
  const v1::JobProgress& p = in.progress();
  out.progress = {p.fraction(), p.stage(),      p.iteration(), p.max_iterations(),
                  p.loss(),     p.chamfer_mm(), p.elapsed_s(), p.eta_s()};
  out.cancel_requested = in.cancel_requested();
  out.attempts = in.attempts();
  if (in.error_code() != 0) out.error = absl::Status(static_cast<absl::StatusCode>(in.error_code()), in.error_message());
  const v1::CompletionSummary& s = in.summary();
  out.summary = {s.termination(),  s.iterations(),    s.initial_chamfer_mm(), s.final_chamfer_mm(),
                 s.init_s(),       s.run_s(),         s.used_init_encoder(),  s.best_iteration(),
                 s.starts_tried(), s.repairs_tried(), s.repairs_kept()};
  if (in.has_latents()) out.latents = FromProto(in.latents());
  out.queue_wait_s = in.queue_wait_s();
  out.expire_time_s = in.expire_time_s();
  return out;
}

CompletionInfo FromProto(const v1::CompletionInfo& in) {
  CompletionInfo out;
  const v1::CompletionLimits& l = in.limits();
  out.limits = {l.max_frames(), l.max_points_per_frame(), l.max_total_points(), l.max_duration_s(),
                l.max_iterations()};
  out.queue_capacity = in.queue_capacity();
  out.workers = in.workers();
  out.torch_threads = in.torch_threads();
  out.queued = in.queued();
  out.running = in.running();
  out.init_encoder = in.init_encoder();
  out.retention_s = in.retention_s();
  out.default_iterations = in.default_iterations();
  out.default_per_frame_start = in.default_per_frame_start();
  out.default_repair_passes = in.default_repair_passes();
  return out;
}

v1::SamplePrior ToProto(SamplePrior prior) {
  switch (prior) {
    case SamplePrior::kLearned:
      return v1::SAMPLE_PRIOR_LEARNED;
    case SamplePrior::kGaussian:
      return v1::SAMPLE_PRIOR_GAUSSIAN;
    default:
      return v1::SAMPLE_PRIOR_DEFAULT;
  }
}

SamplePrior FromProto(v1::SamplePrior prior) {
  switch (prior) {
    case v1::SAMPLE_PRIOR_LEARNED:
      return SamplePrior::kLearned;
    case v1::SAMPLE_PRIOR_GAUSSIAN:
      return SamplePrior::kGaussian;
    default:
      return SamplePrior::kDefault;
  }
}

}  // namespace motionprior::client
