// File: convert.h
//
// The conversion layer between motionprior.v1 messages and core types. Every
// field is checked here, before anything reaches core:
// - shapes (FloatArray.shape against the expected one, values against the
//   shape), finiteness (the first bad element is named), rotation validity
//   (orthonormal matrices, non-degenerate 6D columns), timestamp order;
// - configured limits (ServiceLimits) -> RESOURCE_EXHAUSTED.
// Error messages start with the field's path in the request, e.g.
// "motion.rotations.values[40]: NaN" or "timestamps_s[3]: 0.1 s follows 0.2 s".
//
// Rotations: the wire carries 6D, axis-angle or matrices (RotationFormat);
// core works in 6D (first two columns of R), converted with
// core/geometry/rotations.h.
#ifndef MOTIONPRIOR_SERVER_CONVERT_H_
#define MOTIONPRIOR_SERVER_CONVERT_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/model/prior_runtime.h"
#include "core/motion/body_motion.h"
#include "motionprior/v1/motion_prior.pb.h"
#include "server/server_config.h"

namespace motionprior::server {

// The sizes a model accepts: m, D, S.
struct ModelShape {
  int64_t num_primitives = 0;
  int64_t latent_dim = 0;
  int64_t num_betas = 0;
  std::string model_version;
};
ModelShape ShapeOf(const model::MotionPriorRuntime& runtime);

// Encode input: T >= 2 frames, T <= limits.max_frames, strictly increasing
// timestamps; betas cut or zero-padded to S later by core.
absl::StatusOr<motion::BodyMotion> BodyMotionFromProto(const v1::PoseSequence& sequence, const ServiceLimits& limits,
                                                       absl::string_view field);

// Decode / Sample input; mu and sigma are ignored (not needed to decode);
// empty betas mean the mean body (zeros). A model_version other than the
// server's is FAILED_PRECONDITION (empty: not checked).
absl::StatusOr<model::Latents> LatentsFromProto(const v1::Latents& latents, const ModelShape& shape,
                                                const ServiceLimits& limits, absl::string_view field);
void LatentsToProto(const model::Latents& latents, const std::string& model_version, v1::Latents* out);

// The timestamps a DecodeRequest asks for: explicit (finite, non-decreasing)
// or a uniform grid at `fps` over [start_time, start_time + duration].
absl::StatusOr<at::Tensor> DecodeTimestampsFromProto(const v1::DecodeRequest& request, const model::Latents& latents,
                                                     const ServiceLimits& limits);
// [n] timestamps t_0 + k / fps, k = 0 .. floor(duration * fps); `field` names the fps.
absl::StatusOr<at::Tensor> UniformTimestamps(double start_time, double duration, double fps,
                                             const ServiceLimits& limits, absl::string_view field);

// Checks that decoding `frames` frames with `outputs` stays within the limits
// (vertex count, estimated response size).
absl::Status CheckDecodeOutputs(const v1::DecodeOutputs& outputs, int64_t frames, int64_t num_vertices,
                                const ServiceLimits& limits, absl::string_view field);
model::DecodeOptions DecodeOptionsFromProto(const v1::DecodeOutputs& outputs);

// Core's decoded motion -> the wire, rotations in `format`. `timestamps` [T]
// are the requested ones (double: echoed exactly; core keeps float32).
absl::Status DecodedToProto(const model::DecodedMotion& decoded, const at::Tensor& timestamps,
                            v1::RotationFormat format, v1::DecodedMotion* out);

// Sample options after validating count, duration, temperature and the decode rate.
// Encode's refinement budget: request.refinement when present (each field
// checked against the limits, named in errors), else the server's default.
absl::StatusOr<model::EncodeOptions> EncodeOptionsFromProto(const v1::EncodeRequest& request,
                                                            const ServiceLimits& limits);
void EncodeReportToProto(const model::EncodeReport& report, v1::EncodeReport* out);

// duration > 0, finite and within limits.max_duration_s; errors name `field`.
absl::Status CheckDuration(double duration, const ServiceLimits& limits, absl::string_view field);

// Sample's fields; shape gives m, D and S for betas and given_z.
absl::StatusOr<model::SampleOptions> SampleOptionsFromProto(const v1::SampleRequest& request, const ModelShape& shape,
                                                            const ServiceLimits& limits);
// A request with continue_from: its count, seed and temperature from `sample`
// (SampleOptionsFromProto's), duration_s as the extra duration.
// continue_fit_iterations is bounded by limits.max_refine_iterations.
absl::StatusOr<model::ContinueOptions> ContinueOptionsFromProto(const v1::SampleRequest& request,
                                                                const model::SampleOptions& sample,
                                                                const ServiceLimits& limits);
v1::SamplePrior SamplePriorToProto(model::SamplePrior prior);

// FloatArray helpers (exposed for tests).
void TensorToFloatArray(const at::Tensor& tensor, v1::FloatArray* out);

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_CONVERT_H_
