// File: init_encoder_trainer.h
//
// Trains the initialization encoder (init_encoder.h) for a trained prior
// (METHOD.md, "Completion"): point clouds sampled from training meshes at
// random frame rates (5-30 fps) and point counts (100-10,000, of which the
// PointNet sees a fixed-size random subset), with mirror and heading
// augmentation, are mapped to what the prior's own motion encoder says about
// the same window: its mu, and the window's beta, heading and start position.
//
// Loss: |mu - mu*|^2 (mean) + w_beta |beta - beta*|^2 (mean)
//       + w_heading |unit(h) - (cos h*, sin h*)|^2 + w_origin |o - o*|^2 (m^2).
// Adam with gradient clipping; checkpoints every `checkpoint_every` steps and
// `best.ckpt` by validation MPJPE of the decoded initialization (held-out
// subjects); resumable from last.ckpt; metrics.csv; a progress line.
#ifndef MOTIONPRIOR_CORE_COMPLETION_INIT_ENCODER_TRAINER_H_
#define MOTIONPRIOR_CORE_COMPLETION_INIT_ENCODER_TRAINER_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/completion/init_encoder.h"
#include "core/model/prior_runtime.h"
#include "core/motion/body_motion.h"

namespace motionprior::completion {

struct InitEncoderTrainOptions {
  std::string output_dir = "runs/init_encoder";
  int64_t steps = 4000;
  int64_t batch_size = 16;
  double learning_rate = 3e-4;
  // Windows: a random span of 3-5 s (shortened so that at most
  // `max_cloud_frames` clouds fall in it), clouds at a random rate.
  double min_seconds = 3.0, max_seconds = 5.0;
  double min_fps = 5.0, max_fps = 30.0;
  int64_t max_cloud_frames = 48;
  int64_t min_points = 100, max_points = 10000;  // log-uniform
  double max_noise = 0.01;                       // metres, uniform in [0, max]
  // Loss weights.
  double betas_weight = 0.1, heading_weight = 1.0, origin_weight = 10.0;
  int64_t validation_windows = 48;
  int64_t eval_every = 250;
  int64_t checkpoint_every = 250;
  int64_t log_every = 10;
  double max_minutes = 0.0;  // 0 = no limit
  uint64_t seed = 1;
  bool resume = true;
  // Polled every step; true stops after the step with a checkpoint (signals).
  std::function<bool()> should_stop;

  // OK when every field is in range; otherwise INVALID_ARGUMENT naming it.
  absl::Status Validate() const;
};

struct InitEncoderTrainSummary {
  int64_t first_step = 0, last_step = 0;
  double seconds = 0.0;
  double best_validation_mpjpe_mm = 0.0;
  double last_validation_latent_mse = 0.0;
};

absl::StatusOr<InitEncoderTrainSummary> TrainInitEncoder(const model::MotionPriorRuntime& prior,
                                                         const std::vector<motion::BodyMotion>& train_clips,
                                                         const std::vector<motion::BodyMotion>& validation_clips,
                                                         const InitEncoderOptions& encoder_options,
                                                         const InitEncoderTrainOptions& options);

}  // namespace motionprior::completion

#endif  // MOTIONPRIOR_CORE_COMPLETION_INIT_ENCODER_TRAINER_H_
