// File: point_cloud_sequence.h
//
// The observations completion works from: unordered point clouds at
// timestamps, and the checks every solver (MotionCompleter, FitPerFrame) runs
// on them before any work.
#ifndef MOTIONPRIOR_CORE_COMPLETION_POINT_CLOUD_SEQUENCE_H_
#define MOTIONPRIOR_CORE_COMPLETION_POINT_CLOUD_SEQUENCE_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <vector>

#include "absl/status/status.h"

namespace motionprior::completion {

// The observations: one unordered cloud per timestamp.
struct PointCloudSequence {
  std::vector<at::Tensor> points;  // per frame [P_f, 3] float32, metres, Y up
  std::vector<double> timestamps;  // seconds, strictly increasing, one per frame
};

struct CompletionLimits {
  int64_t max_frames = 600;
  int64_t max_points_per_frame = 20000;
  int64_t max_total_points = 4'000'000;
  double max_duration_seconds = 60.0;
};

// Checks shapes, counts, finiteness, timestamp order and the limits; the
// message names the frame and what is wrong (e.g. "frame 3: point 17 is NaN",
// "timestamps[5] = 0.4 is not after timestamps[4] = 0.4").
absl::Status ValidatePointClouds(const PointCloudSequence& clouds, const CompletionLimits& limits = {});

}  // namespace motionprior::completion

#endif  // MOTIONPRIOR_CORE_COMPLETION_POINT_CLOUD_SEQUENCE_H_
