// File: resample.h
//
// Resampling a BodyMotion in time: rotations by SLERP (per joint, shorter
// arc, from the 6D values through unit quaternions), root displacement by
// linear interpolation. Samples that coincide with an input timestamp return
// that frame's pose (to float precision); times outside the clip clamp to the
// first or last frame.
#ifndef MOTIONPRIOR_CORE_MOTION_RESAMPLE_H_
#define MOTIONPRIOR_CORE_MOTION_RESAMPLE_H_

#include <ATen/core/Tensor.h>

#include "absl/status/statusor.h"
#include "core/motion/body_motion.h"

namespace motionprior::motion {

// The motion at `timestamps` ([T'] seconds, increasing).
absl::StatusOr<BodyMotion> ResampleAt(const BodyMotion& motion, const at::Tensor& timestamps);
// The motion at a regular rate: t0, t0 + 1/fps, ... up to the last timestamp.
absl::StatusOr<BodyMotion> ResampleToFps(const BodyMotion& motion, double fps);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_RESAMPLE_H_
