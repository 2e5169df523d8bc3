// File: body_motion_io.h
//
// One BodyMotion as an .npz file (NumPy-readable): betas [S], rotations
// [T, 20, 6], translation [T, 3], timestamps [T] (float32), fps [1] float64,
// name (string).
#ifndef MOTIONPRIOR_CORE_MOTION_BODY_MOTION_IO_H_
#define MOTIONPRIOR_CORE_MOTION_BODY_MOTION_IO_H_

#include <string>

#include "absl/status/statusor.h"
#include "core/motion/body_motion.h"

namespace motionprior::motion {

absl::Status WriteBodyMotionNpz(const std::string& path, const BodyMotion& motion);
absl::StatusOr<BodyMotion> ReadBodyMotionNpz(const std::string& path);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_BODY_MOTION_IO_H_
