#include "core/motion/retarget.h"

#include <gtest/gtest.h>

#include "core/motion/bvh_export.h"
#include "core/motion/bvh_import.h"
#include "core/motion/joint_map.h"
#include "tests/core/motion/motion_test_util.h"

namespace motionprior::motion {
namespace {

// A joint map naming every SMPL joint by itself (a BVH in the body skeleton).
std::string IdentityMapJson(const std::string& drop = "") {
  std::string joints;
  for (const auto name : body::SmplJointNames()) {
    if (std::string(name) == drop) continue;
    if (!joints.empty()) joints += ", ";
    joints += "\"" + std::string(name) + "\": \"" + std::string(name) + "\"";
  }
  return "{\"rig\": \"smpl_bvh\", \"units_to_metres\": 1.0, \"joints\": {" + joints + "}}";
}

SkeletonMotion ExportedSkeleton(const body::BodyModel& model, const BodyMotion& motion) {
  auto text = BodyMotionToBvh(motion, model);
  EXPECT_TRUE(text.ok()) << text.status();
  auto skeleton = ParseBvh(*text, "smpl.bvh");
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  return *std::move(skeleton);
}

// The box body, its retargeting target, and a random motion of it (zero
// betas) exported as BVH in the body's own skeleton.
struct BoxTake {
  body::BodyModel model = BoxModel();
  RetargetTarget target;
  BodyMotion motion;
  SkeletonMotion skeleton;
};

BoxTake MakeBoxTake(int64_t frames, uint64_t seed, double max_angle) {
  BoxTake take;
  auto target = RetargetTarget::FromBodyModel(take.model);
  EXPECT_TRUE(target.ok()) << target.status();
  if (target.ok()) take.target = *std::move(target);
  take.motion = RandomMotion(frames, 30.0, 4, seed, max_angle);
  take.motion.betas.zero_();
  take.skeleton = ExportedSkeleton(take.model, take.motion);
  return take;
}

TEST(RetargetTest, SameSkeletonGivesTheMotionBack) {
  const BoxTake take = MakeBoxTake(30, 3, 0.8);
  const BodyMotion& motion = take.motion;
  auto map = ParseJointMap(IdentityMapJson(), "identity.json");
  ASSERT_TRUE(map.ok()) << map.status();
  RetargetOptions options;
  options.fit_betas = false;
  RetargetSummary summary;
  auto back = Retarget(take.skeleton, *map, take.target, options, &summary);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_LT(summary.MaxDegrees(), 0.01);
  EXPECT_NEAR(summary.translation_scale, 1.0, 1e-6);
  // Twist included: every local rotation comes back.
  EXPECT_LT(MaxRotationDifferenceDegrees(motion, *back), 0.05);
  EXPECT_LT((motion.translation - back->translation).abs().max().item<double>(), 1e-4);
}

TEST(RetargetTest, FitsBetasToBoneLengths) {
  const body::BodyModel model = BoxModel();
  auto target = RetargetTarget::FromBodyModel(model);
  ASSERT_TRUE(target.ok()) << target.status();
  BodyMotion motion = RandomMotion(10, 30.0, 4, 5, 0.5);
  motion.betas = at::tensor({0.8f, -0.5f, 0.3f, 0.2f});
  const SkeletonMotion skeleton = ExportedSkeleton(model, motion);
  auto map = ParseJointMap(IdentityMapJson(), "identity.json");
  ASSERT_TRUE(map.ok());
  RetargetOptions options;
  options.beta_regularization = 1e-8;
  RetargetSummary summary;
  auto back = Retarget(skeleton, *map, *target, options, &summary);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_LT(summary.bone_length_rms, 2e-3) << summary.BriefReport();
}

TEST(RetargetTest, MissingSourceJointIsNamed) {
  const body::BodyModel model = BoxModel();
  auto target = RetargetTarget::FromBodyModel(model);
  ASSERT_TRUE(target.ok());
  const SkeletonMotion skeleton = ExportedSkeleton(model, RandomMotion(5, 30.0, 4, 1));
  std::string json = IdentityMapJson();
  const std::string entry = "\"left_knee\": \"left_knee\"";
  json.replace(json.find(entry), entry.size(), "\"left_knee\": \"LeftKnee\"");
  auto map = ParseJointMap(json, "maps/bad.json");
  ASSERT_TRUE(map.ok()) << map.status();
  auto result = Retarget(skeleton, *map, *target, RetargetOptions{});
  ASSERT_FALSE(result.ok());
  EXPECT_NE(std::string(result.status().message()).find("maps/bad.json: joint 'LeftKnee' (mapped to SMPL 'left_knee')"
                                                        " is not in smpl.bvh"),
            std::string::npos)
      << result.status();
  // The file's joint names closest to the misspelling come with the error.
  EXPECT_NE(std::string(result.status().message()).find("nearest names there: left_knee"), std::string::npos)
      << result.status();
}

TEST(RetargetTest, UnmappedJointsStayAtRest) {
  const body::BodyModel model = BoxModel();
  auto target = RetargetTarget::FromBodyModel(model);
  ASSERT_TRUE(target.ok());
  const SkeletonMotion skeleton = ExportedSkeleton(model, RandomMotion(8, 30.0, 4, 2));
  auto map = ParseJointMap(IdentityMapJson("spine2"), "no_spine2.json");
  ASSERT_TRUE(map.ok());
  RetargetSummary summary;
  auto result = Retarget(skeleton, *map, *target, RetargetOptions{}, &summary);
  ASSERT_TRUE(result.ok()) << result.status();
  // spine2 (modelled index 6) is the identity; spine1 aligns spine1->spine3.
  const at::Tensor spine2 = geometry::SixDToMatrix(result->rotations.select(1, 6).to(at::kDouble));
  EXPECT_LT((spine2 - at::eye(3, at::kDouble)).abs().max().item<double>(), 1e-6);
  bool found = false;
  for (const BoneError& b : summary.bones) found |= b.name == "spine1->spine3";
  EXPECT_TRUE(found);
  EXPECT_LT(summary.MaxDegrees(), 0.01);
}

TEST(RetargetTest, PositionChannelsThatRepeatTheOffsetsCanBeIgnored) {
  // ReActIdle's BVH gives every joint position channels equal to its OFFSET:
  // added to the offsets they double every bone; its joint map ignores them.
  const body::BodyModel model = BoxModel();
  auto target = RetargetTarget::FromBodyModel(model);
  ASSERT_TRUE(target.ok()) << target.status();
  BodyMotion motion = RandomMotion(20, 30.0, 4, 7, 0.6);
  motion.betas.zero_();
  SkeletonMotion skeleton = ExportedSkeleton(model, motion);
  skeleton.joint_translations.clear();
  for (int64_t f = 0; f < skeleton.num_frames; ++f) {
    for (int64_t j = 0; j < skeleton.num_joints(); ++j) {
      skeleton.joint_translations.push_back(j == 0 ? Eigen::Vector3d::Zero() : skeleton.offsets[j]);
    }
  }
  RetargetOptions options;
  options.fit_betas = false;
  std::string json = IdentityMapJson();
  auto added = ParseJointMap(json, "add.json");
  json.insert(1, "\"joint_translation_channels\": \"ignore\", ");
  auto ignored = ParseJointMap(json, "ignore.json");
  ASSERT_TRUE(added.ok() && ignored.ok()) << ignored.status();
  EXPECT_TRUE(ignored->ignore_joint_translations);
  RetargetSummary doubled, plain;
  ASSERT_TRUE(Retarget(skeleton, *added, *target, options, &doubled).ok());
  auto back = Retarget(skeleton, *ignored, *target, options, &plain);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_NEAR(doubled.source_leg_length, 2 * plain.source_leg_length, 1e-3 * plain.source_leg_length);
  EXPECT_NEAR(plain.translation_scale, 1.0, 1e-6);
  EXPECT_LT(MaxRotationDifferenceDegrees(motion, *back), 0.05);

  auto bad = ParseJointMap(R"({"rig": "x", "joint_translation_channels": "keep", "joints": {"pelvis": "P"}})", "e.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().message()).find("e.json: \"joint_translation_channels\""), std::string::npos)
      << bad.status();
}

TEST(RetargetTest, InfersTheUnitFromTheLegsWhenNeitherTheMapNorTheFileSaysIt) {
  EXPECT_EQ(*InferMetresPerUnit(0.8, "a.bvh"), 1.0);
  EXPECT_EQ(*InferMetresPerUnit(80.0, "a.bvh"), 0.01);
  EXPECT_EQ(*InferMetresPerUnit(850.0, "a.bvh"), 0.001);
  EXPECT_EQ(*InferMetresPerUnit(31.5, "a.bvh"), 0.0254);
  EXPECT_EQ(*InferMetresPerUnit(2.6, "a.bvh"), 0.3048);
  // 45 units: a short leg in centimetres or a long one in inches.
  const absl::Status ambiguous = InferMetresPerUnit(45.0, "a.bvh").status();
  EXPECT_NE(ambiguous.message().find("centimetres or"), std::string::npos) << ambiguous;
  EXPECT_NE(ambiguous.message().find("units_to_metres"), std::string::npos) << ambiguous;
  EXPECT_FALSE(InferMetresPerUnit(14.0, "a.bvh").ok()) << "no unit makes 14 units a leg";
  EXPECT_FALSE(InferMetresPerUnit(0.0, "a.bvh").ok());

  // The exported BVH is in metres and says nothing of it; a map without the unit.
  const BoxTake take = MakeBoxTake(10, 8, 0.5);
  const RetargetTarget& target = take.target;
  const BodyMotion& motion = take.motion;
  const SkeletonMotion& skeleton = take.skeleton;
  std::string json = IdentityMapJson();
  json.replace(json.find("\"units_to_metres\": 1.0, "), std::string("\"units_to_metres\": 1.0, ").size(), "");
  auto map = ParseJointMap(json, "no_unit.json");
  ASSERT_TRUE(map.ok()) << map.status();
  RetargetOptions options;
  options.fit_betas = false;
  RetargetSummary summary;
  auto back = Retarget(skeleton, *map, target, options, &summary);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(summary.metres_per_unit, 1.0);
  EXPECT_NE(summary.unit_source.find("inferred from the legs"), std::string::npos) << summary.BriefReport();
  EXPECT_TRUE(summary.warnings.empty()) << summary.BriefReport();
  EXPECT_LT((motion.translation - back->translation).abs().max().item<double>(), 1e-3);
}

TEST(RetargetTest, WarnsWhenTheMapsUnitGivesImplausibleLegs) {
  const BoxTake take = MakeBoxTake(10, 9, 0.5);
  const RetargetTarget& target = take.target;
  const SkeletonMotion& skeleton = take.skeleton;
  std::string json = IdentityMapJson();
  json.replace(json.find("1.0"), 3, "0.01");  // centimetres declared for a file in metres
  auto map = ParseJointMap(json, "wrong_unit.json");
  ASSERT_TRUE(map.ok()) << map.status();
  RetargetSummary summary;
  ASSERT_TRUE(Retarget(skeleton, *map, target, RetargetOptions{}, &summary).ok());
  EXPECT_EQ(summary.unit_source, "joint map");
  ASSERT_EQ(summary.warnings.size(), 1u) << summary.BriefReport();
  EXPECT_NE(summary.warnings[0].find("the legs measure 0.007 m"), std::string::npos) << summary.warnings[0];
  EXPECT_NE(summary.BriefReport().find("; warning: "), std::string::npos);
}

// A map with left and right swapped gives no bone error (each bone still
// points where the source's does) but turns the body around: it is warned of.
TEST(RetargetTest, WarnsOfAMapWithLeftAndRightSwapped) {
  const BoxTake take = MakeBoxTake(10, 10, 0.3);
  const RetargetTarget& target = take.target;
  const SkeletonMotion& skeleton = take.skeleton;
  std::string joints;
  for (const auto name : body::SmplJointNames()) {
    std::string source(name);
    if (source.rfind("left_", 0) == 0) source = "right_" + source.substr(5);
    else if (source.rfind("right_", 0) == 0) source = "left_" + source.substr(6);
    joints += (joints.empty() ? "\"" : ", \"") + std::string(name) + "\": \"" + source + "\"";
  }
  auto swapped = ParseJointMap("{\"rig\": \"swapped\", \"units_to_metres\": 1.0, \"joints\": {" + joints + "}}", "s.json");
  ASSERT_TRUE(swapped.ok()) << swapped.status();
  RetargetSummary summary;
  ASSERT_TRUE(Retarget(skeleton, *swapped, target, RetargetOptions{}, &summary).ok());
  ASSERT_EQ(summary.warnings.size(), 2u) << summary.BriefReport();
  EXPECT_NE(summary.warnings[0].find("left and right legs look swapped"), std::string::npos) << summary.warnings[0];
  EXPECT_NE(summary.warnings[1].find("left and right arms look swapped"), std::string::npos) << summary.warnings[1];

  auto right = ParseJointMap(IdentityMapJson(), "identity.json");
  ASSERT_TRUE(right.ok());
  ASSERT_TRUE(Retarget(skeleton, *right, target, RetargetOptions{}, &summary).ok());
  EXPECT_TRUE(summary.warnings.empty()) << summary.BriefReport();
}

// Two SMPL joints on one source joint make a bone of zero length: it is
// reported as not checked rather than as 0 degrees of error.
TEST(RetargetTest, BonesOfZeroLengthInTheSourceAreReportedAsNotChecked) {
  const BoxTake take = MakeBoxTake(6, 11, 0.3);
  std::string json = IdentityMapJson();
  const std::string foot = "\"left_foot\": \"left_foot\"";
  json.replace(json.find(foot), foot.size(), "\"left_foot\": \"left_ankle\"");
  auto map = ParseJointMap(json, "zero.json");
  ASSERT_TRUE(map.ok()) << map.status();
  RetargetSummary summary;
  ASSERT_TRUE(Retarget(take.skeleton, *map, take.target, RetargetOptions{}, &summary).ok());
  EXPECT_EQ(summary.UncheckedBones(), std::vector<std::string>{"left_ankle->left_foot"});
  EXPECT_NE(summary.BriefReport().find("not checked (zero length in the source): left_ankle->left_foot"),
            std::string::npos)
      << summary.BriefReport();
}

TEST(JointMapTest, ParseErrorsNameTheFileAndKey) {
  EXPECT_NE(std::string(ParseJointMap("{", "a.json").status().message()).find("a.json: not valid JSON"),
            std::string::npos);
  // Where the JSON breaks: its line and column.
  const absl::Status broken = ParseJointMap("{\n  \"rig\": \"x\",\n  \"joints\": {\"pelvis\" \"Hips\"}\n}", "j.json").status();
  EXPECT_NE(std::string(broken.message()).find("j.json: not valid JSON at line 3"), std::string::npos) << broken;
  auto status = ParseJointMap(R"({"rig": "x", "joints": {"pelvis": "Hips", "elbow": "E"}})", "b.json").status();
  EXPECT_NE(std::string(status.message()).find("b.json: \"joints\" key \"elbow\" is not an SMPL joint"),
            std::string::npos)
      << status;
  status = ParseJointMap(R"({"rig": "x", "joints": {"left_hip": "L"}})", "c.json").status();
  EXPECT_NE(std::string(status.message()).find("must map \"pelvis\""), std::string::npos);
  status = ParseJointMap(R"({"rig": "x", "unit": 1, "joints": {"pelvis": "P"}})", "d.json").status();
  EXPECT_NE(std::string(status.message()).find("unknown key \"unit\""), std::string::npos);
}

TEST(JointMapTest, ShippedMapsLoadAndAliasesResolve) {
  auto library = JointMapLibrary::Load(DefaultJointMapDir());
  ASSERT_TRUE(library.ok()) << library.status();
  for (const char* rig : {"cmu_mb", "cmu_daz", "cmu_daz2", "cmu_iclone_cc", "hdm05", "cmu_asf", "reactidle"}) {
    auto map = library->Find(rig);
    ASSERT_TRUE(map.ok()) << map.status();
    EXPECT_FALSE((*map)->joints[body::kPelvis].empty());
  }
  EXPECT_EQ((*library->Find("cmu_daz2"))->trim_start_frames, 10);
  EXPECT_TRUE((*library->Find("reactidle"))->ignore_joint_translations);
  EXPECT_FALSE((*library->Find("cmu_mb"))->ignore_joint_translations);
  EXPECT_FALSE(library->Find("unknown_rig").ok());
}

}  // namespace
}  // namespace motionprior::motion
