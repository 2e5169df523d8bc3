// File: types.h
//
// The client's plain types for the MotionPrior RPCs (Encode, Decode, Sample,
// GetModelInfo): no libtorch, no generated protobuf types. Shapes and units
// are those of proto/motionprior/v1/motion_prior.proto.
#ifndef MOTIONPRIOR_CLIENT_TYPES_H_
#define MOTIONPRIOR_CLIENT_TYPES_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace motionprior::client {

// prod(shape) floats, row-major.
struct FloatArray {
  std::vector<int64_t> shape;
  std::vector<float> values;
  int64_t NumElements() const;
};

enum class RotationFormat { kSixD, kAxisAngle, kMatrix };
// "6d", "axis_angle", "matrix".
const char* RotationFormatName(RotationFormat format);
absl::StatusOr<RotationFormat> ParseRotationFormat(const std::string& name);
// Numbers per joint: 6, 3 or 9.
int RotationWidth(RotationFormat format);

struct PoseSequence {
  RotationFormat rotation_format = RotationFormat::kSixD;
  FloatArray rotations;              // [T, 20, 6], [T, 20, 3] or [T, 20, 3, 3]
  FloatArray translation_m;          // [T, 3]
  std::vector<double> timestamps_s;  // [T]
  std::vector<float> betas;          // [S]
  double fps = 0.0;
  std::string name;
};

struct Latents {
  FloatArray z;      // [m, D]
  FloatArray mu;     // [m, D] (Encode only)
  FloatArray sigma;  // [m, D] (Encode only)
  std::vector<float> betas;
  double duration_s = 0.0;
  double start_time_s = 0.0;
  std::vector<float> origin_m;  // [3]
  std::string model_version;
  double heading_rad = 0.0;  // the first frame's facing direction about +Y
};

// Semi-amortized Encode: refine the encoder's latents by steps of the
// reconstruction loss through the decoder (proto EncodeRefinement).
struct EncodeRefinement {
  int64_t max_iterations = 0;     // 0 = the encoder's latents as they are
  double max_milliseconds = 0.0;  // 0 = no time budget beyond the deadline
};

// What a refining Encode did and gained (proto EncodeReport).
struct EncodeReport {
  int64_t refine_iterations = 0;
  std::string stop_reason;
  double mpjpe_before_mm = 0.0;
  double mpjpe_after_mm = 0.0;
  double loss_before = 0.0;
  double loss_after = 0.0;
  double refine_milliseconds = 0.0;
};

struct EncodeResult {
  Latents latents;  // z refined; mu the encoder's
  EncodeReport report;
};

struct DecodeOutputs {
  RotationFormat rotation_format = RotationFormat::kSixD;
  bool joints = false;    // [T, 22, 3]
  bool vertices = false;  // [T, V, 3]
  bool bvh = false;       // BVH text in the body model's skeleton
};

struct DecodedMotion {
  PoseSequence motion;
  FloatArray joints_m;
  FloatArray vertices_m;
  std::string bvh;
};

// The distribution Sample draws primitives from (proto SamplePrior).
enum class SamplePrior {
  kDefault,   // the server's learned sequence prior when it has one, else kGaussian
  kLearned,   // p(z_1..z_m | T, betas) learned from real motion
  kGaussian,  // N(0, I) per primitive (the paper's)
};
// "default", "learned", "gaussian".
const char* SamplePriorName(SamplePrior prior);
absl::StatusOr<SamplePrior> ParseSamplePrior(const std::string& name);

struct SampleRequest {
  int count = 1;
  double duration_s = 4.0;              // with continue_from: the seconds after it
  uint64_t seed = 0;
  std::optional<double> temperature{};  // unset: 1; in [0, 10]
  double decode_fps = 0.0;            // > 0: decode each sample at this rate
  DecodeOutputs decode_outputs{};
  SamplePrior prior = SamplePrior::kDefault;
  std::vector<float> betas{};           // body shape (empty: the mean body)
  std::optional<FloatArray> given_z{};    // [k, D], 1 <= k < m: the first primitives, kept
  // Continue this motion (learned prior only): its primitives are fitted and
  // the rest drawn for duration_s seconds more.
  std::optional<PoseSequence> continue_from{};
  std::optional<int> continue_fit_iterations{};  // unset: 100
  // Stand each draw on the training motions' floor (latents.origin.y);
  // false: origin.y 0. Ignored with continue_from.
  bool ground = true;
};

struct SampleResult {
  std::vector<Latents> latents;
  std::vector<DecodedMotion> decoded;  // empty unless decode_fps > 0
  SamplePrior prior = SamplePrior::kGaussian;  // what was drawn from: kLearned or kGaussian
  std::string sequence_prior_version;          // "" for kGaussian
};

struct Limits {
  int64_t max_frames = 0;
  int64_t max_timestamps = 0;
  int64_t max_vertices = 0;
  int64_t max_message_bytes = 0;
  int64_t max_sample_count = 0;
  double max_duration_s = 0.0;
  int64_t max_refine_iterations = 0;
  double max_refine_milliseconds = 0.0;
};

struct BodyModelInfo {
  std::string name;
  std::string fingerprint;
  int64_t num_vertices = 0;
  int64_t num_joints = 0;
  int64_t num_betas = 0;
};

struct ModelInfo {
  std::string model_version;
  int64_t num_primitives = 0;  // m
  int64_t latent_dim = 0;      // D
  int64_t num_betas = 0;       // S
  std::vector<std::string> pose_joint_names;
  std::vector<std::string> output_joint_names;
  BodyModelInfo body_model;
  Limits limits;
  int64_t training_step = 0;
  double validation_mpjpe_mm = 0.0;
  std::string notes;
  int64_t default_refine_iterations = 0;  // Encode's refinement when a request names none
  // The learned sequence prior Sample uses by default ("" = none: N(0, I)).
  std::string sequence_prior_version;
  int64_t sequence_prior_step = 0;
  double sequence_prior_validation_nll = 0.0;  // nats per latent dimension, held-out subjects
  std::string server_version;
};

enum class HealthStatus { kUnknown, kServing, kNotServing, kServiceUnknown };
const char* HealthStatusName(HealthStatus status);

}  // namespace motionprior::client

#endif  // MOTIONPRIOR_CLIENT_TYPES_H_
