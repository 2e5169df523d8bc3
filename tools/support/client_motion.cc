#include "tools/support/client_motion.h"

#include <ATen/ATen.h>

namespace motionprior::tools {

client::FloatArray ToClientArray(const at::Tensor& tensor) {
  const at::Tensor c = tensor.to(at::kFloat).contiguous();
  client::FloatArray array;
  array.shape.assign(c.sizes().begin(), c.sizes().end());
  array.values.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  return array;
}

at::Tensor ToTensor(const client::FloatArray& array) {
  return at::tensor(array.values, at::kFloat).reshape(array.shape);
}

client::PoseSequence ToPoseSequence(const motion::BodyMotion& motion) {
  client::PoseSequence s;
  s.rotations = ToClientArray(motion.rotations);
  s.translation_m = ToClientArray(motion.translation);
  const at::Tensor t = motion.timestamps.to(at::kDouble).contiguous();
  s.timestamps_s.assign(t.data_ptr<double>(), t.data_ptr<double>() + t.numel());
  s.betas = ToClientArray(motion.betas).values;
  s.fps = motion.fps;
  s.name = motion.name;
  return s;
}

}  // namespace motionprior::tools
