// File: body_motion.h
//
// BodyMotion: a motion on an SMPL-family body, in the representation the prior
// learns (METHOD.md, "Representation"):
//   betas        [S]        body shape (the model's first S components)
//   rotations    [T, 20, 6] local rotations of the 20 modelled joints
//                           (ModelledJoints() in smpl_skeleton.h), 6D: the first
//                           two columns of each rotation matrix
//   translation  [T, 3]     root displacement gamma in metres (world frame, Y up)
//   timestamps   [T]        seconds, strictly increasing
// All float32 on the CPU. `fps` is the nominal frame rate (0 when the samples
// are irregular).
#ifndef MOTIONPRIOR_CORE_MOTION_BODY_MOTION_H_
#define MOTIONPRIOR_CORE_MOTION_BODY_MOTION_H_

#include <ATen/core/Tensor.h>

#include <string>

#include "absl/status/status.h"

namespace motionprior::motion {

struct BodyMotion {
  at::Tensor betas;
  at::Tensor rotations;
  at::Tensor translation;
  at::Tensor timestamps;
  double fps = 0.0;
  std::string name;  // Where it came from, e.g. "cmu_daz/60_01".

  int64_t num_frames() const { return timestamps.defined() ? timestamps.size(0) : 0; }
  double duration() const;  // Last minus first timestamp, seconds.
};

// Checks shapes, dtypes, finiteness and strictly increasing timestamps; the
// error names the field and the first offending frame.
absl::Status ValidateBodyMotion(const BodyMotion& motion);

// At most `max_frames` frames of `motion`, evenly spaced by index, the first
// and last kept (so its time span, and the normalized time tau, are the
// same); `motion` itself when it has no more. What the network sees of a long
// motion: its cost is then bounded whatever the input's length.
BodyMotion EvenlySpacedFrames(const BodyMotion& motion, int64_t max_frames);

// [..., 20, 6] modelled-joint 6D rotations -> [..., 24, 3, 3] local rotations
// of the full SMPL tree (feet and hands at rest), ready for BodyModel::Forward.
at::Tensor ModelledToSmplRotations(const at::Tensor& rotations_6d);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_BODY_MOTION_H_
