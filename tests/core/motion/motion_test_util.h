// Helpers shared by the motion tests: a box body model, random motions.
#ifndef MOTIONPRIOR_TESTS_CORE_MOTION_MOTION_TEST_UTIL_H_
#define MOTIONPRIOR_TESTS_CORE_MOTION_MOTION_TEST_UTIL_H_

#include <ATen/ATen.h>
#include <gtest/gtest.h>

#include "core/body/body_model.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"
#include "core/motion/body_motion.h"
#include "tests/support/body_fixtures.h"
#include "tests/support/test_support.h"

namespace motionprior::motion {

inline body::BodyModel BoxModel() {
  auto model = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
  EXPECT_TRUE(model.ok()) << model.status();
  return *std::move(model);
}

// A smooth random motion: rotations of up to ~`max_angle` radians per joint.
inline BodyMotion RandomMotion(int64_t frames, double fps, int64_t num_betas, uint64_t seed, double max_angle = 1.0) {
  at::manual_seed(seed);
  const at::Tensor phase = at::rand({1, body::kNumModelledJoints, 3}, at::kDouble) * 6.28;
  const at::Tensor amp = (at::rand({1, body::kNumModelledJoints, 3}, at::kDouble) - 0.5) * 2 * max_angle;
  const at::Tensor t = at::arange(frames, at::kDouble).reshape({frames, 1, 1}) / fps;
  const at::Tensor axis_angle = amp * at::sin(t * 3.0 + phase);
  BodyMotion m;
  m.rotations = geometry::MatrixToSixD(geometry::AxisAngleToMatrix(axis_angle)).to(at::kFloat);
  m.translation = at::cat({at::sin(t.reshape({frames, 1})), 0.1 * at::cos(t.reshape({frames, 1})),
                           0.5 * t.reshape({frames, 1})}, 1).to(at::kFloat);
  m.timestamps = (at::arange(frames, at::kDouble) / fps).to(at::kFloat);
  m.betas = (at::rand({num_betas}, at::kDouble) - 0.5).to(at::kFloat);
  m.fps = fps;
  m.name = "random";
  return m;
}

// Largest angle (degrees) between corresponding rotations of two motions.
inline double MaxRotationDifferenceDegrees(const BodyMotion& a, const BodyMotion& b) {
  const at::Tensor ra = geometry::SixDToMatrix(a.rotations.to(at::kDouble));
  const at::Tensor rb = geometry::SixDToMatrix(b.rotations.to(at::kDouble));
  const at::Tensor rel = at::matmul(ra.transpose(-1, -2), rb);
  return geometry::MatrixToAxisAngle(rel).norm(2, -1).max().item<double>() * 180.0 / M_PI;
}

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_TESTS_CORE_MOTION_MOTION_TEST_UTIL_H_
