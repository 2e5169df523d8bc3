#include "core/completion/segment_repair.h"

#include <torch/torch.h>

#include <cmath>
#include <algorithm>
#include <cstdint>

#include "absl/strings/str_cat.h"
#include "core/util/torch_boundary.h"

namespace motionprior::completion {

absl::StatusOr<TimeSpan> WorstWindow(const std::vector<double>& timestamps, const at::Tensor& per_frame_error,
                                     double window_seconds) {
  if (!(window_seconds > 0) || !std::isfinite(window_seconds)) {
    return absl::InvalidArgumentError("WorstWindow: window_seconds must be positive");
  }
  if (timestamps.empty()) return absl::InvalidArgumentError("WorstWindow: no frames");
  if (!per_frame_error.defined() || per_frame_error.dim() != 1 ||
      per_frame_error.size(0) != static_cast<int64_t>(timestamps.size())) {
    return absl::InvalidArgumentError(
        absl::StrCat("WorstWindow: per_frame_error must be [", timestamps.size(), "], one per timestamp"));
  }
  const at::Tensor error = per_frame_error.detach().to(torch::kDouble).contiguous();
  if (!torch::isfinite(error).all().item<bool>()) return absl::InvalidArgumentError("WorstWindow: a non-finite error");
  for (size_t f = 1; f < timestamps.size(); ++f) {
    if (!(timestamps[f] > timestamps[f - 1])) {
      return absl::InvalidArgumentError("WorstWindow: timestamps must be strictly increasing");
    }
  }
  const double* e = error.data_ptr<double>();
  const size_t n = timestamps.size();
  TimeSpan worst{timestamps[0], timestamps[0]};
  double worst_mean = -1.0;
  // Two pointers: [first, last) is the longest run from `first` within the window.
  size_t last = 0;
  double sum = 0.0;
  for (size_t first = 0; first < n; ++first) {
    // Windows that would run past the end are not whole: a frame or two
    // there would win on their own.
    if (first > 0 && timestamps[first] + window_seconds > timestamps[n - 1] + 1e-9) break;
    if (last < first + 1) last = first, sum = 0.0;
    while (last < n && timestamps[last] - timestamps[first] <= window_seconds + 1e-9) sum += e[last++];
    const double mean = sum / static_cast<double>(last - first);
    if (mean > worst_mean) worst_mean = mean, worst = {timestamps[first], timestamps[last - 1]};
    sum -= e[first];
  }
  return worst;
}

absl::StatusOr<motion::BodyMotion> SpliceFrames(const motion::BodyMotion& base, const motion::BodyMotion& patch,
                                                int64_t first_frame) {
  return CatchTorchErrors("SpliceFrames", [&]() -> absl::StatusOr<motion::BodyMotion> {
    const int64_t count = patch.num_frames();
    if (first_frame < 0 || count < 1 || first_frame + count > base.num_frames()) {
      return absl::InvalidArgumentError(absl::StrCat("SpliceFrames: a patch of ", count, " frames from frame ",
                                                     first_frame, " does not lie inside the base's ",
                                                     base.num_frames()));
    }
    if (patch.rotations.sizes().slice(1) != base.rotations.sizes().slice(1)) {
      return absl::InvalidArgumentError("SpliceFrames: the patch's joints differ from the base's");
    }
    const at::Tensor base_times = base.timestamps.to(torch::kDouble).narrow(0, first_frame, count);
    if (!torch::allclose(patch.timestamps.to(torch::kDouble), base_times, 0.0, 1e-4)) {
      return absl::InvalidArgumentError("SpliceFrames: the patch is not at the base's timestamps");
    }
    motion::BodyMotion spliced = base;
    spliced.rotations = base.rotations.clone();
    spliced.translation = base.translation.clone();
    spliced.rotations.narrow(0, first_frame, count).copy_(patch.rotations);
    spliced.translation.narrow(0, first_frame, count).copy_(patch.translation);
    return spliced;
  });
}

at::Tensor DenseTimestamps(double begin, double end, double fps) {
  if (!(end > begin)) return torch::full({1}, begin, torch::kDouble);
  const int64_t intervals = std::max<int64_t>(1, static_cast<int64_t>(std::ceil((end - begin) * fps - 1e-9)));
  at::Tensor times = torch::arange(intervals, torch::kDouble) / fps + begin;
  return torch::cat({times, torch::full({1}, end, torch::kDouble)});
}

at::Tensor IndicesInside(const at::Tensor& timestamps, TimeSpan span) {
  return torch::nonzero((timestamps >= span.begin) & (timestamps <= span.end)).flatten();
}

}  // namespace motionprior::completion
