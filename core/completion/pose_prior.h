// File: pose_prior.h
//
// A Gaussian over single-frame body poses, learned from motion capture: the
// stand-in for VPoser (a learned per-frame pose prior, which this project
// cannot use) in baseline (a) of Table 1 (per_frame_fit.h). A pose is the 19
// non-root modelled joints' 6D rotations (114 numbers; the root orientation
// is the body's heading and is left free); its energy is the squared
// Mahalanobis distance to the training poses' mean,
//
//   E(theta) = |L^T (x - mu)|^2,   L L^T = (Sigma + eps I)^-1,   x = theta[1:20] flattened,
//
// which averages 114 on the training poses. What it buys over a plain
// distance from the rest pose: knees and elbows bent backwards, and other
// poses no one takes, cost much more than their angles alone; a per-frame fit
// to a body seen from the back then no longer fits it as a backward-facing
// body with hyper-extended joints (docs/completion.md).
#ifndef MOTIONPRIOR_CORE_COMPLETION_POSE_PRIOR_H_
#define MOTIONPRIOR_CORE_COMPLETION_POSE_PRIOR_H_

#include <ATen/core/Tensor.h>

#include <vector>

#include "absl/status/statusor.h"
#include "core/motion/body_motion.h"

namespace motionprior::completion {

struct GaussianPosePrior {
  at::Tensor mean;               // [114] float32
  at::Tensor precision_factor;   // [114, 114] float32, L above
  int64_t frames = 0;            // poses it was fitted to

  bool defined() const { return mean.defined(); }
  // rotations [N, 20, 6] (may require grad) -> E [N].
  at::Tensor Energy(const at::Tensor& rotations) const;
};

// Fits the prior to every frame of `clips` (ValidateBodyMotion each; at least
// 1,000 frames in all). `variance_floor` is eps above, in squared 6D units:
// it keeps joints that barely move in the data (a stiff spine) from getting
// an infinite stiffness.
absl::StatusOr<GaussianPosePrior> FitGaussianPosePrior(const std::vector<motion::BodyMotion>& clips,
                                                       double variance_floor = 1e-3);

}  // namespace motionprior::completion

#endif  // MOTIONPRIOR_CORE_COMPLETION_POSE_PRIOR_H_
