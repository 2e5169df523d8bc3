// File: bvh_export.h
//
// Writes a BodyMotion as BVH in the body model's own skeleton (the SMPL
// 24-joint tree at the motion's beta), readable by Blender and by ReadBvh:
// - joints named as SmplJointNames(); OFFSETs are the rest-joint offsets of
//   the model (the root's OFFSET is the rest pelvis position J_pelvis(beta));
// - the root has "Xposition Yposition Zposition" = gamma (so root OFFSET +
//   channels = the pelvis's world position), every joint "Zrotation
//   Xrotation Yrotation" in degrees (R = Rz * Rx * Ry);
// - leaf joints (head, feet, hands) get an End Site continuing their bone.
// Units are metres times `unit_scale` (100 writes centimetres).
//
// SmplBvhToBodyMotion reads such a file back (after ReadBvh) without any
// retargeting: rotations are taken joint by joint, gamma = root position -
// root OFFSET. Export followed by import reproduces the motion to 1e-4.
#ifndef MOTIONPRIOR_CORE_MOTION_BVH_EXPORT_H_
#define MOTIONPRIOR_CORE_MOTION_BVH_EXPORT_H_

#include <ATen/core/Tensor.h>

#include <string>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/motion/body_motion.h"
#include "core/motion/skeleton_motion.h"

namespace motionprior::motion {

struct BvhExportOptions {
  // Length unit multiplier: 1 writes metres, 100 centimetres.
  double unit_scale = 1.0;
  // Frame rate written when the motion has none (fps == 0): else the mean
  // timestamp step is used.
  double fallback_fps = 30.0;
  absl::Status Validate() const;
};

absl::StatusOr<std::string> BodyMotionToBvh(const BodyMotion& motion, const body::BodyModel& model,
                                            const BvhExportOptions& options = {});
absl::Status WriteBodyMotionBvh(const std::string& path, const BodyMotion& motion, const body::BodyModel& model,
                                const BvhExportOptions& options = {});

// A SkeletonMotion whose joints carry SMPL names (a file written above) as a
// BodyMotion with `betas`; `unit_scale` as used when writing.
absl::StatusOr<BodyMotion> SmplBvhToBodyMotion(const SkeletonMotion& skeleton, const at::Tensor& betas,
                                               double unit_scale = 1.0);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_BVH_EXPORT_H_
