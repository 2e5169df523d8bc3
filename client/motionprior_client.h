// File: motionprior_client.h
//
// MotionPriorClient: the light C++ client of motionprior.v1.MotionPrior (no
// libtorch, no generated protobuf types in this header). Every call has a
// deadline (CallOptions.timeout_s or ClientOptions.timeout_s, covering all
// attempts) and is retried with exponential backoff (+-20% jitter) while the
// server answers UNAVAILABLE (starting up, loading the model, restarting).
//
//   MP_ASSIGN_OR_RETURN(auto client, MotionPriorClient::Connect({.target = "127.0.0.1:50051"}));
//   MP_ASSIGN_OR_RETURN(Latents latents, client->Encode(motion));
//   MP_ASSIGN_OR_RETURN(DecodedMotion out, client->Decode(latents, {0.0, 0.033, 0.1}, {.joints = true}));
//
// Shapes and units are those of proto/motionprior/v1/motion_prior.proto:
// rotations [T, 20, 6 | 3 | 3x3] of the modelled SMPL joints, translation
// [T, 3] metres, timestamps seconds. Error codes are the server's (see
// docs/api.md); transport failures are UNAVAILABLE / DEADLINE_EXCEEDED.
// Thread-safe: one client may be shared by many threads.
#ifndef MOTIONPRIOR_CLIENT_MOTIONPRIOR_CLIENT_H_
#define MOTIONPRIOR_CLIENT_MOTIONPRIOR_CLIENT_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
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

struct SampleRequest {
  int count = 1;
  double duration_s = 4.0;
  uint64_t seed = 0;
  std::optional<double> temperature;  // unset: 1
  double decode_fps = 0.0;            // > 0: decode each sample at this rate
  DecodeOutputs decode_outputs;
};

struct SampleResult {
  std::vector<Latents> latents;
  std::vector<DecodedMotion> decoded;  // empty unless decode_fps > 0
};

struct Limits {
  int64_t max_frames = 0;
  int64_t max_timestamps = 0;
  int64_t max_vertices = 0;
  int64_t max_message_bytes = 0;
  int64_t max_sample_count = 0;
  double max_duration_s = 0.0;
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
  std::string server_version;
};

enum class HealthStatus { kUnknown, kServing, kNotServing, kServiceUnknown };
const char* HealthStatusName(HealthStatus status);

struct ClientOptions {
  // gRPC target, e.g. "127.0.0.1:50051" or "dns:///prior.example:50051".
  std::string target = "127.0.0.1:50051";
  // Deadline of one call, all retries included, seconds (> 0).
  double timeout_s = 30.0;
  // Attempts per call while the server answers UNAVAILABLE (>= 1).
  int max_attempts = 5;
  // Backoff before the 2nd attempt, growth per attempt, cap; seconds.
  double initial_backoff_s = 0.05;
  double backoff_multiplier = 2.0;
  double max_backoff_s = 2.0;
  // Largest message sent or received, bytes (match the server's limit).
  int max_message_bytes = 64 << 20;
  // Open a TCP connection of this client's own instead of sharing gRPC's
  // process-wide one to the same target (load generators, tests).
  bool own_connection = false;
  absl::Status Validate() const;
};

struct CallOptions {
  // > 0 overrides ClientOptions.timeout_s for this call.
  double timeout_s = 0.0;
  // Sent as "x-request-id" metadata; the server logs it.
  std::string request_id;
};

class MotionPriorClient {
 public:
  // Creates the channel (lazily connected: errors show up on the first call).
  static absl::StatusOr<std::unique_ptr<MotionPriorClient>> Connect(const ClientOptions& options);
  ~MotionPriorClient();
  MotionPriorClient(const MotionPriorClient&) = delete;
  MotionPriorClient& operator=(const MotionPriorClient&) = delete;

  absl::StatusOr<ModelInfo> GetModelInfo(const CallOptions& call = {}) const;
  // grpc.health.v1 Check; `service` "" is the whole server,
  // "motionprior.v1.MotionPrior" the prior. Not retried (it is the probe).
  absl::StatusOr<HealthStatus> Health(const std::string& service = "", const CallOptions& call = {}) const;
  absl::StatusOr<Latents> Encode(const PoseSequence& motion, const CallOptions& call = {}) const;
  // At explicit timestamps (seconds, non-decreasing, on the encoded clip's clock).
  absl::StatusOr<DecodedMotion> Decode(const Latents& latents, const std::vector<double>& timestamps_s,
                                       const DecodeOutputs& outputs = {}, const CallOptions& call = {}) const;
  // At `fps` over [start_time_s, start_time_s + duration_s].
  absl::StatusOr<DecodedMotion> DecodeAtFps(const Latents& latents, double fps, const DecodeOutputs& outputs = {},
                                            const CallOptions& call = {}) const;
  absl::StatusOr<SampleResult> Sample(const SampleRequest& request, const CallOptions& call = {}) const;

 private:
  struct Impl;
  explicit MotionPriorClient(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace motionprior::client

#endif  // MOTIONPRIOR_CLIENT_MOTIONPRIOR_CLIENT_H_
