// Smooth generated motions for model tests: every modelled joint swings about
// its own axis at its own frequency, and the root walks forward.
#ifndef MOTIONPRIOR_TESTS_CORE_MODEL_SYNTHETIC_MOTION_H_
#define MOTIONPRIOR_TESTS_CORE_MODEL_SYNTHETIC_MOTION_H_

#include <torch/torch.h>

#include "core/geometry/rotations.h"
#include "core/motion/body_motion.h"

namespace motionprior::testing {

inline motion::BodyMotion SyntheticMotion(int64_t frames, double fps, uint64_t seed, double speed = 1.0) {
  torch::manual_seed(seed);
  const torch::Tensor t = torch::arange(frames, torch::kDouble) / fps;
  const torch::Tensor axes = torch::nn::functional::normalize(torch::randn({20, 3}, torch::kDouble),
                                                              torch::nn::functional::NormalizeFuncOptions().dim(1));
  const torch::Tensor amplitude = 0.2 + 0.4 * torch::rand({20}, torch::kDouble);
  const torch::Tensor frequency = speed * (0.3 + 1.2 * torch::rand({20}, torch::kDouble));
  const torch::Tensor phase = 6.28 * torch::rand({20}, torch::kDouble);
  const torch::Tensor angle = amplitude * torch::sin(2 * M_PI * frequency * t.unsqueeze(1) + phase);  // [T, 20]
  const torch::Tensor axis_angle = angle.unsqueeze(-1) * axes;                                        // [T, 20, 3]
  motion::BodyMotion m;
  m.rotations = geometry::MatrixToSixD(geometry::AxisAngleToMatrix(axis_angle)).to(torch::kFloat);
  m.translation = torch::stack({0.8 * speed * t, 0.05 * torch::sin(4 * M_PI * speed * t), 0.1 * torch::cos(t)}, 1)
                      .to(torch::kFloat);
  m.timestamps = t.to(torch::kFloat);
  m.betas = torch::zeros({4});
  m.fps = fps;
  m.name = "synthetic_" + std::to_string(seed);
  return m;
}

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_CORE_MODEL_SYNTHETIC_MOTION_H_
