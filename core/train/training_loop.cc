#include "core/train/training_loop.h"

#include <torch/optim/adam.h>

#include <algorithm>
#include <cmath>

#include "absl/strings/str_format.h"

namespace motionprior::train {

double WarmupCosineLearningRate(double peak, double floor, int64_t warmup_steps, int64_t steps, int64_t step) {
  if (step < warmup_steps) return peak * (step + 1.0) / warmup_steps;
  const double span = std::max<int64_t>(1, steps - warmup_steps);
  const double progress = std::clamp((step - warmup_steps) / span, 0.0, 1.0);
  return floor + (peak - floor) * 0.5 * (1.0 + std::cos(M_PI * progress));
}

void SetLearningRate(torch::optim::Adam& optimizer, double lr) {
  for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
}

double LearningRate(torch::optim::Adam& optimizer) {
  return static_cast<torch::optim::AdamOptions&>(optimizer.param_groups()[0].options()).lr();
}

uint64_t StepSeed(uint64_t seed, int64_t step) {
  uint64_t x = seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(step) + 1;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::string FormatDuration(double seconds) {
  if (!(seconds >= 0) || seconds > 1e7) return "--";
  const int64_t s = static_cast<int64_t>(seconds);
  if (s >= 3600) return absl::StrFormat("%dh%02dm", s / 3600, (s / 60) % 60);
  return absl::StrFormat("%dm%02ds", s / 60, s % 60);
}

}  // namespace motionprior::train
