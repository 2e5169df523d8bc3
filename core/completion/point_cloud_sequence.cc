#include "core/completion/point_cloud_sequence.h"

#include <ATen/ATen.h>

#include <cmath>

#include "absl/strings/str_cat.h"

namespace motionprior::completion {

absl::Status ValidatePointClouds(const PointCloudSequence& clouds, const CompletionLimits& limits) {
  const int64_t frames = static_cast<int64_t>(clouds.points.size());
  if (frames == 0) return absl::InvalidArgumentError("points: no frames");
  if (static_cast<int64_t>(clouds.timestamps.size()) != frames) {
    return absl::InvalidArgumentError(absl::StrCat("timestamps: ", clouds.timestamps.size(), " timestamps for ",
                                                   frames, " point clouds"));
  }
  if (frames < 2) return absl::InvalidArgumentError("points: completion needs at least 2 frames");
  if (frames > limits.max_frames) {
    return absl::ResourceExhaustedError(
        absl::StrCat("points: ", frames, " frames exceed the limit of ", limits.max_frames));
  }
  int64_t total = 0;
  for (int64_t f = 0; f < frames; ++f) {
    const at::Tensor& p = clouds.points[f];
    if (!p.defined() || p.dim() != 2 || p.size(1) != 3) {
      return absl::InvalidArgumentError(absl::StrCat("points[", f, "]: expected a [P, 3] array, got ",
                                                     p.defined() ? c10::str(p.sizes()) : "nothing"));
    }
    if (p.scalar_type() != at::kFloat && p.scalar_type() != at::kDouble) {
      return absl::InvalidArgumentError(absl::StrCat("points[", f, "]: expected float32 or float64"));
    }
    if (p.size(0) == 0) return absl::InvalidArgumentError(absl::StrCat("points[", f, "]: empty point cloud"));
    if (p.size(0) > limits.max_points_per_frame) {
      return absl::ResourceExhaustedError(absl::StrCat("points[", f, "]: ", p.size(0),
                                                       " points exceed the limit of ", limits.max_points_per_frame,
                                                       " per frame"));
    }
    const at::Tensor bad = (~at::isfinite(p)).any(1).nonzero();
    if (bad.numel() > 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("points[", f, "]: point ", bad[0][0].item<int64_t>(), " is NaN or infinite"));
    }
    total += p.size(0);
    const double t = clouds.timestamps[f];
    if (!std::isfinite(t)) return absl::InvalidArgumentError(absl::StrCat("timestamps[", f, "]: not finite"));
    if (f > 0 && !(t > clouds.timestamps[f - 1])) {
      return absl::InvalidArgumentError(absl::StrCat("timestamps[", f, "] = ", t, " is not after timestamps[",
                                                     f - 1, "] = ", clouds.timestamps[f - 1],
                                                     " (timestamps must be strictly increasing)"));
    }
  }
  if (total > limits.max_total_points) {
    return absl::ResourceExhaustedError(
        absl::StrCat("points: ", total, " points in all exceed the limit of ", limits.max_total_points));
  }
  const double span = clouds.timestamps.back() - clouds.timestamps.front();
  if (span > limits.max_duration_seconds) {
    return absl::ResourceExhaustedError(absl::StrCat("timestamps: span of ", span, " s exceeds the limit of ",
                                                     limits.max_duration_seconds, " s"));
  }
  return absl::OkStatus();
}

}  // namespace motionprior::completion
