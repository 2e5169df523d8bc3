#include "server/convert.h"

#include <ATen/ATen.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"
#include "core/model/value_ranges.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::server {
namespace {

std::string ShapeString(const std::vector<int64_t>& shape) { return absl::StrCat("[", absl::StrJoin(shape, ", "), "]"); }

template <typename Repeated>
std::vector<int64_t> ShapeOfArray(const Repeated& shape) {
  return std::vector<int64_t>(shape.begin(), shape.end());
}

// Range limits of request values: core/model/value_ranges.h.
using model::kMaxAbsBeta;
using model::kMaxAbsHeadingRad;
using model::kMaxAbsLatent;
using model::kMaxAbsPositionM;
using model::kMaxAbsRotationValue;
using model::kMaxAbsStartTimeS;
using model::kMinDurationS;

// Checks `array` has exactly `expected` shape, matching values and finite
// entries within +-max_abs.
absl::Status CheckArray(const v1::FloatArray& array, const std::vector<int64_t>& expected, absl::string_view field,
                        double max_abs) {
  const std::vector<int64_t> shape = ShapeOfArray(array.shape());
  if (shape != expected) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".shape: expected ", ShapeString(expected), ", got ",
                                                   ShapeString(shape)));
  }
  int64_t count = 1;
  for (int64_t d : expected) count *= d;
  if (array.values_size() != count) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".values: shape ", ShapeString(expected), " needs ", count,
                                                   " values, got ", array.values_size()));
  }
  for (int i = 0; i < array.values_size(); ++i) {
    if (!std::isfinite(array.values(i))) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".values[", i, "]: ", array.values(i),
                                                     " is not a finite number"));
    }
    if (std::abs(array.values(i)) > max_abs) {
      return absl::InvalidArgumentError(absl::StrCat(field, ".values[", i, "]: ", array.values(i),
                                                     " is outside +-", max_abs));
    }
  }
  return absl::OkStatus();
}

// Checks every value is finite and within +-max_abs (infinity: finite only).
template <typename Repeated>
absl::Status CheckFiniteValues(const Repeated& values, absl::string_view field,
                               double max_abs = std::numeric_limits<double>::infinity()) {
  for (int i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values.Get(i))) {
      return absl::InvalidArgumentError(absl::StrCat(field, "[", i, "]: ", values.Get(i), " is not a finite number"));
    }
    if (std::abs(values.Get(i)) > max_abs) {
      return absl::InvalidArgumentError(absl::StrCat(field, "[", i, "]: ", values.Get(i), " is outside +-", max_abs));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckFiniteScalar(double value, absl::string_view field, double max_abs) {
  if (!std::isfinite(value)) return absl::InvalidArgumentError(absl::StrCat(field, ": must be finite"));
  if (std::abs(value) > max_abs) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": ", value, " is outside +-", max_abs));
  }
  return absl::OkStatus();
}

at::Tensor ToTensor(const float* data, std::vector<int64_t> shape) {
  at::Tensor t = at::empty(shape, at::kFloat);
  std::memcpy(t.data_ptr<float>(), data, t.numel() * sizeof(float));
  return t;
}

template <typename Repeated>
at::Tensor VectorTensor(const Repeated& values) {
  at::Tensor t = at::empty({static_cast<int64_t>(values.size())}, at::kFloat);
  for (int i = 0; i < values.size(); ++i) t.data_ptr<float>()[i] = static_cast<float>(values.Get(i));
  return t;
}

int64_t RotationWidth(v1::RotationFormat format) {
  switch (format) {
    case v1::ROTATION_FORMAT_AXIS_ANGLE:
      return 3;
    case v1::ROTATION_FORMAT_MATRIX:
      return 9;
    default:
      return 6;
  }
}

// Rows of R (3x3, row-major) must be orthonormal with det +1, within `tol`.
bool IsRotationMatrix(const float* r, double tol) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double dot = 0;
      for (int k = 0; k < 3; ++k) dot += double(r[3 * k + i]) * r[3 * k + j];
      if (std::abs(dot - (i == j ? 1.0 : 0.0)) > tol) return false;
    }
  }
  const double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                     r[2] * (r[3] * r[7] - r[4] * r[6]);
  return det > 0;
}

// The two 6D columns must be independent for Gram-Schmidt to give a rotation.
bool IsUsableSixD(const float* v) {
  const double a[3] = {v[0], v[1], v[2]}, b[3] = {v[3], v[4], v[5]};
  const double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  const double nb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  const double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  const double nc = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
  return na > 1e-6 && nb > 1e-6 && nc > 1e-6 * na * nb;
}

// [T, 20, w] wire rotations (checked) -> [T, 20, 6].
absl::StatusOr<at::Tensor> RotationsToSixD(const v1::FloatArray& array, v1::RotationFormat format, int64_t frames,
                                           absl::string_view field) {
  const int64_t joints = body::kNumModelledJoints;
  std::vector<int64_t> expected = {frames, joints, RotationWidth(format)};
  if (format == v1::ROTATION_FORMAT_MATRIX) expected = {frames, joints, 3, 3};
  MP_RETURN_IF_ERROR(CheckArray(array, expected, field, kMaxAbsRotationValue));
  const float* data = array.values().data();
  const int64_t width = RotationWidth(format);
  for (int64_t i = 0; i < frames * joints; ++i) {
    const float* r = data + i * width;
    const bool ok = format == v1::ROTATION_FORMAT_MATRIX ? IsRotationMatrix(r, 1e-3)
                    : format == v1::ROTATION_FORMAT_AXIS_ANGLE ? true
                                                               : IsUsableSixD(r);
    if (!ok) {
      return absl::InvalidArgumentError(absl::StrCat(
          field, ": frame ", i / joints, ", joint ", i % joints, " (", body::SmplJointNames()[body::ModelledJoints()[i % joints]],
          format == v1::ROTATION_FORMAT_MATRIX ? "): not a rotation matrix (orthonormal, det +1, tolerance 1e-3)"
                                               : "): the two 6D columns are zero or parallel"));
    }
  }
  return CatchTorchErrors(field, [&]() -> absl::StatusOr<at::Tensor> {
    if (format == v1::ROTATION_FORMAT_MATRIX) {
      return geometry::MatrixToSixD(ToTensor(data, {frames, joints, 3, 3})).contiguous();
    }
    if (format == v1::ROTATION_FORMAT_AXIS_ANGLE) {
      return geometry::MatrixToSixD(geometry::AxisAngleToMatrix(ToTensor(data, {frames, joints, 3}))).contiguous();
    }
    return ToTensor(data, {frames, joints, 6});
  });
}

absl::Status CheckRotationFormat(v1::RotationFormat format, absl::string_view field) {
  if (!v1::RotationFormat_IsValid(format)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": unknown rotation format ", static_cast<int>(format)));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckDuration(double duration, const ServiceLimits& limits, absl::string_view field) {
  if (!(std::isfinite(duration) && duration >= kMinDurationS)) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": must be a number of seconds >= ", kMinDurationS, ", got ", duration));
  }
  if (duration > limits.max_duration_s) {
    return absl::ResourceExhaustedError(absl::StrCat(field, ": ", duration, " s exceeds the limit of ",
                                                     limits.max_duration_s, " s (limits.max_duration_s)"));
  }
  return absl::OkStatus();
}

ModelShape ShapeOf(const model::MotionPriorRuntime& runtime) {
  const model::CheckpointMetadata& m = runtime.metadata();
  return {m.options.num_primitives, m.options.latent_dim, m.options.num_betas, m.model_version};
}

absl::StatusOr<motion::BodyMotion> BodyMotionFromProto(const v1::PoseSequence& sequence, const ServiceLimits& limits,
                                                       absl::string_view field) {
  const std::string ts_field = absl::StrCat(field, ".timestamps_s");
  const int64_t frames = sequence.timestamps_s_size();
  if (frames < 2) {
    return absl::InvalidArgumentError(absl::StrCat(ts_field, ": a motion needs at least 2 frames, got ", frames));
  }
  if (frames > limits.max_frames) {
    return absl::ResourceExhaustedError(absl::StrCat(ts_field, ": ", frames, " frames exceed the limit of ",
                                                     limits.max_frames, " (limits.max_frames)"));
  }
  MP_RETURN_IF_ERROR(CheckFiniteValues(sequence.timestamps_s(), ts_field));
  for (int64_t i = 1; i < frames; ++i) {
    // Compared as float32, the precision core keeps.
    if (!(static_cast<float>(sequence.timestamps_s(i)) > static_cast<float>(sequence.timestamps_s(i - 1)))) {
      return absl::InvalidArgumentError(absl::StrCat(ts_field, "[", i, "]: timestamps must increase strictly; ",
                                                     sequence.timestamps_s(i), " s follows ",
                                                     sequence.timestamps_s(i - 1), " s"));
    }
  }
  MP_RETURN_IF_ERROR(CheckRotationFormat(sequence.rotation_format(), absl::StrCat(field, ".rotation_format")));
  const double span = sequence.timestamps_s(frames - 1) - sequence.timestamps_s(0);
  if (span < kMinDurationS) {
    return absl::InvalidArgumentError(
        absl::StrCat(ts_field, ": the motion spans ", span, " s; at least ", kMinDurationS, " s"));
  }
  MP_RETURN_IF_ERROR(CheckFiniteScalar(sequence.timestamps_s(0), absl::StrCat(ts_field, "[0]"), kMaxAbsStartTimeS));
  MP_RETURN_IF_ERROR(CheckArray(sequence.translation_m(), {frames, 3}, absl::StrCat(field, ".translation_m"),
                                kMaxAbsPositionM));
  MP_RETURN_IF_ERROR(CheckFiniteValues(sequence.betas(), absl::StrCat(field, ".betas"), kMaxAbsBeta));
  if (!std::isfinite(sequence.fps()) || sequence.fps() < 0) {
    return absl::InvalidArgumentError(absl::StrCat(field, ".fps: must be >= 0 (0: irregular), got ", sequence.fps()));
  }
  motion::BodyMotion motion;
  MP_ASSIGN_OR_RETURN(motion.rotations, RotationsToSixD(sequence.rotations(), sequence.rotation_format(), frames,
                                                        absl::StrCat(field, ".rotations")));
  motion.translation = ToTensor(sequence.translation_m().values().data(), {frames, 3});
  motion.timestamps = VectorTensor(sequence.timestamps_s());
  motion.betas = VectorTensor(sequence.betas());
  motion.fps = sequence.fps();
  motion.name = sequence.name();
  return motion;
}

absl::StatusOr<model::Latents> LatentsFromProto(const v1::Latents& latents, const ModelShape& shape,
                                                const ServiceLimits& limits, absl::string_view field) {
  model::Latents out;
  if (!latents.model_version().empty() && latents.model_version() != shape.model_version) {
    // Same sizes do not make codes of another model meaningful here.
    return absl::FailedPreconditionError(absl::StrCat(field, ".model_version: the latents come from model \"",
                                                      latents.model_version(), "\", this server runs \"",
                                                      shape.model_version, "\" (clear the field to force)"));
  }
  MP_RETURN_IF_ERROR(
      CheckArray(latents.z(), {shape.num_primitives, shape.latent_dim}, absl::StrCat(field, ".z"), kMaxAbsLatent));
  out.z = ToTensor(latents.z().values().data(), {shape.num_primitives, shape.latent_dim});
  const std::string betas_field = absl::StrCat(field, ".betas");
  if (latents.betas_size() != 0 && latents.betas_size() != shape.num_betas) {
    return absl::InvalidArgumentError(absl::StrCat(betas_field, ": expected ", shape.num_betas,
                                                   " values (or none: the mean body), got ", latents.betas_size()));
  }
  MP_RETURN_IF_ERROR(CheckFiniteValues(latents.betas(), betas_field, kMaxAbsBeta));
  out.betas = latents.betas_size() == 0 ? at::zeros({shape.num_betas}, at::kFloat) : VectorTensor(latents.betas());
  const std::string origin_field = absl::StrCat(field, ".origin_m");
  if (latents.origin_m_size() != 0 && latents.origin_m_size() != 3) {
    return absl::InvalidArgumentError(absl::StrCat(origin_field, ": expected 3 values (or none), got ",
                                                   latents.origin_m_size()));
  }
  MP_RETURN_IF_ERROR(CheckFiniteValues(latents.origin_m(), origin_field, kMaxAbsPositionM));
  out.origin = latents.origin_m_size() == 0 ? at::zeros({3}, at::kFloat) : VectorTensor(latents.origin_m());
  MP_RETURN_IF_ERROR(CheckDuration(latents.duration_s(), limits, absl::StrCat(field, ".duration_s")));
  out.duration = latents.duration_s();
  MP_RETURN_IF_ERROR(CheckFiniteScalar(latents.start_time_s(), absl::StrCat(field, ".start_time_s"), kMaxAbsStartTimeS));
  out.start_time = latents.start_time_s();
  MP_RETURN_IF_ERROR(CheckFiniteScalar(latents.heading_rad(), absl::StrCat(field, ".heading_rad"), kMaxAbsHeadingRad));
  out.heading = latents.heading_rad();
  // mu / sigma are informational for Decode; keep them when well formed.
  out.mu = out.z;
  out.sigma = at::ones_like(out.z);
  return out;
}

void TensorToFloatArray(const at::Tensor& tensor, v1::FloatArray* out) {
  const at::Tensor t = tensor.to(at::kFloat).contiguous();
  out->clear_shape();
  for (int64_t d : t.sizes()) out->add_shape(d);
  out->mutable_values()->Resize(static_cast<int>(t.numel()), 0.0f);
  std::memcpy(out->mutable_values()->mutable_data(), t.data_ptr<float>(), t.numel() * sizeof(float));
}

void LatentsToProto(const model::Latents& latents, const std::string& model_version, v1::Latents* out) {
  TensorToFloatArray(latents.z, out->mutable_z());
  if (latents.mu.defined()) TensorToFloatArray(latents.mu, out->mutable_mu());
  if (latents.sigma.defined()) TensorToFloatArray(latents.sigma, out->mutable_sigma());
  v1::FloatArray scratch;
  TensorToFloatArray(latents.betas, &scratch);
  *out->mutable_betas() = scratch.values();
  TensorToFloatArray(latents.origin, &scratch);
  *out->mutable_origin_m() = scratch.values();
  out->set_duration_s(latents.duration);
  out->set_start_time_s(latents.start_time);
  out->set_heading_rad(latents.heading);
  out->set_model_version(model_version);
}

absl::StatusOr<at::Tensor> UniformTimestamps(double start_time, double duration, double fps,
                                             const ServiceLimits& limits, absl::string_view field) {
  if (!(std::isfinite(fps) && fps > 0)) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": must be a positive frame rate, got ", fps));
  }
  // Durations travel as float32 inside core (1.3 s arrives as 1.2999999523 s):
  // a frame within 1/1000 of a period of the end still counts.
  const double frames = std::floor(duration * fps + 1e-3) + 1;
  if (frames > static_cast<double>(limits.max_timestamps)) {
    return absl::ResourceExhaustedError(absl::StrCat(field, ": ", fps, " fps over ", duration, " s gives ", frames,
                                                     " timestamps, over the limit of ", limits.max_timestamps,
                                                     " (limits.max_timestamps)"));
  }
  const int64_t n = static_cast<int64_t>(frames);
  at::Tensor t = at::empty({n}, at::kDouble);
  for (int64_t k = 0; k < n; ++k) t.data_ptr<double>()[k] = start_time + static_cast<double>(k) / fps;
  return t;
}

absl::StatusOr<at::Tensor> DecodeTimestampsFromProto(const v1::DecodeRequest& request, const model::Latents& latents,
                                                     const ServiceLimits& limits) {
  const int64_t n = request.timestamps_s_size();
  if (n == 0) {
    if (request.fps() == 0) {
      return absl::InvalidArgumentError("timestamps_s: empty; give timestamps or a frame rate (fps)");
    }
    return UniformTimestamps(latents.start_time, latents.duration, request.fps(), limits, "fps");
  }
  if (request.fps() != 0) {
    return absl::InvalidArgumentError("fps: give either timestamps_s or fps, not both");
  }
  if (n > limits.max_timestamps) {
    return absl::ResourceExhaustedError(absl::StrCat("timestamps_s: ", n, " timestamps exceed the limit of ",
                                                     limits.max_timestamps, " (limits.max_timestamps)"));
  }
  MP_RETURN_IF_ERROR(CheckFiniteValues(request.timestamps_s(), "timestamps_s"));
  for (int64_t i = 1; i < n; ++i) {
    if (request.timestamps_s(i) < request.timestamps_s(i - 1)) {
      return absl::InvalidArgumentError(absl::StrCat("timestamps_s[", i, "]: must be sorted (non-decreasing); ",
                                                     request.timestamps_s(i), " s follows ",
                                                     request.timestamps_s(i - 1), " s"));
    }
  }
  // Extrapolating far outside the clip is allowed, but bounded like a duration.
  const double span = request.timestamps_s(n - 1) - latents.start_time;
  const double before = latents.start_time - request.timestamps_s(0);
  if (span > limits.max_duration_s || before > limits.max_duration_s) {
    return absl::ResourceExhaustedError(absl::StrCat("timestamps_s: reach more than limits.max_duration_s = ",
                                                     limits.max_duration_s, " s from start_time_s"));
  }
  at::Tensor t = at::empty({n}, at::kDouble);
  std::memcpy(t.data_ptr<double>(), request.timestamps_s().data(), n * sizeof(double));
  return t;
}

absl::Status CheckDecodeOutputs(const v1::DecodeOutputs& outputs, int64_t frames, int64_t num_vertices,
                                const ServiceLimits& limits, absl::string_view field) {
  MP_RETURN_IF_ERROR(CheckRotationFormat(outputs.rotation_format(), absl::StrCat(field, ".rotation_format")));
  // Bytes per frame in the response: rotations (<= 9 x 20), translation, timestamp, joints, vertices.
  double bytes_per_frame = 4.0 * (9 * body::kNumModelledJoints + 3) + 8;
  if (outputs.joints()) bytes_per_frame += 4.0 * 3 * body::kSmplNumBodyJoints;
  static_assert(4 * (9 * body::kNumModelledJoints + 3) + 8 + 4 * 3 * body::kSmplNumBodyJoints ==
                    kPoseAndJointsBytesPerFrame,
                "ServiceLimits::Validate must see the same response size");
  if (outputs.vertices()) {
    if (frames * num_vertices > limits.max_vertices) {
      return absl::ResourceExhaustedError(absl::StrCat(field, ".vertices: ", frames, " frames x ", num_vertices,
                                                       " vertices exceed the limit of ", limits.max_vertices,
                                                       " (limits.max_vertices)"));
    }
    bytes_per_frame += 4.0 * 3 * num_vertices;
  }
  if (outputs.bvh()) bytes_per_frame += 24 * 3 * 12 + 40;  // ~12 characters per channel.
  if (bytes_per_frame * frames > static_cast<double>(limits.max_message_bytes)) {
    return absl::ResourceExhaustedError(absl::StrCat(field, ": the response for ", frames, " frames would take about ",
                                                     static_cast<int64_t>(bytes_per_frame * frames),
                                                     " bytes, over limits.max_message_bytes = ",
                                                     limits.max_message_bytes));
  }
  return absl::OkStatus();
}

model::DecodeOptions DecodeOptionsFromProto(const v1::DecodeOutputs& outputs) {
  model::DecodeOptions options;
  options.joints = outputs.joints();
  options.vertices = outputs.vertices();
  return options;
}

absl::Status DecodedToProto(const model::DecodedMotion& decoded, const at::Tensor& timestamps,
                            v1::RotationFormat format, v1::DecodedMotion* out) {
  return CatchTorchErrors("Decode output", [&]() -> absl::Status {
    v1::PoseSequence* motion = out->mutable_motion();
    const at::Tensor& six_d = decoded.motion.rotations;  // [T, 20, 6]
    if (format == v1::ROTATION_FORMAT_MATRIX) {
      TensorToFloatArray(geometry::SixDToMatrix(six_d), motion->mutable_rotations());
    } else if (format == v1::ROTATION_FORMAT_AXIS_ANGLE) {
      TensorToFloatArray(geometry::MatrixToAxisAngle(geometry::SixDToMatrix(six_d)), motion->mutable_rotations());
    } else {
      format = v1::ROTATION_FORMAT_SIX_D;
      TensorToFloatArray(six_d, motion->mutable_rotations());
    }
    motion->set_rotation_format(format);
    TensorToFloatArray(decoded.motion.translation, motion->mutable_translation_m());
    const at::Tensor t = timestamps.to(at::kDouble).contiguous();
    motion->mutable_timestamps_s()->Resize(static_cast<int>(t.numel()), 0.0);
    std::memcpy(motion->mutable_timestamps_s()->mutable_data(), t.data_ptr<double>(), t.numel() * sizeof(double));
    v1::FloatArray betas;
    TensorToFloatArray(decoded.motion.betas, &betas);
    *motion->mutable_betas() = betas.values();
    motion->set_fps(decoded.motion.fps);
    if (decoded.joints.defined()) TensorToFloatArray(decoded.joints, out->mutable_joints_m());
    if (decoded.vertices.defined()) TensorToFloatArray(decoded.vertices, out->mutable_vertices_m());
    return absl::OkStatus();
  });
}

absl::StatusOr<model::EncodeOptions> EncodeOptionsFromProto(const v1::EncodeRequest& request,
                                                            const ServiceLimits& limits) {
  model::EncodeOptions options;
  if (!request.has_refinement()) {
    options.refine_iterations = limits.default_refine_iterations;
    return options;
  }
  const v1::EncodeRefinement& r = request.refinement();
  if (r.max_iterations() < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("refinement.max_iterations: must be >= 0, got ", r.max_iterations()));
  }
  if (r.max_iterations() > limits.max_refine_iterations) {
    return absl::ResourceExhaustedError(absl::StrCat("refinement.max_iterations: ", r.max_iterations(),
                                                     " exceeds the limit of ", limits.max_refine_iterations,
                                                     " (limits.max_refine_iterations)"));
  }
  if (!(std::isfinite(r.max_milliseconds()) && r.max_milliseconds() >= 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("refinement.max_milliseconds: must be a finite number >= 0, got ", r.max_milliseconds()));
  }
  if (r.max_milliseconds() > limits.max_refine_milliseconds) {
    return absl::ResourceExhaustedError(absl::StrCat("refinement.max_milliseconds: ", r.max_milliseconds(),
                                                     " exceeds the limit of ", limits.max_refine_milliseconds,
                                                     " (limits.max_refine_milliseconds)"));
  }
  options.refine_iterations = r.max_iterations();
  options.refine_milliseconds = r.max_milliseconds();
  return options;
}

void EncodeReportToProto(const model::EncodeReport& report, v1::EncodeReport* out) {
  out->set_refine_iterations(report.refine_iterations);
  out->set_stop_reason(report.stop_reason);
  out->set_mpjpe_before_mm(report.mpjpe_before_mm);
  out->set_mpjpe_after_mm(report.mpjpe_after_mm);
  out->set_loss_before(report.loss_before);
  out->set_loss_after(report.loss_after);
  out->set_refine_milliseconds(report.milliseconds);
}

absl::StatusOr<model::SampleOptions> SampleOptionsFromProto(const v1::SampleRequest& request,
                                                            const ModelShape& shape, const ServiceLimits& limits) {
  if (request.count() < 1) {
    return absl::InvalidArgumentError(absl::StrCat("count: must be >= 1, got ", request.count()));
  }
  if (request.count() > limits.max_sample_count) {
    return absl::ResourceExhaustedError(absl::StrCat("count: ", request.count(), " exceeds the limit of ",
                                                     limits.max_sample_count, " (limits.max_sample_count)"));
  }
  MP_RETURN_IF_ERROR(CheckDuration(request.duration_s(), limits, "duration_s"));
  model::SampleOptions options;
  options.count = request.count();
  options.duration = request.duration_s();
  options.seed = request.seed();
  if (request.has_temperature()) {
    // The runtime's range check names the field too; this one gives the wire name first.
    if (!(request.temperature() >= 0 && request.temperature() <= 10)) {
      return absl::InvalidArgumentError(absl::StrCat("temperature: must be in [0, 10], got ", request.temperature()));
    }
    options.temperature = request.temperature();
  }
  switch (request.prior()) {
    case v1::SAMPLE_PRIOR_DEFAULT:
      options.prior = model::SamplePrior::kDefault;
      break;
    case v1::SAMPLE_PRIOR_LEARNED:
      options.prior = model::SamplePrior::kLearned;
      break;
    case v1::SAMPLE_PRIOR_GAUSSIAN:
      options.prior = model::SamplePrior::kGaussian;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat("prior: unknown value ", static_cast<int>(request.prior())));
  }
  if (request.betas_size() > shape.num_betas) {
    return absl::InvalidArgumentError(absl::StrCat("betas: at most ", shape.num_betas, " values, got ",
                                                   request.betas_size()));
  }
  MP_RETURN_IF_ERROR(CheckFiniteValues(request.betas(), "betas", kMaxAbsBeta));
  if (request.betas_size() > 0) options.betas = VectorTensor(request.betas());
  if (request.has_given_z()) {
    const v1::FloatArray& given = request.given_z();
    const int64_t k = given.shape_size() == 2 ? given.shape(0) : 0;
    if (k < 1 || k >= shape.num_primitives) {
      return absl::InvalidArgumentError(absl::StrCat("given_z.shape: expected [k, ", shape.latent_dim,
                                                     "] with 1 <= k < ", shape.num_primitives, ", got ",
                                                     ShapeString(ShapeOfArray(given.shape()))));
    }
    MP_RETURN_IF_ERROR(CheckArray(given, {k, shape.latent_dim}, "given_z", kMaxAbsLatent));
    options.given = ToTensor(given.values().data(), {k, shape.latent_dim});
  }
  options.ground = !request.has_ground() || request.ground();
  if (request.decode_fps() != 0) {
    // Checked here so a bad rate fails before any sampling.
    MP_RETURN_IF_ERROR(UniformTimestamps(0.0, options.duration, request.decode_fps(), limits, "decode_fps").status());
  }
  return options;
}

absl::StatusOr<model::ContinueOptions> ContinueOptionsFromProto(const v1::SampleRequest& request,
                                                                const model::SampleOptions& sample,
                                                                const ServiceLimits& limits) {
  if (request.has_given_z() || request.betas_size() > 0) {
    return absl::InvalidArgumentError(
        "continue_from: not with given_z or betas (the given motion's primitives and shape are used)");
  }
  if (request.prior() == v1::SAMPLE_PRIOR_GAUSSIAN) {
    return absl::InvalidArgumentError("prior: continuing a motion needs the learned prior, not GAUSSIAN");
  }
  model::ContinueOptions options;
  options.extra_duration = sample.duration;
  options.count = sample.count;
  options.seed = sample.seed;
  options.temperature = sample.temperature;
  if (request.has_continue_fit_iterations()) {
    if (request.continue_fit_iterations() < 0) {
      return absl::InvalidArgumentError(absl::StrCat("continue_fit_iterations: must be >= 0, got ",
                                                     request.continue_fit_iterations()));
    }
    if (request.continue_fit_iterations() > limits.max_refine_iterations) {
      return absl::ResourceExhaustedError(absl::StrCat("continue_fit_iterations: ", request.continue_fit_iterations(),
                                                       " exceeds the limit of ", limits.max_refine_iterations,
                                                       " (limits.max_refine_iterations)"));
    }
    options.fit_iterations = request.continue_fit_iterations();
  }
  return options;
}

v1::SamplePrior SamplePriorToProto(model::SamplePrior prior) {
  switch (prior) {
    case model::SamplePrior::kLearned:
      return v1::SAMPLE_PRIOR_LEARNED;
    case model::SamplePrior::kGaussian:
      return v1::SAMPLE_PRIOR_GAUSSIAN;
    case model::SamplePrior::kDefault:
      break;
  }
  return v1::SAMPLE_PRIOR_DEFAULT;
}

}  // namespace motionprior::server
