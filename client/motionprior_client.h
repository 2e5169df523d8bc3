// File: motionprior_client.h
//
// MotionPriorClient: the light C++ client of motionprior.v1.MotionPrior and
// motionprior.v1.MotionCompletion (no libtorch, no generated protobuf types in
// this header; plain types in client/types.h and client/jobs.h). Every call has a
// deadline (CallOptions.timeout_s or ClientOptions.timeout_s, covering all
// attempts) and is retried with exponential backoff (+-20% jitter) while the
// server answers UNAVAILABLE (starting up, loading the model, restarting).
//
//   MP_ASSIGN_OR_RETURN(auto client, MotionPriorClient::Connect({.target = "127.0.0.1:50051"}));
//   MP_ASSIGN_OR_RETURN(Latents latents, client->Encode(motion));
//   MP_ASSIGN_OR_RETURN(DecodedMotion out, client->Decode(latents, {0.0, 0.033, 0.1}, {.joints = true}));
//   MP_ASSIGN_OR_RETURN(Job job, client->Complete({.frames = clouds}));
//   MP_ASSIGN_OR_RETURN(job, client->WatchJob(job.job_id, [](const Job& j) { ...; return true; }));
//   MP_ASSIGN_OR_RETURN(JobResult result, client->GetJobResult(job.job_id, {.fps = 30}));
//
// Shapes and units are those of proto/motionprior/v1/motion_prior.proto:
// rotations [T, 20, 6 | 3 | 3x3] of the modelled SMPL joints, translation
// [T, 3] metres, timestamps seconds. Error codes are the server's (see
// docs/api.md); transport failures are UNAVAILABLE / DEADLINE_EXCEEDED.
// Thread-safe: one client may be shared by many threads.
#ifndef MOTIONPRIOR_CLIENT_MOTIONPRIOR_CLIENT_H_
#define MOTIONPRIOR_CLIENT_MOTIONPRIOR_CLIENT_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/jobs.h"
#include "client/types.h"

namespace motionprior::client {

// TLS towards a server started with a certificate (docs/api.md, "TLS").
struct ClientTls {
  bool enabled = false;
  // PEM: the CA that signed the server's certificate (empty: the system's
  // roots), and this client's certificate chain and key for a server that
  // requires mutual TLS (both or neither).
  std::string ca_file;
  std::string cert_file;
  std::string key_file;
  // Check the server's certificate for this name instead of the target's
  // host (e.g. a certificate for "prior.internal" reached by IP address).
  std::string server_name;
};

struct ClientOptions {
  // gRPC target, e.g. "127.0.0.1:50051" or "dns:///prior.example:50051".
  std::string target = "127.0.0.1:50051";
  ClientTls tls;
  // Sent as "authorization: Bearer <token>" on every call (servers started
  // with --token-file need one; "" = none). Use it over TLS off loopback: a
  // token on a plaintext connection can be read by anyone on the path.
  std::string bearer_token;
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
  std::string request_id{};
};

class FrameUploader;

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
  // With the server's default refinement (ModelInfo::default_refine_iterations).
  absl::StatusOr<Latents> Encode(const PoseSequence& motion, const CallOptions& call = {}) const;
  // With this refinement budget, and the report of what it gained.
  absl::StatusOr<EncodeResult> Encode(const PoseSequence& motion, const EncodeRefinement& refinement,
                                      const CallOptions& call = {}) const;
  // At explicit timestamps (seconds, non-decreasing, on the encoded clip's clock).
  absl::StatusOr<DecodedMotion> Decode(const Latents& latents, const std::vector<double>& timestamps_s,
                                       const DecodeOutputs& outputs = {}, const CallOptions& call = {}) const;
  // At `fps` over [start_time_s, start_time_s + duration_s].
  absl::StatusOr<DecodedMotion> DecodeAtFps(const Latents& latents, double fps, const DecodeOutputs& outputs = {},
                                            const CallOptions& call = {}) const;
  absl::StatusOr<SampleResult> Sample(const SampleRequest& request, const CallOptions& call = {}) const;

  // ---- Completion jobs (motionprior.v1.MotionCompletion) ----
  // Submits a job and returns it at once (QUEUED). An input larger than
  // upload.chunk_bytes travels as an UploadPointClouds stream of chunks.
  // Retried on UNAVAILABLE under one request_id: never two jobs.
  absl::StatusOr<Job> Complete(const CompleteRequest& request, const CallOptions& call = {},
                               const UploadOptions& upload = {}) const;
  // A frame-streaming writer for a capture pipeline: `request` without
  // frames (or with the first ones); Write() frames as they are captured;
  // Finish() closes the stream and returns the job. The stream's deadline is
  // the call's: give a timeout_s covering the capture.
  absl::StatusOr<std::unique_ptr<FrameUploader>> StartUpload(const CompleteRequest& request,
                                                                   const UploadOptions& upload = {},
                                                                   const CallOptions& call = {}) const;
  absl::StatusOr<Job> GetJob(const std::string& job_id, const CallOptions& call = {}) const;
  absl::StatusOr<JobList> ListJobs(const ListJobsRequest& request = {}, const CallOptions& call = {}) const;
  // Until the job is final, or DEADLINE_EXCEEDED at the call's deadline while
  // the job keeps running.
  absl::StatusOr<Job> WaitJob(const std::string& job_id, const CallOptions& call = {}) const;
  // A queued job ends CANCELLED at once, a running one soon after (WaitJob).
  absl::StatusOr<Job> CancelJob(const std::string& job_id, const CallOptions& call = {}) const;
  // Calls `on_update` with every update until the job is final and returns
  // that final job; `on_update` returning false stops (CANCELLED). Updates at
  // most `max_updates_per_s` a second (0: the server's 10).
  absl::StatusOr<Job> WatchJob(const std::string& job_id, const std::function<bool(const Job&)>& on_update,
                               double max_updates_per_s = 0.0, const CallOptions& call = {}) const;
  // A succeeded job's latents, decoded when `request` asks (FAILED_PRECONDITION
  // for a job in any other state).
  absl::StatusOr<JobResult> GetJobResult(const std::string& job_id, const JobResultRequest& request = {},
                                         const CallOptions& call = {}) const;
  absl::StatusOr<CompletionInfo> GetCompletionInfo(const CallOptions& call = {}) const;

 private:
  struct Impl;
  explicit MotionPriorClient(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// An open UploadPointClouds stream (MotionPriorClient::StartUpload). Frames
// are buffered into chunks (UploadOptions) and sent as they fill. Not
// thread-safe; destroying it before Finish abandons the upload (no job).
class FrameUploader {
 public:
  ~FrameUploader();
  FrameUploader(const FrameUploader&) = delete;
  FrameUploader& operator=(const FrameUploader&) = delete;

  // Fails once the server has ended the stream (e.g. INVALID_ARGUMENT naming
  // a bad frame); the status is the server's.
  absl::Status Write(const PointCloudFrame& frame);
  // Sends what is buffered, closes the stream: the job is submitted.
  absl::StatusOr<Job> Finish();
  // Frames written so far.
  int64_t frames_written() const;

 private:
  friend class MotionPriorClient;
  struct State;
  explicit FrameUploader(std::unique_ptr<State> state);
  absl::Status SendChunk();
  std::unique_ptr<State> state_;
};

}  // namespace motionprior::client

#endif  // MOTIONPRIOR_CLIENT_MOTIONPRIOR_CLIENT_H_
