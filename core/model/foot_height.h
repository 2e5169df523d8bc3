// File: foot_height.h
//
// How high a motion's feet are: per frame, the height (y) of the lowest of
// the SMPL foot joints (ankles and toes), and its median over the frames.
// Sample uses it to stand drawn motions on the floor the training motions
// stood on (SequencePriorMetadata::foot_height): the sequence prior's draws
// decode with the body some centimetres too high or too low as a whole, and a
// vertical shift of the entire motion, which changes nothing else, puts their
// feet where real feet are (docs/sampling.md, "Grounding").
#ifndef MOTIONPRIOR_CORE_MODEL_FOOT_HEIGHT_H_
#define MOTIONPRIOR_CORE_MODEL_FOOT_HEIGHT_H_

#include <ATen/core/Tensor.h>

#include <vector>

#include "absl/status/statusor.h"
#include "core/motion/body_motion.h"
#include "core/model/joint_rig.h"

namespace motionprior::model {

// Joint positions [T, >= 22, 3] (SMPL order) -> [T]: the lowest foot joint's
// height per frame, metres.
at::Tensor LowestFootJointHeights(const at::Tensor& joints);

// The median over frames of LowestFootJointHeights; INVALID_ARGUMENT for a
// tensor that is not [T >= 1, >= 22, 3] or not finite.
absl::StatusOr<double> MedianFootHeight(const at::Tensor& joints);

// The median over `motions` of each motion's MedianFootHeight, posed by
// `rig`: where a corpus's feet typically are. INVALID_ARGUMENT for no motions.
absl::StatusOr<double> TypicalFootHeight(const JointRig& rig, const std::vector<motion::BodyMotion>& motions);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_FOOT_HEIGHT_H_
