// File: training_loop.h
//
// Small pieces every training loop here shares (the motion prior's, the
// sequence prior's): the warm-up + cosine learning rate, setting it on Adam,
// and the duration format of the progress lines.
#ifndef MOTIONPRIOR_CORE_TRAIN_TRAINING_LOOP_H_
#define MOTIONPRIOR_CORE_TRAIN_TRAINING_LOOP_H_

#include <cstdint>
#include <string>

namespace torch::optim {
class Adam;
}

namespace motionprior::train {

// Linear warm-up over `warmup_steps` to `peak`, then a cosine to `floor` at
// `steps`.
double WarmupCosineLearningRate(double peak, double floor, int64_t warmup_steps, int64_t steps, int64_t step);

void SetLearningRate(torch::optim::Adam& optimizer, double lr);
double LearningRate(torch::optim::Adam& optimizer);

// SplitMix64 of (seed, step): well-spread seeds for neighbouring steps. A
// loop that seeds every step's randomness with it resumes exactly.
uint64_t StepSeed(uint64_t seed, int64_t step);

// "12m05s", "1h02m"; "--" for a negative or absurd estimate.
std::string FormatDuration(double seconds);

}  // namespace motionprior::train

#endif  // MOTIONPRIOR_CORE_TRAIN_TRAINING_LOOP_H_
