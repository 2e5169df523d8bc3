// File: completion_input.h
//
// The conversion layer's checks for completion jobs, in terms of the request
// (every message names the field: "frames[12].points_m.values[40]: NaN"),
// before a job is stored or queued. Frames are checked one at a time so that
// an upload stream fails on its first bad frame, not after 50 MB.
//   INVALID_ARGUMENT   shapes, NaN / infinity, empty frames, timestamp order,
//                      fewer than 2 frames, bad options
//   RESOURCE_EXHAUSTED beyond a per-job limit of CompletionConfig
// Torch-free: the tensors are made by the run function (completion_runner.h).
#ifndef MOTIONPRIOR_SERVER_COMPLETION_INPUT_H_
#define MOTIONPRIOR_SERVER_COMPLETION_INPUT_H_

#include <cstdint>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "motionprior/v1/motion_prior.pb.h"
#include "server/job_manager.h"
#include "server/server_config.h"

namespace motionprior::server {

class CompletionInputChecker {
 public:
  explicit CompletionInputChecker(const CompletionConfig& config) : config_(config) {}

  // Checks the next frame; `field` names it ("frames[3]").
  absl::Status Add(const v1::PointCloudFrame& frame, absl::string_view field);
  // After the last frame (at least 2). `field` names the list ("frames").
  absl::StatusOr<JobInputSummary> Finish(absl::string_view field) const;

 private:
  const CompletionConfig& config_;
  int64_t frames_ = 0;
  int64_t points_ = 0;
  double first_time_s_ = 0.0;
  double last_time_s_ = 0.0;
  std::string last_field_;
};


// Checks `options` (named `field`), sets max_iterations to the server's
// default when it is 0 and an unset per_frame_start to the config's
// default_per_frame_start. Other unset optional fields stay unset: the run
// function gives them core's defaults.
absl::Status ResolveCompletionOptions(const CompletionConfig& config, v1::CompletionOptions* options,
                                      absl::string_view field);

// A whole CompleteRequest: frames, options (resolved in place), the summary
// (its max_iterations left to the caller, which knows how the completer
// counts them).
absl::StatusOr<JobInputSummary> CheckCompleteRequest(const CompletionConfig& config, v1::CompleteRequest* request);

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_COMPLETION_INPUT_H_
