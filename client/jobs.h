// File: jobs.h
//
// The client's plain types for completion jobs (motionprior.v1.MotionCompletion
// in proto/motionprior/v1/motion_prior.proto; the calls are on
// MotionPriorClient). Units as in the proto: seconds, metres, millimetres for
// Chamfer distances; times of day are seconds since the Unix epoch.
#ifndef MOTIONPRIOR_CLIENT_JOBS_H_
#define MOTIONPRIOR_CLIENT_JOBS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "client/point_clouds.h"
#include "client/types.h"

namespace motionprior::client {

enum class JobState { kUnspecified, kQueued, kRunning, kSucceeded, kFailed, kCancelled };
// "QUEUED", "RUNNING", ...
const char* JobStateName(JobState state);
// "queued" / "QUEUED" / "running" / ... (case-insensitive).
absl::StatusOr<JobState> ParseJobState(const std::string& name);
// SUCCEEDED, FAILED or CANCELLED: the job will not change any more.
bool IsFinal(JobState state);

// Zero / unset: the server's defaults.
struct CompletionOptions {
  int64_t max_iterations = 0;
  double learning_rate = 0.0;
  std::optional<double> prior_weight{};
  std::optional<double> function_tolerance{};
  int64_t patience = 0;
  std::optional<bool> optimize_betas{};
  int64_t starts = 0;                        // facings given a short fit first, 1..8
  std::optional<int64_t> chamfer_vertices{};  // 0: every mesh vertex
  // A per-frame fit of every cloud is a second start (unset: the server's
  // default, on unless its config says otherwise).
  std::optional<bool> per_frame_start{};
  int64_t finalists = 0;  // facings' starts given a full fit each, 1..8 (0: the default, 1)
  // Segment repairs, 0..3 (unset: the server's default, CompletionInfo::default_repair_passes).
  std::optional<int64_t> repair_passes{};
};

struct CompleteRequest {
  std::vector<PointCloudFrame> frames{};  // >= 2, timestamps strictly increasing
  CompletionOptions options{};
  std::string name{};
  // Idempotency key; empty: the client makes one, so its own retries of the
  // submission never create a second job.
  std::string request_id{};
};

struct JobProgress {
  double fraction = 0.0;  // 0 .. 1
  std::string stage;      // queued, initializing, optimizing, finished
  int64_t iteration = 0;
  int64_t max_iterations = 0;
  double loss = 0.0;
  double chamfer_mm = 0.0;
  double elapsed_s = 0.0;
  double eta_s = 0.0;
};

struct CompletionSummary {
  std::string termination;  // "converged" or "max_iterations"
  int64_t iterations = 0;
  double initial_chamfer_mm = 0.0;
  double final_chamfer_mm = 0.0;
  double init_s = 0.0;
  double run_s = 0.0;
  bool used_init_encoder = false;
  int64_t best_iteration = 0;  // the iterate returned (0: the start)
  int64_t starts_tried = 0;    // starts given a short fit first (1: none)
  int64_t repairs_tried = 0;   // segment repairs run
  int64_t repairs_kept = 0;    // of those, the ones that won
};

struct Job {
  std::string job_id;
  JobState state = JobState::kUnspecified;
  std::string name;
  std::string request_id;
  // The principal whose bearer token submitted it ("" without token auth).
  std::string owner;
  double create_time_s = 0.0;
  double start_time_s = 0.0;
  double end_time_s = 0.0;
  int64_t num_frames = 0;
  int64_t num_points = 0;
  double duration_s = 0.0;
  JobProgress progress;
  bool cancel_requested = false;
  int attempts = 0;
  // FAILED / CANCELLED: why (absl::Status of the server's code and message).
  absl::Status error;
  CompletionSummary summary;
  // SUCCEEDED (GetJob, WaitJob, WatchJob; not ListJobs).
  std::optional<Latents> latents;
  double queue_wait_s = 0.0;
  double expire_time_s = 0.0;
};

struct ListJobsRequest {
  std::vector<JobState> states{};  // empty: all
  int page_size = 0;             // 0: 50
  std::string page_token{};
};

struct JobList {
  std::vector<Job> jobs;        // newest first
  std::string next_page_token;  // empty on the last page
};

struct JobResultRequest {
  // Decode at these timestamps (seconds, the input's clock) or at `fps` over
  // the input's span; neither: latents only.
  std::vector<double> timestamps_s{};
  double fps = 0.0;
  DecodeOutputs outputs{};
};

struct JobResult {
  Job job;  // without latents: they are below
  Latents latents;
  std::optional<DecodedMotion> decoded;
};

struct CompletionLimits {
  int64_t max_frames = 0;
  int64_t max_points_per_frame = 0;
  int64_t max_total_points = 0;
  double max_duration_s = 0.0;
  int64_t max_iterations = 0;
};

struct CompletionInfo {
  CompletionLimits limits;
  int queue_capacity = 0;
  int workers = 0;
  int torch_threads = 0;
  int queued = 0;
  int running = 0;
  std::string init_encoder;  // empty: none loaded
  double retention_s = 0.0;
  int64_t default_iterations = 0;
  bool default_per_frame_start = false;  // what an unset CompletionOptions::per_frame_start means
  int64_t default_repair_passes = 0;     // what an unset CompletionOptions::repair_passes means
};

struct UploadOptions {
  // A chunk (one stream message) is sent when it holds this many frames or
  // bytes, whichever comes first.
  int chunk_frames = 16;
  int64_t chunk_bytes = 4 << 20;
};

}  // namespace motionprior::client

#endif  // MOTIONPRIOR_CLIENT_JOBS_H_
