// File: joint_map.h
//
// JointMap: how one source rig maps onto the SMPL 24-joint tree, read from a
// small JSON file (core/motion/joint_maps/<rig>.json), so a user supports a
// new rig by writing one file, without touching code:
//
//   {
//     "rig": "cmu_mb",                 // the manifest's rig name
//     "aliases": ["other_rig_name"],   // optional: more rig names it serves
//     "units_to_metres": 0.056444,     // optional: file units -> metres
//                                      // (default: what the file says, else
//                                      // inferred from the legs' length)
//     "trim_start_frames": 0,          // optional: frames to drop at the start
//     "tpose_frame": 0,                // optional: a frame (before trimming) in
//                                      // the T-pose, to calibrate from instead
//                                      // of the zero pose (retarget.h)
//     "source_to_target_axes": [[1,0,0],[0,1,0],[0,0,1]],  // optional rows:
//                                      // p_target = A p_source (target: Y up,
//                                      // +Z forward, +X the body's left)
//     "flip_axis": [0,0,1],            // optional: axis of the 180-degree turn
//                                      // when a source bone points opposite to
//                                      // the T-pose (bone-local rigs)
//     "joint_translation_channels": "add",  // optional: "add" position
//                                      // channels of non-root joints to their
//                                      // OFFSETs, or "ignore" them (rigs that
//                                      // repeat the OFFSETs there)
//     "joints": {"pelvis": "Hips", "left_hip": "LeftUpLeg", ...}
//   }
//
// Keys of "joints" are SMPL joint names (smpl_skeleton.h); values are joint
// names of the source file (BVH End Sites are "<parent>_end"). SMPL joints
// left out stay at rest relative to their parent. "pelvis" is required.
#ifndef MOTIONPRIOR_CORE_MOTION_JOINT_MAP_H_
#define MOTIONPRIOR_CORE_MOTION_JOINT_MAP_H_

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/body/smpl_skeleton.h"

namespace motionprior::motion {

struct JointMap {
  std::string rig;
  std::vector<std::string> aliases;
  std::string source;  // The JSON file, for messages.
  std::optional<double> units_to_metres;
  int64_t trim_start_frames = 0;
  // A frame of the file (counted before trimming) in which the performer
  // stands in the body model's T-pose: the calibration takes every mapped
  // joint's whole frame from it, twist included, instead of rebuilding it
  // from the zero pose. For rigs whose zero pose is no T-pose (bones along
  // their local X, arms down) and whose joint frames follow no convention.
  std::optional<int64_t> tpose_frame;
  Eigen::Matrix3d source_to_target = Eigen::Matrix3d::Identity();
  Eigen::Vector3d flip_axis = Eigen::Vector3d::UnitZ();
  // Drop the position channels of non-root joints (keep the OFFSETs).
  bool ignore_joint_translations = false;
  // Per SMPL joint (24), the source joint name, or empty when unmapped.
  std::array<std::string, body::kSmplNumJoints> joints;
};

absl::StatusOr<JointMap> ParseJointMap(absl::string_view json_text, absl::string_view source);
absl::StatusOr<JointMap> ReadJointMap(const std::string& path);

// The joint maps shipped with the project (the source tree's
// core/motion/joint_maps, fixed at build time).
std::string DefaultJointMapDir();

// All *.json maps of a folder, found by rig name or alias.
class JointMapLibrary {
 public:
  static absl::StatusOr<JointMapLibrary> Load(const std::string& dir);
  // NotFound names the rig and the folder.
  absl::StatusOr<const JointMap*> Find(absl::string_view rig) const;
  const std::map<std::string, JointMap>& maps() const { return maps_; }

 private:
  std::string dir_;
  std::map<std::string, JointMap> maps_;      // By rig.
  std::map<std::string, std::string> alias_;  // Alias -> rig.
};

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_JOINT_MAP_H_
