// File: client_motion.h
//
// Core motions and tensors as the client library's plain types, for the
// programs and tests that hold a BodyMotion and call the service (the client
// library itself stays torch-free, so the bridge lives here).
#ifndef MOTIONPRIOR_TOOLS_SUPPORT_CLIENT_MOTION_H_
#define MOTIONPRIOR_TOOLS_SUPPORT_CLIENT_MOTION_H_

#include <ATen/core/Tensor.h>

#include "client/motionprior_client.h"
#include "core/motion/body_motion.h"

namespace motionprior::tools {

// Any dtype, copied as float32 with its shape.
client::FloatArray ToClientArray(const at::Tensor& tensor);
// float32, of the array's shape.
at::Tensor ToTensor(const client::FloatArray& array);
// Rotations, translation, timestamps (float64, as recorded), betas, fps, name.
client::PoseSequence ToPoseSequence(const motion::BodyMotion& motion);

}  // namespace motionprior::tools

#endif  // MOTIONPRIOR_TOOLS_SUPPORT_CLIENT_MOTION_H_
