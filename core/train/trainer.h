// File: trainer.h
//
// Training of the motion prior (METHOD.md, "Losses"; paper values in
// comments): Adam with a warm-up and a cosine decay (or a plateau schedule on
// the validation MPJPE), the
// lambda_3D schedule (0 for the first part of training, then on), random
// 3-5 s windows of n frames at random timestamps with augmentation, a progress
// line on stderr (loss terms, windows/s, ETA), metrics to CSV, checkpoints
// (last.ckpt with optimizer state for resuming; best.ckpt by validation
// MPJPE). Seeded: the same options and corpus give the same run, and every
// step's randomness is a function of (seed, step), so a run resumed from
// last.ckpt continues exactly as an uninterrupted one.
//
//   TrainOptions options;  options.output_dir = "runs/default";
//   MP_ASSIGN_OR_RETURN(TrainSummary s, Train(options, model_options, corpus, body));
//   std::cerr << s.BriefReport();
#ifndef MOTIONPRIOR_CORE_TRAIN_TRAINER_H_
#define MOTIONPRIOR_CORE_TRAIN_TRAINER_H_

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/model/losses.h"
#include "core/model/options.h"
#include "core/motion/corpus.h"
#include "core/train/window_sampler.h"

namespace motionprior::train {

enum class LearningRateSchedule {
  // Linear warm-up, then a half cosine from `learning_rate` at the end of the
  // warm-up to `min_learning_rate` at `steps`: a function of the step alone,
  // so a resumed run follows the same curve.
  kCosine,
  // Linear warm-up, then divided by `plateau_factor` each time the validation
  // MPJPE has not improved by 1 % for `plateau_patience` evaluations.
  kPlateau,
};

struct TrainOptions {
  // Optimizer steps in total (a resumed run continues up to this count).
  int64_t steps = 20000;
  // Windows per step (paper: 16).
  int64_t batch_size = 16;
  // Sparse primitive-timestamp pairs: the decoder's MLP runs only where a
  // primitive's blend weight is at least this (MotionDecoderImpl::forward);
  // 0 = every pair (the paper's dense decoder).
  double negligible_blend_weight = 1e-4;
  // Adam's peak learning rate (paper: 1e-4; 1e-3 with warm-up learnt faster
  // than 3e-4 here, but swings without a decay: issue 13).
  double learning_rate = 1e-3;
  LearningRateSchedule schedule = LearningRateSchedule::kCosine;
  // Steps of linear warm-up from 0 to `learning_rate` (0 = none).
  int64_t warmup_steps = 50;
  double plateau_factor = 0.1;
  int64_t plateau_patience = 6;
  double min_learning_rate = 1e-6;
  // Gradient-norm clip (0 = off).
  double gradient_clip = 1.0;
  // lambda_3D after `joints_3d_start` x steps (paper: 1 after half).
  double joints_3d_weight = 1.0;
  double joints_3d_start = 0.5;
  // Gaussian noise (standard deviation, 6D units: 0.02 is about 1 degree) on
  // the rotations the encoder sees, not on the targets: the encoder learns to
  // read through noise like that of markerless or completed capture (0 = off).
  double encoder_rotation_noise = 0.0;
  // Other loss weights (lambda_KL, lambda_reg, segment); joints_3d there is ignored.
  model::LossWeights loss;
  WindowOptions windows;
  // Clips are drawn in proportion to their duration times the weight of their
  // dataset (ClipInfo::dataset; absent = 1): e.g. {"ReActIdle", 0.25} keeps
  // 47 minutes of standing idle from taking half of every batch.
  std::map<std::string, double> dataset_weights;
  // Validation: fixed windows of the validation split, every `eval_every` steps.
  int64_t eval_every = 250;
  int64_t validation_windows = 96;
  // Save last.ckpt every `checkpoint_every` steps (and at the end).
  int64_t checkpoint_every = 250;
  int64_t log_every = 10;
  uint64_t seed = 1;
  // Where checkpoints and metrics.csv go (created if missing).
  std::string output_dir;
  // Continue from output_dir/last.ckpt when it exists.
  bool resume = true;
  // Stop after this much wall time (seconds; 0 = no limit), saving first.
  double max_seconds = 0.0;
  // Model version string recorded in checkpoints.
  std::string model_version = "mp-prior-1";
  // Free text for the checkpoint (data, split).
  std::string notes;
  // Polled between steps; returning true stops training (saving first).
  std::function<bool()> should_stop;
  // Progress line on stderr.
  bool show_progress = true;
  // Where the network trains: "cpu", "cuda", "cuda:N" or "auto"
  // (model::ParseDevice). Windows are drawn and batched on the CPU either way;
  // checkpoints hold CPU tensors, so a GPU run resumes a CPU run's checkpoint
  // and the other way round.
  std::string device = "cpu";

  absl::Status Validate() const;
};

struct TrainSummary {
  std::string device;        // Where it trained ("cpu", "cuda:0").
  int64_t first_step = 0;
  int64_t steps_done = 0;    // Total steps in the checkpoint.
  double seconds = 0.0;      // Wall time of this run.
  double step_ms = 0.0;      // Mean time per step in this run.
  double final_loss = 0.0;
  double best_validation_mpjpe_mm = 0.0;
  int64_t best_step = 0;
  std::string best_checkpoint;
  std::string last_checkpoint;
  std::string stop_reason;

  std::string BriefReport() const;
};

// "DATASET=W" entries (W >= 0) -> TrainOptions::dataset_weights; errors name
// the entry.
absl::StatusOr<std::map<std::string, double>> ParseDatasetWeights(const std::vector<std::string>& entries);

// The sampling weight of each clip of `split` (parallel to corpus.Clips(split)):
// its dataset's weight, 1 where none is given.
std::vector<double> ClipWeights(const motion::Corpus& corpus, motion::Split split,
                                const std::map<std::string, double>& dataset_weights);

// The learning rate of `schedule` at `step` (0-based) before any plateau
// reduction; exposed for tests and the docs' plot.
double ScheduledLearningRate(const TrainOptions& options, int64_t step);

absl::StatusOr<TrainSummary> Train(const TrainOptions& options, const model::MotionPriorOptions& model_options,
                                   const motion::Corpus& corpus, const body::BodyModel& body);

}  // namespace motionprior::train

#endif  // MOTIONPRIOR_CORE_TRAIN_TRAINER_H_
