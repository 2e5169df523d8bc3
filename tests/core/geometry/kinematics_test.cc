#include "core/geometry/kinematics.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "core/geometry/rotations.h"

namespace motionprior::geometry {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(KinematicsTest, ValidatesParents) {
  EXPECT_TRUE(ValidateParents({-1, 0, 1, 1}).ok());
  EXPECT_FALSE(ValidateParents({}).ok());
  EXPECT_FALSE(ValidateParents({0, 0}).ok());
  EXPECT_FALSE(ValidateParents({-1, 2, 1}).ok());
  EXPECT_FALSE(ValidateParents({-1, -1}).ok());
}

TEST(KinematicsTest, TwoBoneChainHandComputed) {
  // Root at (1, 0, 0) rotated 90 deg about Z; child 1 m along the parent's X;
  // grandchild 1 m along its parent's X, with the child rotated 90 deg about Z.
  const std::vector<int64_t> parents = {-1, 0, 1};
  at::Tensor rotations = torch::eye(3, torch::kDouble).repeat({3, 1, 1});
  rotations[0] = AxisAngleToMatrix(torch::tensor({0.0, 0.0, kPi / 2}, torch::kDouble));
  rotations[1] = AxisAngleToMatrix(torch::tensor({0.0, 0.0, kPi / 2}, torch::kDouble));
  const at::Tensor translations = torch::tensor({{1.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, {1.0, 0.0, 0.0}}, torch::kDouble);
  const WorldTransforms world = ForwardKinematics(rotations, translations, parents);
  const at::Tensor expected =
      torch::tensor({{1.0, 0.0, 0.0}, {1.0, 1.0, 0.0}, {0.0, 1.0, 0.0}}, torch::kDouble);
  EXPECT_LT((world.translations - expected).abs().max().item<double>(), 1e-12) << world.translations;
  // The grandchild's frame is rotated 180 deg about Z.
  const at::Tensor r2 = AxisAngleToMatrix(torch::tensor({0.0, 0.0, kPi}, torch::kDouble));
  EXPECT_LT((world.rotations[2] - r2).abs().max().item<double>(), 1e-12);
}

TEST(KinematicsTest, BroadcastsBatchesAndConvertsRestJoints) {
  const std::vector<int64_t> parents = {-1, 0, 0};
  const at::Tensor rest = torch::tensor({{0.0, 1.0, 0.0}, {0.5, 1.0, 0.0}, {-0.5, 1.0, 0.0}}, torch::kDouble);
  const at::Tensor local = RestJointsToLocalTranslations(rest, parents);
  EXPECT_TRUE(torch::allclose(local, torch::tensor({{0.0, 1.0, 0.0}, {0.5, 0.0, 0.0}, {-0.5, 0.0, 0.0}},
                                                   torch::kDouble)));
  // Identity rotations over a [4, 7] batch give back the rest joints.
  const at::Tensor rotations = torch::eye(3, torch::kDouble).expand({4, 7, 3, 3, 3});
  const WorldTransforms world = ForwardKinematics(rotations, local, parents);
  EXPECT_EQ(world.translations.sizes(), (std::vector<int64_t>{4, 7, 3, 3}));
  EXPECT_TRUE(torch::allclose(world.translations, rest.expand({4, 7, 3, 3})));
}

}  // namespace
}  // namespace motionprior::geometry
