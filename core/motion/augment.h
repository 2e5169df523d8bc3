// File: augment.h
//
// Data augmentation for training on BodyMotion clips:
// - MirrorLeftRight: reflect the motion through the body's sagittal plane
//   (x -> -x; SMPL bodies have their left at +X): every local rotation R
//   becomes M R M with M = diag(-1, 1, 1), left and right joints swap, and the
//   pelvis path is reflected. Mirroring twice gives the motion back exactly.
// - RotateAboutVertical: turn the whole motion by an angle about the world Y
//   axis through the origin (the root orientation and the pelvis path turn).
// - ScaleSpeed: play the motion `factor` times faster (timestamps / factor).
// - OffsetJointRotations: one fixed rotation per joint, composed on the
//   joint's side of every frame's local rotation (R -> R O): the same movement
//   performed with another habitual posture (elbows carried higher, a more
//   upright spine). Subjects differ most in such static offsets, and a few
//   dozen subjects cover few of them.
// Functions that move the pelvis need its rest position J_pelvis(beta)
// because gamma is the pelvis's displacement from that point (LBS adds it).
#ifndef MOTIONPRIOR_CORE_MOTION_AUGMENT_H_
#define MOTIONPRIOR_CORE_MOTION_AUGMENT_H_

#include <ATen/core/Tensor.h>

#include "absl/status/statusor.h"
#include "core/motion/body_motion.h"

namespace motionprior::motion {

// `pelvis_rest` [3]: the model's rest pelvis position at the motion's betas.
absl::StatusOr<BodyMotion> MirrorLeftRight(const BodyMotion& motion, const at::Tensor& pelvis_rest);
absl::StatusOr<BodyMotion> RotateAboutVertical(const BodyMotion& motion, double angle_radians,
                                               const at::Tensor& pelvis_rest);
absl::StatusOr<BodyMotion> ScaleSpeed(const BodyMotion& motion, double factor);
// `offsets` [20, 3, 3]: one rotation matrix per modelled joint; the root's
// (index 0) must be the identity or the pelvis path would no longer match.
absl::StatusOr<BodyMotion> OffsetJointRotations(const BodyMotion& motion, const at::Tensor& offsets);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_AUGMENT_H_
