#include "core/body/smpl_skeleton.h"

namespace motionprior::body {

const std::array<absl::string_view, kSmplNumJoints>& SmplJointNames() {
  static const std::array<absl::string_view, kSmplNumJoints> kNames = {
      "pelvis",     "left_hip",      "right_hip",      "spine1",      "left_knee",    "right_knee",
      "spine2",     "left_ankle",    "right_ankle",    "spine3",      "left_foot",    "right_foot",
      "neck",       "left_collar",   "right_collar",   "head",        "left_shoulder", "right_shoulder",
      "left_elbow", "right_elbow",   "left_wrist",     "right_wrist", "left_hand",    "right_hand"};
  return kNames;
}

const std::vector<int64_t>& SmplParents() {
  static const std::vector<int64_t> kParents = {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8,
                                                9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21};
  return kParents;
}

std::optional<int64_t> SmplJointIndex(absl::string_view name) {
  const auto& names = SmplJointNames();
  for (int64_t j = 0; j < kSmplNumJoints; ++j) {
    if (names[j] == name) return j;
  }
  return std::nullopt;
}

const std::array<int64_t, kSmplNumJoints>& SmplMirrorJoints() {
  static const std::array<int64_t, kSmplNumJoints> kMirror = {0,  2,  1,  3,  5,  4,  6,  8,  7,  9,  11, 10,
                                                             12, 14, 13, 15, 17, 16, 19, 18, 21, 20, 23, 22};
  return kMirror;
}

const std::array<int64_t, kNumModelledJoints>& ModelledJoints() {
  static const std::array<int64_t, kNumModelledJoints> kJoints = {0,  1,  2,  3,  4,  5,  6,  7,  8,  9,
                                                                 12, 13, 14, 15, 16, 17, 18, 19, 20, 21};
  return kJoints;
}

}  // namespace motionprior::body
