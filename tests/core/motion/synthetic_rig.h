// File: synthetic_rig.h
//
// A BodyMotion re-expressed through a rig of another make, as BVH text: the
// same joint positions in every frame, written with other joint frames,
// offsets, units, channel orders and joints, the way rigs nobody here has are
// made (issue 19's round trips). Each rig joint r follows a body joint a(r):
// its world rotation is G_a(f) A_r with A_r a constant frame of the rig's
// convention, so its local rotations are A_parent^T L A_r and its OFFSETs
// A_parent^T times the body's rest bones.
#ifndef MOTIONPRIOR_TESTS_CORE_MOTION_SYNTHETIC_RIG_H_
#define MOTIONPRIOR_TESTS_CORE_MOTION_SYNTHETIC_RIG_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/body/body_model.h"
#include "core/motion/body_motion.h"

namespace motionprior::motion::synthetic {

enum class RigFrames {
  kBody,         // the body model's own: world-aligned frames, the zero pose a T-pose
  kBonesAlongX,  // Maya-style joint orients: X along the bone to the child, the zero pose a straight line
  kArmsDown,     // world-aligned frames, but the arms hang down in the zero pose (3ds Max style)
  kRandom,       // every joint's frame turned at random
};

struct SyntheticRig {
  RigFrames frames = RigFrames::kBody;
  double units_per_metre = 1.0;       // 100: centimetres
  std::string channel_order = "ZXY";  // rotation channels, R = R_0 R_1 R_2
  // An extra root on the floor, 3 m beside the hips, which hang from it by
  // their position channels.
  bool floor_root = false;
  // Position channels on every joint (zero beyond the hips, added to OFFSET).
  bool position_channels_everywhere = false;
  // Body joints the rig lacks (children hang from the parent): the motion
  // must hold them at rest (HoldAtRest).
  std::vector<std::string> missing;
  // An unmapped joint halfway along each forearm (a twist bone).
  bool forearm_twist_joints = false;
  // A first frame in the body's T-pose (every local rotation the identity).
  bool tpose_first_frame = false;
  // Joints named "j00", "j01", ... in file order: nothing to learn from names.
  bool numbered_names = false;
  uint64_t seed = 1;
};

// The BVH text; joints are "rig_" + the body's joint names, plus "rig_root"
// and "rig_<side>_forearm_twist" when asked for (or numbered).
std::string SyntheticRigBvh(const BodyMotion& motion, const body::BodyModel& model, const SyntheticRig& rig);

// Its joint map: every body joint the rig has, by name, with the unit when
// `with_unit`; a T-pose first frame is trimmed and, when `calibrate_on_tpose`,
// named as the map's tpose_frame.
std::string SyntheticRigMapJson(const SyntheticRig& rig, bool with_unit, bool calibrate_on_tpose);

// `motion` with the named joints' local rotations set to the identity.
BodyMotion HoldAtRest(const BodyMotion& motion, const std::vector<std::string>& joints);

}  // namespace motionprior::motion::synthetic

#endif  // MOTIONPRIOR_TESTS_CORE_MOTION_SYNTHETIC_RIG_H_
