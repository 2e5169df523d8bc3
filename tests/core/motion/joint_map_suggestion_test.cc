// motionprior-import --suggest-map's core (joint_map_suggestion.h) on
// synthetic rigs: with telling names, and with numbered joints where only the
// skeleton's structure and its T-pose frame can place them.
#include "core/motion/joint_map_suggestion.h"

#include <gtest/gtest.h>

#include "core/motion/bvh_import.h"
#include "core/motion/joint_map.h"
#include "tests/core/motion/motion_test_util.h"
#include "tests/core/motion/synthetic_rig.h"

namespace motionprior::motion {
namespace {

using synthetic::RigFrames;
using synthetic::SyntheticRig;

// The suggestion for `rig` and the rig's own map.
struct Suggested {
  JointMapSuggestion suggestion;
  JointMap expected;
};

Suggested Suggest(const SyntheticRig& rig) {
  const body::BodyModel model = BoxModel();
  BodyMotion motion = RandomMotion(6, 30.0, 4, 31, 0.5);
  motion.betas.zero_();
  auto skeleton = ParseBvh(synthetic::SyntheticRigBvh(synthetic::HoldAtRest(motion, rig.missing), model, rig), "r.bvh");
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  auto expected = ParseJointMap(synthetic::SyntheticRigMapJson(rig, true, false), "expected.json");
  EXPECT_TRUE(expected.ok()) << expected.status();
  Suggested out;
  if (!skeleton.ok() || !expected.ok()) return out;
  auto suggestion = SuggestJointMap(*skeleton);
  EXPECT_TRUE(suggestion.ok()) << suggestion.status();
  if (suggestion.ok()) out.suggestion = *std::move(suggestion);
  out.expected = *std::move(expected);
  return out;
}

void ExpectSameJoints(const Suggested& s) {
  for (int64_t k = 0; k < body::kSmplNumJoints; ++k) {
    const std::string got = s.suggestion.joints[k] ? s.suggestion.joints[k]->source : "";
    EXPECT_EQ(got, s.expected.joints[k]) << body::SmplJointNames()[k];
  }
}

TEST(JointMapSuggestionTest, ANamedRigIsMappedJointForJointAndSaysSo) {
  SyntheticRig rig;
  rig.tpose_first_frame = true;
  const Suggested s = Suggest(rig);
  ExpectSameJoints(s);
  EXPECT_EQ(s.suggestion.sides_from, "names");
  for (int64_t k = 0; k < body::kSmplNumJoints; ++k) {
    if (s.suggestion.joints[k]) {
      EXPECT_GT(s.suggestion.joints[k]->confidence, 0.9) << body::SmplJointNames()[k];
    }
  }
  EXPECT_TRUE(s.suggestion.unplaced.empty());
  EXPECT_TRUE(s.suggestion.source_to_target.isIdentity());
  ASSERT_TRUE(s.suggestion.units_to_metres) << "a BVH file does not say its unit";
  EXPECT_DOUBLE_EQ(*s.suggestion.units_to_metres, 1.0);
}

// The rig with nothing in its names: a floor root, bones along X,
// centimetres; its first frame the T-pose, so the pose tells left from right.
TEST(JointMapSuggestionTest, ANumberedMayaRigIsPlacedByItsStructureAndPose) {
  SyntheticRig rig;
  rig.frames = RigFrames::kBonesAlongX;
  rig.units_per_metre = 100.0;
  rig.floor_root = true;
  rig.numbered_names = true;
  rig.tpose_first_frame = true;
  rig.missing = {"spine2"};
  const Suggested s = Suggest(rig);
  ExpectSameJoints(s);
  EXPECT_EQ(s.suggestion.sides_from, "pose");
  ASSERT_TRUE(s.suggestion.units_to_metres);
  EXPECT_DOUBLE_EQ(*s.suggestion.units_to_metres, 0.01);
  EXPECT_TRUE(s.suggestion.source_to_target.isIdentity());
  ASSERT_EQ(s.suggestion.unplaced.size(), 1u);
  EXPECT_NE(s.suggestion.unplaced[0].find("spine2"), std::string::npos) << s.suggestion.unplaced[0];
  for (int64_t k = 0; k < body::kSmplNumJoints; ++k) {
    if (s.suggestion.joints[k]) {
      EXPECT_LT(s.suggestion.joints[k]->confidence, 0.9) << "no name says anything";
    }
  }
}

TEST(JointMapSuggestionTest, TheJsonIsAJointMapFile) {
  SyntheticRig rig;
  rig.numbered_names = true;
  rig.tpose_first_frame = true;
  const Suggested s = Suggest(rig);
  auto map = ParseJointMap(s.suggestion.ToJson("numbered"), "suggested.json");
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_EQ(map->rig, "numbered");
  EXPECT_EQ(map->joints, s.expected.joints);
}

TEST(JointMapSuggestionTest, ASkeletonWithoutLimbsIsRefusedNamingWhy) {
  SkeletonMotion chain;
  chain.source = "chain.bvh";
  chain.names = {"a", "b", "c"};
  chain.parents = {-1, 0, 1};
  chain.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(0, 1, 0)};
  chain.num_frames = 1;
  chain.fps = 30.0;
  chain.local_rotations.assign(3, Eigen::Matrix3d::Identity());
  chain.root_positions = {Eigen::Vector3d::Zero()};
  const absl::Status status = SuggestJointMap(chain).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("chain.bvh"), std::string::npos) << status;
}

}  // namespace
}  // namespace motionprior::motion
