// File: motion_batch.h
//
// MotionBatch: motions as the network sees them (METHOD.md, "Representation"
// and "Time"): per clip, tau = (t - t_0) / T in [0, 1] with T the clip's
// duration, the root's horizontal position made relative to the first frame,
// and padding for clips of unequal length.
#ifndef MOTIONPRIOR_CORE_MODEL_MOTION_BATCH_H_
#define MOTIONPRIOR_CORE_MODEL_MOTION_BATCH_H_

#include <ATen/core/Tensor.h>

#include <vector>

#include "absl/status/statusor.h"
#include "core/motion/body_motion.h"

namespace motionprior::model {

struct MotionBatch {
  at::Tensor rotations;    // [B, n, 20, 6]
  at::Tensor translation;  // [B, n, 3] metres; x and z relative to the first frame.
  at::Tensor tau;          // [B, n], 0 at the first frame, 1 at the last.
  at::Tensor padding;      // [B, n] bool, true where a shorter clip was padded.
  at::Tensor betas;        // [B, S]
  at::Tensor duration;     // [B] seconds (T).
  at::Tensor start_time;   // [B] seconds (t_0).
  at::Tensor origin;       // [B, 3] (x_0, 0, z_0) taken out of translation.

  int64_t size() const { return tau.defined() ? tau.size(0) : 0; }
  int64_t max_frames() const { return tau.defined() ? tau.size(1) : 0; }
  // [B, n] float, 1 for real frames and 0 for padding.
  at::Tensor valid() const;
};

// Builds a batch from validated motions (each >= 2 frames, T > 0); betas are
// cut or zero-padded to `num_betas`. Errors name the motion.
absl::StatusOr<MotionBatch> MakeMotionBatch(const std::vector<const motion::BodyMotion*>& motions,
                                            int64_t num_betas);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_MOTION_BATCH_H_
