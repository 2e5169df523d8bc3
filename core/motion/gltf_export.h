// File: gltf_export.h
//
// A BodyMotion as a binary glTF 2.0 file (.glb) that Blender, three.js and
// web viewers open: the body model's mesh at the motion's beta, skinned to its
// joint tree, with one animation.
// - Nodes: one per model joint (named as SmplJointNames()), translated by its
//   rest offset from its parent (the root by J_pelvis(beta)), parents first;
//   then the mesh node. The skin's inverse bind matrices undo the rest joint
//   positions (identity rotations), so glTF's skinning is the model's linear
//   blend skinning. Each vertex keeps its four largest skinning weights,
//   renormalized (the open body and SMPL have at most four that matter).
//   Pose-corrective blend shapes, where a model has them, are left out.
// - Animation: every joint's local rotation (quaternions, kept on one
//   hemisphere from frame to frame so that LINEAR interpolation takes the
//   short way) and the root's translation J_pelvis + gamma, at the motion's
//   timestamps shifted to start at 0 (glTF times are non-negative).
// - Y up, metres, +Z forward: the body model's axes are glTF's.
#ifndef MOTIONPRIOR_CORE_MOTION_GLTF_EXPORT_H_
#define MOTIONPRIOR_CORE_MOTION_GLTF_EXPORT_H_

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/motion/body_motion.h"

namespace motionprior::motion {

// The .glb bytes. INVALID_ARGUMENT for a motion that fails
// ValidateBodyMotion or a model without faces.
absl::StatusOr<std::string> BodyMotionToGlb(const BodyMotion& motion, const body::BodyModel& model);
absl::Status WriteBodyMotionGlb(const std::string& path, const BodyMotion& motion, const body::BodyModel& model);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_GLTF_EXPORT_H_
