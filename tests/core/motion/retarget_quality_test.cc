// The retargeting quality report (retarget_quality.h) on motions whose faults
// are known: a body standing still, then made to slide, sink, bend a knee the
// wrong way, and flip a joint, in the source or in the result alone.
#include "core/motion/retarget_quality.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/motion/bvh_import.h"
#include "core/motion/joint_map.h"
#include "tests/core/motion/motion_test_util.h"
#include "tests/core/motion/synthetic_rig.h"

namespace motionprior::motion {
namespace {

constexpr int64_t kFrames = 12;
constexpr double kFps = 30.0;

int64_t Modelled(int64_t smpl_joint) {
  const auto& m = body::ModelledJoints();
  return std::find(m.begin(), m.end(), smpl_joint) - m.begin();
}

// Sets SMPL joint `joint`'s local rotation to the axis-angle `aa` (radians)
// in frames [from, kFrames).
void Turn(BodyMotion* m, int64_t joint, std::array<double, 3> aa, int64_t from = 0) {
  const at::Tensor r = geometry::MatrixToSixD(geometry::AxisAngleToMatrix(
                                                  at::tensor({aa[0], aa[1], aa[2]}, at::kDouble).reshape({1, 3})))
                           .to(at::kFloat);
  m->rotations.narrow(0, from, kFrames - from).select(1, Modelled(joint)).copy_(r.expand({kFrames - from, 6}));
}

// The box body in its rest pose, still, its lowest vertex on the floor.
BodyMotion Standing(const body::BodyModel& model) {
  BodyMotion m;
  m.rotations = geometry::MatrixToSixD(at::eye(3, at::kDouble).expand({kFrames, body::kNumModelledJoints, 3, 3}))
                    .to(at::kFloat)
                    .contiguous();
  m.translation = at::zeros({kFrames, 3}, at::kFloat);
  m.timestamps = (at::arange(kFrames, at::kDouble) / kFps).to(at::kFloat);
  m.betas = at::zeros({4}, at::kFloat);
  m.fps = kFps;
  m.name = "standing";
  auto posed = model.Pose(m.betas.unsqueeze(0), ModelledToSmplRotations(m.rotations.narrow(0, 0, 1)).unsqueeze(0),
                          m.translation.narrow(0, 0, 1).unsqueeze(0));
  EXPECT_TRUE(posed.ok()) << posed.status();
  m.translation.select(1, 1).fill_(-posed->vertices.select(-1, 1).min().item<float>());
  return m;
}

struct Imported {
  RetargetTrace trace;
  BodyMotion result;
};

// `truth` written as BVH through a rig in centimetres and imported back.
Imported Import(const BodyMotion& truth, const body::BodyModel& model, bool place_on_floor = true,
                RetargetSummary* summary = nullptr) {
  synthetic::SyntheticRig rig;
  rig.units_per_metre = 100.0;
  Imported out;
  auto skeleton = ParseBvh(synthetic::SyntheticRigBvh(truth, model, rig), "synthetic.bvh");
  auto map = ParseJointMap(synthetic::SyntheticRigMapJson(rig, true, false), "synthetic.json");
  auto target = RetargetTarget::FromBodyModel(model);
  EXPECT_TRUE(skeleton.ok() && map.ok() && target.ok());
  if (!skeleton.ok() || !map.ok() || !target.ok()) return out;
  RetargetOptions options;
  options.fit_betas = false;
  options.place_on_floor = place_on_floor;
  auto result = Retarget(*skeleton, *map, *target, options, summary, &out.trace);
  EXPECT_TRUE(result.ok()) << result.status();
  if (result.ok()) out.result = *std::move(result);
  return out;
}

RetargetQuality Assess(const Imported& imported, const body::BodyModel& model) {
  auto quality = AssessRetargetQuality(imported.trace, imported.result, model);
  EXPECT_TRUE(quality.ok()) << quality.status();
  return quality.ok() ? *quality : RetargetQuality{};
}

TEST(RetargetQualityTest, AStillBodyOnTheFloorIsClean) {
  const body::BodyModel model = BoxModel();
  const RetargetQuality q = Assess(Import(Standing(model), model), model);
  EXPECT_EQ(q.frames, kFrames);
  EXPECT_EQ(q.contact_foot_frames, 2 * kFrames);  // both feet, every frame
  EXPECT_LT(q.source_contact_speed, 1e-3);
  EXPECT_LT(q.result_contact_speed, 1e-3);
  EXPECT_NEAR(q.contact_sole_height, 0.0, 1e-3);
  EXPECT_EQ(q.penetration_frames, 0);
  EXPECT_TRUE(q.limits.empty());
  EXPECT_EQ(q.jump_count, 0);
  EXPECT_NE(q.Report().find("joint limits: none exceeded"), std::string::npos) << q.Report();
}

TEST(RetargetQualityTest, FeetSlidingWhereTheSourceStandsAreSkating) {
  const body::BodyModel model = BoxModel();
  Imported imported = Import(Standing(model), model);
  // The result drifts forward at 0.5 m/s while the source's feet stay put.
  imported.result.translation.select(1, 2).add_(imported.result.timestamps * 0.5f);
  const RetargetQuality q = Assess(imported, model);
  EXPECT_EQ(q.contact_foot_frames, 2 * kFrames);
  EXPECT_NEAR(q.result_contact_speed, 0.5, 0.01);
  EXPECT_LT(q.source_contact_speed, 1e-3);
  EXPECT_NE(q.Report().find("(skating)"), std::string::npos) << q.Report();
}

TEST(RetargetQualityTest, ABodySunkIntoTheFloorIsPenetration) {
  const body::BodyModel model = BoxModel();
  Imported imported = Import(Standing(model), model);
  imported.result.translation.select(1, 1).sub_(0.05f);
  const RetargetQuality q = Assess(imported, model);
  EXPECT_EQ(q.penetration_frames, kFrames);
  EXPECT_NEAR(q.max_penetration, 0.05, 1e-3);
  EXPECT_NEAR(q.contact_sole_height, -0.05, 1e-3);
}

TEST(RetargetQualityTest, AKneeBentBackwardsIsHyperextendedAndAFlexedOneIsNot) {
  const body::BodyModel model = BoxModel();
  BodyMotion truth = Standing(model);
  Turn(&truth, body::kLeftKnee, {-40.0 * M_PI / 180.0, 0, 0});  // the shin forward: bent the wrong way
  Turn(&truth, body::kRightKnee, {90.0 * M_PI / 180.0, 0, 0});  // a deep, ordinary bend
  const RetargetQuality q = Assess(Import(truth, model), model);
  ASSERT_EQ(q.limits.size(), 1u) << q.Report();
  EXPECT_EQ(q.limits[0].joint, body::kLeftKnee);
  EXPECT_EQ(q.limits[0].what, "hyperextended");
  EXPECT_EQ(q.limits[0].frames, kFrames);
  EXPECT_NEAR(q.limits[0].worst_degrees, 40.0, 0.5);
  EXPECT_NE(q.Report().find("left_knee hyperextended"), std::string::npos) << q.Report();
}

TEST(RetargetQualityTest, AJointBeyondItsRangeIsNamed) {
  const body::BodyModel model = BoxModel();
  BodyMotion truth = Standing(model);
  Turn(&truth, body::kNeck, {0, 0, 100.0 * M_PI / 180.0});  // the head on the shoulder and beyond
  const RetargetQuality q = Assess(Import(truth, model), model);
  ASSERT_EQ(q.limits.size(), 1u) << q.Report();
  EXPECT_EQ(q.limits[0].joint, body::kNeck);
  EXPECT_EQ(q.limits[0].what, "beyond 75°");
  EXPECT_NEAR(q.limits[0].worst_degrees, 100.0, 0.5);
}

TEST(RetargetQualityTest, AFlipInTheSourceIsTracedToIt) {
  const body::BodyModel model = BoxModel();
  BodyMotion truth = Standing(model);
  // The left upper arm twists half a turn about itself in one frame.
  Turn(&truth, body::kLeftShoulder, {170.0 * M_PI / 180.0, 0, 0}, /*from=*/6);
  const RetargetQuality q = Assess(Import(truth, model), model);
  ASSERT_EQ(q.jump_count, 1) << q.Report();
  EXPECT_EQ(q.jumps_in_source, 1);
  EXPECT_EQ(q.jumps[0].frame, 5);
  EXPECT_EQ(q.jumps[0].joint, body::kLeftShoulder);
  EXPECT_NEAR(q.jumps[0].degrees_per_30th, 170.0, 0.5);
  EXPECT_TRUE(q.jumps[0].in_source);
}

TEST(RetargetQualityTest, AFlipOnlyInTheResultIsTheRetargetings) {
  const body::BodyModel model = BoxModel();
  Imported imported = Import(Standing(model), model);
  Turn(&imported.result, body::kLeftElbow, {0, -90.0 * M_PI / 180.0, 0}, /*from=*/4);
  const RetargetQuality q = Assess(imported, model);
  ASSERT_EQ(q.jump_count, 1) << q.Report();
  EXPECT_EQ(q.jumps_in_source, 0);
  EXPECT_EQ(q.jumps[0].frame, 3);
  EXPECT_FALSE(q.jumps[0].in_source);
  EXPECT_NE(q.Report().find("1 made by the retargeting"), std::string::npos) << q.Report();
}

TEST(RetargetQualityTest, JumpsAreMeasuredPerThirtiethOfASecond) {
  // The same 20° a frame is 80° in 1/30 s at 120 fps: a jump there, not at 30 fps.
  const body::BodyModel model = BoxModel();
  Imported imported = Import(Standing(model), model);
  Turn(&imported.result, body::kLeftElbow, {0, -20.0 * M_PI / 180.0, 0}, /*from=*/4);
  EXPECT_EQ(Assess(imported, model).jump_count, 0);
  imported.trace.fps = 120.0;
  imported.result.timestamps = (at::arange(kFrames, at::kDouble) / 120.0).to(at::kFloat);
  EXPECT_EQ(Assess(imported, model).jump_count, 1);
}

TEST(RetargetFloorTest, ACaptureWithItsFloorElsewhereLandsOnYZero) {
  const body::BodyModel model = BoxModel();
  BodyMotion truth = Standing(model);
  truth.translation.select(1, 1).add_(0.07f);  // the capture's floor 7 cm below its feet
  RetargetSummary summary;
  const RetargetQuality placed = Assess(Import(truth, model, /*place_on_floor=*/true, &summary), model);
  EXPECT_NEAR(placed.contact_sole_height, 0.0, 1e-3);
  EXPECT_NEAR(summary.floor_shift, -0.07, 1e-3);
  EXPECT_NE(summary.BriefReport().find("floor placed by the feet's contacts (moved -70.0 mm)"), std::string::npos)
      << summary.BriefReport();
  const RetargetQuality kept = Assess(Import(truth, model, /*place_on_floor=*/false, &summary), model);
  EXPECT_NEAR(kept.contact_sole_height, 0.07, 1e-3);
  EXPECT_EQ(summary.floor_shift, 0.0);
}

TEST(RetargetFloorTest, ABodyThatNeverStandsKeepsItsHeight) {
  // Every frame far from the clip's lowest: the feet fall 2 m, no contact.
  const body::BodyModel model = BoxModel();
  BodyMotion truth = Standing(model);
  truth.translation.select(1, 1).add_(at::arange(kFrames, at::kFloat) * -0.2f + 2.0f);
  truth.translation.select(1, 0).add_(at::arange(kFrames, at::kFloat) * 0.1f);  // and drift: never still
  RetargetSummary summary;
  Import(truth, model, /*place_on_floor=*/true, &summary);
  EXPECT_EQ(summary.floor_shift, 0.0);
}

TEST(RetargetQualityTest, BadOptionsAndMismatchedInputsAreRefused) {
  const body::BodyModel model = BoxModel();
  const Imported imported = Import(Standing(model), model);
  RetargetQualityOptions options;
  options.jump_degrees = 0;
  auto bad = AssessRetargetQuality(imported.trace, imported.result, model, options);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("jump_degrees"), std::string::npos) << bad.status();
  RetargetTrace short_trace = imported.trace;
  short_trace.positions.pop_back();
  auto mismatched = AssessRetargetQuality(short_trace, imported.result, model);
  ASSERT_FALSE(mismatched.ok());
  EXPECT_NE(mismatched.status().message().find("not from the same Retarget call"), std::string::npos);
}

}  // namespace
}  // namespace motionprior::motion
