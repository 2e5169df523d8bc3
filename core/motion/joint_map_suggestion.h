// File: joint_map_suggestion.h
//
// A joint map proposed from a rig's hierarchy, for rigs nobody has mapped
// (motionprior-import --suggest-map FILE). The method reads the skeleton the
// way a person would, structure first and names second:
// 1. Each joint's reach: the longest path of bones below it (file units).
// 2. The pelvis: the highest joint with two long branches below it (legs
//    and spine; extra roots above it, e.g. a floor root, have one).
// 3. The spine: the pelvis's long branch with the most joints (two arms and
//    a head against a leg), followed to the chest,
//    the first joint with two long branches of its own (the arms); the
//    joints in between are spine1 (the first), spine2 (the middle) and
//    spine3 (the chest). The legs are the pelvis's other long branches.
// 4. Each limb: its main path (at every joint the child of longest reach).
//    The ankle or wrist is the first joint past which every bone is short
//    (under half the limb's longest): feet and hands. The knee or elbow and
//    the hip or shoulder are the path's joints before it, skipping
//    zero-length bones; an arm's first joint before the shoulder is the
//    collar; the first joint past the ankle or wrist at a distance is the
//    toe or hand. The neck is the chest's remaining branch, its first joint
//    at a distance; the head the joint named head or face on it, else its
//    last joint before the end.
// 5. Left and right: from the names of the two legs (and arms): what differs
//    between them ("Left"/"Right", "l"/"r", ".L"/".R"); else from the frame-0
//    pose: left = up x forward, up from the pelvis to the chest, forward from
//    the ankles to the toes. The same directions give source_to_target_axes
//    when the rig is not Y up, +Z forward.
// 6. Confidence per joint: 0.95 when its name says the same (thigh, calf,
//    forearm, ...), 0.75 when only its place in the skeleton does.
// The file's unit is inferred from the legs (InferMetresPerUnit) when the
// file does not state it; position channels on every joint that only repeat
// the OFFSETs are recognized (and ignored, as the map will say).
#ifndef MOTIONPRIOR_CORE_MOTION_JOINT_MAP_SUGGESTION_H_
#define MOTIONPRIOR_CORE_MOTION_JOINT_MAP_SUGGESTION_H_

#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/smpl_skeleton.h"
#include "core/motion/skeleton_motion.h"

namespace motionprior::motion {

struct SuggestedJoint {
  std::string source;       // the file's joint name
  double confidence = 0.0;  // 0.95: place and name agree; 0.75: place alone
};

struct JointMapSuggestion {
  std::array<std::optional<SuggestedJoint>, body::kSmplNumJoints> joints;
  // The SMPL joints it could not place, each with why ("spine2: no joint
  // between spine1 and the chest").
  std::vector<std::string> unplaced;
  // Set when the file does not state its unit and the legs imply one.
  std::optional<double> units_to_metres;
  // Rows: the source axes of the body's left, up and forward.
  Eigen::Matrix3d source_to_target = Eigen::Matrix3d::Identity();
  // How left and right were told apart ("names" or "pose").
  std::string sides_from;
  // The non-root position channels only repeat the OFFSETs (ReActIdle): the
  // map should say "joint_translation_channels": "ignore".
  bool ignore_joint_translations = false;

  // A joint map file (joint_map.h) for `rig`, with the confidences and the
  // unplaced joints under "notes".
  std::string ToJson(const std::string& rig) const;
};

// INVALID_ARGUMENT when the skeleton has no recognizable pelvis, legs, spine
// or arms (it names which).
absl::StatusOr<JointMapSuggestion> SuggestJointMap(const SkeletonMotion& motion);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_JOINT_MAP_SUGGESTION_H_
