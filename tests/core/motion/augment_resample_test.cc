#include <gtest/gtest.h>

#include "core/motion/augment.h"
#include "core/motion/resample.h"
#include "tests/core/motion/motion_test_util.h"

namespace motionprior::motion {
namespace {

at::Tensor PelvisRest(const body::BodyModel& model, const BodyMotion& m) {
  return model.RestJoints(model.ShapedVertices(m.betas.to(at::kDouble)))[0].to(at::kFloat);
}

at::Tensor Joints(const body::BodyModel& model, const BodyMotion& m) {
  auto posed = model.Pose(m.betas.unsqueeze(0), ModelledToSmplRotations(m.rotations).unsqueeze(0),
                          m.translation.unsqueeze(0), {.compute_vertices = false});
  EXPECT_TRUE(posed.ok()) << posed.status();
  return posed->joints[0];
}

TEST(AugmentTest, MirrorTwiceIsIdentity) {
  const body::BodyModel model = BoxModel();
  const BodyMotion m = RandomMotion(20, 30.0, 4, 11);
  auto once = MirrorLeftRight(m, PelvisRest(model, m));
  ASSERT_TRUE(once.ok()) << once.status();
  auto twice = MirrorLeftRight(*once, PelvisRest(model, m));
  ASSERT_TRUE(twice.ok()) << twice.status();
  EXPECT_LT((twice->rotations - m.rotations).abs().max().item<double>(), 1e-6);
  EXPECT_LT((twice->translation - m.translation).abs().max().item<double>(), 1e-6);
  EXPECT_GT((once->rotations - m.rotations).abs().max().item<double>(), 0.1);
}

TEST(AugmentTest, MirrorReflectsJointPositions) {
  // With zero betas the box body is left/right symmetric, so the mirrored
  // motion's joints are the reflected joints with left and right swapped.
  const body::BodyModel model = BoxModel();
  BodyMotion m = RandomMotion(6, 30.0, 4, 12);
  m.betas.zero_();
  auto mirrored = MirrorLeftRight(m, PelvisRest(model, m));
  ASSERT_TRUE(mirrored.ok());
  const at::Tensor a = Joints(model, m), b = Joints(model, *mirrored);
  const auto& mirror = body::SmplMirrorJoints();
  const at::Tensor index = at::tensor(std::vector<int64_t>(mirror.begin(), mirror.end()), at::kLong);
  const at::Tensor expected = a.index_select(1, index) * at::tensor({-1.f, 1.f, 1.f});
  EXPECT_LT((b - expected).abs().max().item<double>(), 1e-4);
}

TEST(AugmentTest, RotateAboutVerticalTurnsJoints) {
  const body::BodyModel model = BoxModel();
  const BodyMotion m = RandomMotion(6, 30.0, 4, 13);
  auto turned = RotateAboutVertical(m, 0.7, PelvisRest(model, m));
  ASSERT_TRUE(turned.ok()) << turned.status();
  const at::Tensor turn =
      geometry::AxisRotationMatrix(at::tensor(0.7, at::kDouble), 'Y').to(at::kFloat).reshape({3, 3});
  const at::Tensor expected = at::matmul(Joints(model, m), turn.t());
  EXPECT_LT((Joints(model, *turned) - expected).abs().max().item<double>(), 1e-4);
}

TEST(AugmentTest, ScaleSpeed) {
  const BodyMotion m = RandomMotion(6, 30.0, 4, 14);
  auto fast = ScaleSpeed(m, 2.0);
  ASSERT_TRUE(fast.ok());
  EXPECT_NEAR(fast->duration(), m.duration() / 2, 1e-6);
  EXPECT_EQ(fast->fps, 60.0);
  EXPECT_FALSE(ScaleSpeed(m, 0.0).ok());
}

TEST(AugmentTest, OffsetJointRotationsComposesOneFixedRotationPerJoint) {
  const body::BodyModel model = BoxModel();
  const BodyMotion m = RandomMotion(8, 30.0, 4, 15);
  at::Tensor axis_angle = at::randn({20, 3}, at::TensorOptions().dtype(at::kFloat)) * 0.3;
  axis_angle[0].zero_();
  const at::Tensor offsets = geometry::AxisAngleToMatrix(axis_angle);
  auto offset = OffsetJointRotations(m, offsets);
  ASSERT_TRUE(offset.ok()) << offset.status();
  // R^T R' is the joint's offset in every frame.
  const at::Tensor before = geometry::SixDToMatrix(m.rotations), after = geometry::SixDToMatrix(offset->rotations);
  const at::Tensor relative = at::matmul(before.transpose(-1, -2), after);
  EXPECT_LT((relative - offsets.unsqueeze(0)).abs().max().item<double>(), 1e-5);
  // The pose changed, the pelvis path did not.
  const at::Tensor a = Joints(model, m), b = Joints(model, *offset);
  EXPECT_GT((a - b).abs().max().item<double>(), 0.01);
  EXPECT_LT((a.select(1, 0) - b.select(1, 0)).abs().max().item<double>(), 1e-5);
  EXPECT_TRUE(offset->translation.equal(m.translation));
}

TEST(AugmentTest, OffsetJointRotationsRefusesBadOffsets) {
  const BodyMotion m = RandomMotion(4, 30.0, 4, 16);
  const at::Tensor identity = at::eye(3).expand({20, 3, 3}).contiguous();
  EXPECT_TRUE(OffsetJointRotations(m, identity).ok());
  EXPECT_FALSE(OffsetJointRotations(m, at::eye(3).expand({19, 3, 3}).contiguous()).ok());
  at::Tensor root_turned = identity.clone();
  root_turned[0] = geometry::AxisRotationMatrix(at::tensor(0.5, at::kDouble), 'Y').to(at::kFloat).reshape({3, 3});
  const absl::Status root = OffsetJointRotations(m, root_turned).status();
  EXPECT_NE(root.message().find("root"), std::string::npos) << root;
  at::Tensor scaled = identity.clone();
  scaled[3] *= 2.0;
  const absl::Status not_rotation = OffsetJointRotations(m, scaled).status();
  EXPECT_NE(not_rotation.message().find("rotation matrices"), std::string::npos) << not_rotation;
}

TEST(ResampleTest, KeepsPosesAtOriginalTimestamps) {
  const BodyMotion m = RandomMotion(25, 30.0, 4, 21);
  auto same = ResampleAt(m, m.timestamps);
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_LT((same->rotations - m.rotations).abs().max().item<double>(), 1e-6);
  // Doubling the rate keeps every original frame at the even samples.
  auto doubled = ResampleToFps(m, 60.0);
  ASSERT_TRUE(doubled.ok()) << doubled.status();
  ASSERT_EQ(doubled->num_frames(), 49);
  const at::Tensor even = at::arange(0, 49, 2, at::kLong);
  EXPECT_LT(MaxRotationDifferenceDegrees(m,
                                         [&] {
                                           BodyMotion e = *doubled;
                                           e.rotations = doubled->rotations.index_select(0, even);
                                           return e;
                                         }()),
            1e-3);
  EXPECT_LT((doubled->translation.index_select(0, even) - m.translation).abs().max().item<double>(), 1e-5);
}

TEST(ResampleTest, SlerpsHalfway) {
  // Two frames: identity and 90 degrees about Z; halfway is 45 degrees.
  BodyMotion m = RandomMotion(2, 1.0, 0, 1);
  at::Tensor r = at::eye(3, at::kDouble).expand({2, body::kNumModelledJoints, 3, 3}).clone();
  r[1] = geometry::AxisRotationMatrix(at::full({body::kNumModelledJoints}, M_PI / 2, at::kDouble), 'Z');
  m.rotations = geometry::MatrixToSixD(r).to(at::kFloat);
  auto half = ResampleAt(m, at::tensor({0.5f}));
  ASSERT_TRUE(half.ok()) << half.status();
  const at::Tensor expected =
      geometry::AxisRotationMatrix(at::full({body::kNumModelledJoints}, M_PI / 4, at::kDouble), 'Z');
  EXPECT_LT((geometry::SixDToMatrix(half->rotations[0].to(at::kDouble)) - expected).abs().max().item<double>(), 1e-5);
  EXPECT_LT((half->translation[0] - 0.5 * (m.translation[0] + m.translation[1])).abs().max().item<double>(), 1e-6);
}

}  // namespace
}  // namespace motionprior::motion
