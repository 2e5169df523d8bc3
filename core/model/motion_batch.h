// File: motion_batch.h
//
// MotionBatch: motions as the network sees them (METHOD.md, "Representation"
// and "Time"): per clip, tau = (t - t_0) / T in [0, 1] with T the clip's
// duration, the root's horizontal position made relative to the first frame,
// and padding for clips of unequal length.
//
// Project decision beyond METHOD.md: each clip is also turned about the
// vertical axis (through its first-frame pelvis) so that the first frame faces
// +Z; the heading travels with the batch (and the latents) and is restored on
// decoding. Measured: with headings left random, the first 400 steps of
// training did not learn the root orientation at all (rotation loss flat at
// 7.1, validation MPJPE 790 mm); heading, like the start position, is a
// nuisance the primitives need not spend capacity on.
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
  at::Tensor heading;      // [B] radians: the first frame's heading, taken out of root and translation.

  int64_t size() const { return tau.defined() ? tau.size(0) : 0; }
  int64_t max_frames() const { return tau.defined() ? tau.size(1) : 0; }
  // [B, n] float, 1 for real frames and 0 for padding.
  at::Tensor valid() const;
};

// Turns root orientations (joint 0 of rotations [..., 20, 6]) and
// displacements [..., 3] by `angle` [...] (radians, broadcast) about the
// vertical axis: R_y(angle) applied to both 6D columns of the root and to the
// displacement. Linear in the 6D columns, so no orthonormalization is needed.
std::pair<at::Tensor, at::Tensor> RotateRootAboutVertical(const at::Tensor& rotations, const at::Tensor& translation,
                                                          const at::Tensor& angle);

// The heading (radians) of root orientations [..., 6]: the angle about Y that
// takes +Z to the body's forward direction projected on the ground.
at::Tensor RootHeading(const at::Tensor& root_six_d);

// Builds a batch from validated motions (each >= 2 frames, T > 0); betas are
// cut or zero-padded to `num_betas`. Errors name the motion.
absl::StatusOr<MotionBatch> MakeMotionBatch(const std::vector<const motion::BodyMotion*>& motions,
                                            int64_t num_betas);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_MOTION_BATCH_H_
