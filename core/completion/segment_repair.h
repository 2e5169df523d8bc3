// File: segment_repair.h
//
// The pieces of a completion's segment repair (CompletionOptions::
// repair_passes): where a fit is worst, and a motion with one stretch of it
// replaced. A fit that ends in a wrong minimum is mostly wrong in one stretch
// of about a second (a turn the start took the wrong way, a limb on the wrong
// side); the rest fits the clouds within a few millimetres (docs/completion.md,
// "Segment repair"). Completing that stretch on its own and fitting the whole
// sequence again from the spliced motion gets it out; the completer does
// that, these find the stretch and splice.
// This header is torch-free beyond <ATen/core/Tensor.h>.
#ifndef MOTIONPRIOR_CORE_COMPLETION_SEGMENT_REPAIR_H_
#define MOTIONPRIOR_CORE_COMPLETION_SEGMENT_REPAIR_H_

#include <ATen/core/Tensor.h>

#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/motion/body_motion.h"

namespace motionprior::completion {

// A time span [begin, end], seconds.
struct TimeSpan {
  double begin = 0.0;
  double end = 0.0;
};

// The span of consecutive frames, at most `window_seconds` long, whose mean
// `per_frame_error` is the highest (ties: the earliest), among the windows
// that lie inside the sequence (the whole of it when it is shorter than the
// window). `timestamps` strictly increasing, one per error, all errors
// finite; window_seconds > 0. A window shorter than one frame interval is
// that one frame.
absl::StatusOr<TimeSpan> WorstWindow(const std::vector<double>& timestamps, const at::Tensor& per_frame_error,
                                     double window_seconds);

// `base` with its frames from `first_frame` on replaced by `patch`'s, which
// must lie inside base, be at base's timestamps there (within 0.1 ms) and
// have the same joints. Betas, timestamps and the other frames stay base's.
absl::StatusOr<motion::BodyMotion> SpliceFrames(const motion::BodyMotion& base, const motion::BodyMotion& patch,
                                                int64_t first_frame);

// Timestamps from `begin` to `end` at `fps`, both ends included (the last
// interval may be shorter): the dense motion a repair splices and encodes.
at::Tensor DenseTimestamps(double begin, double end, double fps);

// The indices of `timestamps` (a [T] double tensor) inside `span`.
at::Tensor IndicesInside(const at::Tensor& timestamps, TimeSpan span);

}  // namespace motionprior::completion

#endif  // MOTIONPRIOR_CORE_COMPLETION_SEGMENT_REPAIR_H_
