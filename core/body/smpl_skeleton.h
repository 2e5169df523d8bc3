// File: smpl_skeleton.h
//
// The SMPL 24-joint tree that every motionprior body model, importer and
// network shares, and the subsets the method uses (METHOD.md):
// - 24 SMPL joints; SMPL-H has the same first 22 ("body joints") plus 30 hand
//   joints.
// - 20 modelled joints: the 22 body joints minus the two foot joints. A motion
//   frame is these 20 local rotations (6D) plus the root displacement.
// Joint 0 (pelvis) is the root; its local rotation is the global orientation.
#ifndef MOTIONPRIOR_CORE_BODY_SMPL_SKELETON_H_
#define MOTIONPRIOR_CORE_BODY_SMPL_SKELETON_H_

#include "absl/strings/string_view.h"
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace motionprior::body {

inline constexpr int64_t kSmplNumJoints = 24;
inline constexpr int64_t kSmplNumBodyJoints = 22;
inline constexpr int64_t kSmplHNumJoints = 52;
inline constexpr int64_t kNumModelledJoints = 20;

enum SmplJoint : int64_t {
  kPelvis = 0, kLeftHip, kRightHip, kSpine1, kLeftKnee, kRightKnee, kSpine2, kLeftAnkle, kRightAnkle, kSpine3,
  kLeftFoot, kRightFoot, kNeck, kLeftCollar, kRightCollar, kHead, kLeftShoulder, kRightShoulder, kLeftElbow,
  kRightElbow, kLeftWrist, kRightWrist, kLeftHand, kRightHand,
};

// "pelvis", "left_hip", ... in joint order.
const std::array<absl::string_view, kSmplNumJoints>& SmplJointNames();
// Parent of each joint (-1 for the pelvis).
const std::vector<int64_t>& SmplParents();
// The index of a joint named as in SmplJointNames, or nullopt.
std::optional<int64_t> SmplJointIndex(absl::string_view name);
// For each joint, its left/right counterpart (itself on the midline).
const std::array<int64_t, kSmplNumJoints>& SmplMirrorJoints();
// The 20 modelled joints, in tree order: 0..9 and 12..21.
const std::array<int64_t, kNumModelledJoints>& ModelledJoints();

}  // namespace motionprior::body

#endif  // MOTIONPRIOR_CORE_BODY_SMPL_SKELETON_H_
