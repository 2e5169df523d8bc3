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
                l.max_message_bytes(), l.max_sample_count(), l.max_duration_s()};
  out.training_step = in.training_step();
  out.validation_mpjpe_mm = in.validation_mpjpe_mm();
  out.notes = in.notes();
  out.server_version = in.server_version();
  return out;
}

}  // namespace motionprior::client
