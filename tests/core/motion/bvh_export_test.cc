#include "core/motion/bvh_export.h"

#include <gtest/gtest.h>

#include "core/motion/bvh_import.h"
#include "tests/core/motion/motion_test_util.h"

namespace motionprior::motion {
namespace {

TEST(BvhExportTest, ExportImportRoundTripWithin1e4) {
  const body::BodyModel model = BoxModel();
  const BodyMotion motion = RandomMotion(40, 30.0, 4, 7, 2.5);  // Large angles: Euler edge cases too.
  for (double scale : {1.0, 100.0}) {
    BvhExportOptions options;
    options.unit_scale = scale;
    auto text = BodyMotionToBvh(motion, model, options);
    ASSERT_TRUE(text.ok()) << text.status();
    auto skeleton = ParseBvh(*text, "export.bvh");
    ASSERT_TRUE(skeleton.ok()) << skeleton.status();
    EXPECT_EQ(skeleton->num_frames, 40);
    EXPECT_NEAR(skeleton->fps, 30.0, 1e-6);
    auto back = SmplBvhToBodyMotion(*skeleton, motion.betas, scale);
    ASSERT_TRUE(back.ok()) << back.status();
    // Rotation matrices and displacement agree within 1e-4.
    const at::Tensor ra = geometry::SixDToMatrix(motion.rotations.to(at::kDouble));
    const at::Tensor rb = geometry::SixDToMatrix(back->rotations.to(at::kDouble));
    EXPECT_LT((ra - rb).abs().max().item<double>(), 1e-4);
    EXPECT_LT((motion.translation - back->translation).abs().max().item<double>(), 1e-4);
    EXPECT_LT((motion.timestamps - back->timestamps).abs().max().item<double>(), 1e-5);
    // The BVH's rest offsets are the model's rest joints.
    const at::Tensor rest = model.RestJoints(model.ShapedVertices(motion.betas.to(at::kDouble)));
    SkeletonPose pose;
    std::vector<Eigen::Matrix3d> identity(skeleton->num_joints(), Eigen::Matrix3d::Identity());
    ComputePoseWith(*skeleton, identity, skeleton->offsets[0], &pose);
    for (int64_t j = 0; j < body::kSmplNumJoints; ++j) {
      const auto index = skeleton->FindJoint(body::SmplJointNames()[j]);
      ASSERT_TRUE(index.has_value());
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(pose.positions[*index][a] / scale, rest[j][a].item<double>(), 1e-5);
    }
  }
}

TEST(BvhExportTest, RejectsTooManyBetas) {
  const body::BodyModel model = BoxModel();
  BodyMotion motion = RandomMotion(5, 30.0, model.num_betas() + 1, 1);
  EXPECT_FALSE(BodyMotionToBvh(motion, model).ok());
}

}  // namespace
}  // namespace motionprior::motion
