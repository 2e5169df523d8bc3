// Round trips through rigs nobody here has (issue 19): a known motion written
// as BVH through a synthetic rig (other joint frames, units, channel orders,
// roots and joints), imported with a joint map alone, compared with the
// original: joint positions within 1 mm, local rotations within 0.5 degrees.
#include "tests/core/motion/synthetic_rig.h"

#include <gtest/gtest.h>

#include "core/motion/bvh_import.h"
#include "core/motion/joint_map.h"
#include "core/motion/retarget.h"
#include "tests/core/motion/motion_test_util.h"

namespace motionprior::motion {
namespace {

using synthetic::RigFrames;
using synthetic::SyntheticRig;

constexpr double kPositionToleranceMm = 1.0;
constexpr double kRotationToleranceDegrees = 0.5;

at::Tensor Joints(const body::BodyModel& model, const BodyMotion& m) {
  auto posed = model.Pose(m.betas.unsqueeze(0), ModelledToSmplRotations(m.rotations).unsqueeze(0),
                          m.translation.unsqueeze(0), {.compute_vertices = false});
  EXPECT_TRUE(posed.ok()) << posed.status();
  return posed->joints[0].narrow(1, 0, body::kSmplNumBodyJoints);
}

struct RoundTrip {
  BodyMotion truth, back;
  RetargetSummary summary;
  double position_error_mm = 0, rotation_error_degrees = 0;
  std::string worst_joint;  // where the rotation error is largest
};

// The largest angle between the two motions' local rotations, and whose.
std::pair<double, std::string> WorstRotation(const BodyMotion& a, const BodyMotion& b) {
  const at::Tensor rel = at::matmul(geometry::SixDToMatrix(a.rotations.to(at::kDouble)).transpose(-1, -2),
                                    geometry::SixDToMatrix(b.rotations.to(at::kDouble)));
  const at::Tensor per_joint = std::get<0>(geometry::MatrixToAxisAngle(rel).norm(2, -1).max(0));  // [20]
  const int64_t worst = per_joint.argmax().item<int64_t>();
  return {per_joint[worst].item<double>() * 180.0 / M_PI,
          std::string(body::SmplJointNames()[body::ModelledJoints()[worst]])};
}

// Writes `truth` through `rig`, imports it with the rig's map and compares.
RoundTrip ThroughRig(const SyntheticRig& rig, bool map_has_unit, bool calibrate_on_tpose, uint64_t seed) {
  const body::BodyModel model = BoxModel();
  RoundTrip trip;
  BodyMotion motion = RandomMotion(12, 30.0, 4, seed, 0.6);
  motion.betas.zero_();
  trip.truth = synthetic::HoldAtRest(motion, rig.missing);
  const std::string bvh = synthetic::SyntheticRigBvh(trip.truth, model, rig);
  auto skeleton = ParseBvh(bvh, "synthetic.bvh");
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  auto map = ParseJointMap(synthetic::SyntheticRigMapJson(rig, map_has_unit, calibrate_on_tpose), "synthetic.json");
  EXPECT_TRUE(map.ok()) << map.status();
  auto target = RetargetTarget::FromBodyModel(model);
  EXPECT_TRUE(target.ok()) << target.status();
  if (!skeleton.ok() || !map.ok() || !target.ok()) return trip;
  RetargetOptions options;
  options.fit_betas = false;  // the box body's own proportions: positions compare exactly
  auto back = Retarget(*skeleton, *map, *target, options, &trip.summary);
  EXPECT_TRUE(back.ok()) << back.status();
  if (!back.ok()) return trip;
  trip.back = *std::move(back);
  EXPECT_EQ(trip.back.num_frames(), trip.truth.num_frames());
  trip.position_error_mm =
      (Joints(model, trip.back) - Joints(model, trip.truth)).norm(2, -1).max().item<double>() * 1000.0;
  std::tie(trip.rotation_error_degrees, trip.worst_joint) = WorstRotation(trip.truth, trip.back);
  return trip;
}

TEST(SyntheticRigTest, TheBodysOwnFramesInCentimetres) {
  SyntheticRig rig;
  rig.units_per_metre = 100.0;
  const RoundTrip trip = ThroughRig(rig, /*map_has_unit=*/true, /*calibrate_on_tpose=*/false, 21);
  EXPECT_LT(trip.position_error_mm, kPositionToleranceMm) << trip.summary.BriefReport();
  EXPECT_LT(trip.rotation_error_degrees, kRotationToleranceDegrees) << trip.worst_joint;
}

// The rig of the issue: root on the floor 3 m beside the hips, every bone
// along its parent's local X (the zero pose a straight line), ZXY channels, six
// channels on every joint, centimetres the map does not state, no spine2.
TEST(SyntheticRigTest, MayaStyleRigWithAFloorRootCalibratedOnItsTPoseFrame) {
  SyntheticRig rig;
  rig.frames = RigFrames::kBonesAlongX;
  rig.units_per_metre = 100.0;
  rig.floor_root = true;
  rig.position_channels_everywhere = true;
  rig.missing = {"spine2"};
  rig.tpose_first_frame = true;
  const RoundTrip trip = ThroughRig(rig, /*map_has_unit=*/false, /*calibrate_on_tpose=*/true, 22);
  EXPECT_DOUBLE_EQ(trip.summary.metres_per_unit, 0.01) << trip.summary.BriefReport();
  EXPECT_NE(trip.summary.unit_source.find("inferred"), std::string::npos) << trip.summary.unit_source;
  EXPECT_NEAR(trip.summary.source_leg_length, trip.summary.target_leg_length, 1e-4) << "legs through the root?";
  EXPECT_TRUE(trip.summary.warnings.empty()) << trip.summary.BriefReport();
  EXPECT_LT(trip.position_error_mm, kPositionToleranceMm) << trip.summary.BriefReport();
  EXPECT_LT(trip.rotation_error_degrees, kRotationToleranceDegrees) << trip.worst_joint;
}

// Without the T-pose frame the zero pose is all the calibration has: every
// bone still points where the source's does (positions hold), while twist
// about the bones follows the rig's arbitrary roll (what tpose_frame fixes).
TEST(SyntheticRigTest, MayaStyleRigFromItsZeroPoseKeepsThePositions) {
  SyntheticRig rig;
  rig.frames = RigFrames::kBonesAlongX;
  rig.units_per_metre = 100.0;
  rig.floor_root = true;
  const RoundTrip trip = ThroughRig(rig, /*map_has_unit=*/true, /*calibrate_on_tpose=*/false, 23);
  EXPECT_LT(trip.position_error_mm, kPositionToleranceMm) << trip.summary.BriefReport();
}

TEST(SyntheticRigTest, ArmsDownZeroPoseInInchesWithForearmTwistJoints) {
  SyntheticRig rig;
  rig.frames = RigFrames::kArmsDown;
  rig.units_per_metre = 1.0 / 0.0254;
  rig.channel_order = "XYZ";
  rig.forearm_twist_joints = true;
  const RoundTrip trip = ThroughRig(rig, /*map_has_unit=*/true, /*calibrate_on_tpose=*/false, 24);
  EXPECT_LT(trip.position_error_mm, kPositionToleranceMm) << trip.summary.BriefReport();
  EXPECT_LT(trip.rotation_error_degrees, kRotationToleranceDegrees) << trip.worst_joint;
}

TEST(SyntheticRigTest, RandomJointFramesInMillimetresCalibratedOnTheTPoseFrame) {
  SyntheticRig rig;
  rig.frames = RigFrames::kRandom;
  rig.units_per_metre = 1000.0;
  rig.channel_order = "YXZ";
  rig.tpose_first_frame = true;
  rig.seed = 7;
  const RoundTrip trip = ThroughRig(rig, /*map_has_unit=*/false, /*calibrate_on_tpose=*/true, 25);
  EXPECT_DOUBLE_EQ(trip.summary.metres_per_unit, 0.001) << trip.summary.BriefReport();
  EXPECT_LT(trip.position_error_mm, kPositionToleranceMm) << trip.summary.BriefReport();
  EXPECT_LT(trip.rotation_error_degrees, kRotationToleranceDegrees) << trip.worst_joint;
}

TEST(SyntheticRigTest, ATPoseFramePastTheFileIsRefusedNamingTheKey) {
  SyntheticRig rig;
  const body::BodyModel model = BoxModel();
  BodyMotion motion = RandomMotion(4, 30.0, 4, 26, 0.3);
  motion.betas.zero_();
  auto skeleton = ParseBvh(synthetic::SyntheticRigBvh(motion, model, rig), "short.bvh");
  ASSERT_TRUE(skeleton.ok()) << skeleton.status();
  std::string json = synthetic::SyntheticRigMapJson(rig, true, false);
  json.insert(1, "\"tpose_frame\": 9, ");
  auto map = ParseJointMap(json, "late.json");
  ASSERT_TRUE(map.ok()) << map.status();
  auto target = RetargetTarget::FromBodyModel(model);
  ASSERT_TRUE(target.ok());
  const absl::Status status = Retarget(*skeleton, *map, *target, RetargetOptions{}).status();
  EXPECT_NE(status.message().find("\"tpose_frame\" 9 is past the file's 4 frames"), std::string::npos) << status;
  EXPECT_FALSE(ParseJointMap(R"({"rig": "x", "tpose_frame": -1, "joints": {"pelvis": "P"}})", "neg.json").ok());
}

}  // namespace
}  // namespace motionprior::motion
