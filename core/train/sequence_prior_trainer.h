// File: sequence_prior_trainer.h
//
// Trains the learned prior over primitive sequences (core/model/
// sequence_prior.h) for one motion prior: the motion encoder's posterior means
// of augmented training windows (durations across what the encoder handles,
// the motion prior's own augmentations) are the data; held-out subjects'
// windows give the validation likelihood that selects best.ckpt.
//
//   SequencePriorTrainOptions options;  options.output_dir = "runs/sequence_prior";
//   MP_ASSIGN_OR_RETURN(auto summary, TrainSequencePrior(options, model::SequencePriorOptions(),
//                                                        motion_prior, corpus, body));
//
// The latent set is a function of (seed, motion prior), so a resumed run
// (last.ckpt with the optimizer state) encodes the same windows again and
// continues exactly.
#ifndef MOTIONPRIOR_CORE_TRAIN_SEQUENCE_PRIOR_TRAINER_H_
#define MOTIONPRIOR_CORE_TRAIN_SEQUENCE_PRIOR_TRAINER_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/model/checkpoint.h"
#include "core/model/sequence_prior_metadata.h"
#include "core/motion/corpus.h"
#include "core/train/window_sampler.h"

namespace motionprior::train {

struct SequencePriorTrainOptions {
  std::string output_dir = "runs/sequence_prior";
  std::string version = "mp-seq-1.0";
  // mp-seq-1.6's validation NLL was best at step 750 of 3,000 and rose after
  // (it overfits the 16,384 windows); 1,200 keeps the cosine's tail short of
  // that (models/sequence_prior.md).
  int64_t steps = 1200;
  int64_t batch_size = 256;
  // Adam with a linear warm-up and a cosine decay to min_learning_rate.
  double learning_rate = 1e-3;
  double min_learning_rate = 1e-5;
  int64_t warmup_steps = 100;
  double gradient_clip = 1.0;
  // Encoded windows: the training set (reused over the steps) and the
  // held-out subjects' set.
  int64_t train_windows = 16384;
  int64_t validation_windows = 2048;
  // Durations and augmentations of the windows (set by the constructor to
  // 1-8 s, shape noise 0.3, mirroring on).
  WindowOptions windows;
  std::map<std::string, double> dataset_weights;  // as TrainOptions::dataset_weights
  uint64_t seed = 1;
  int64_t eval_every = 250;
  int64_t log_every = 20;
  // Stop (and save) after this much wall time (0 = none), or when should_stop says so.
  double max_seconds = 0.0;
  std::function<bool()> should_stop;
  bool resume = true;
  bool show_progress = true;
  std::string notes;

  SequencePriorTrainOptions();
  absl::Status Validate() const;
};

struct SequencePriorTrainSummary {
  int64_t first_step = 0, steps_done = 0;
  double seconds = 0.0;
  double final_train_nll = 0.0;  // per latent dimension, nats, last logging window
  double best_validation_nll = 0.0;
  int64_t best_step = 0;
  // The same held-out latents under N(0, I) (what Sample drew from before):
  // the learned prior's reference.
  double gaussian_validation_nll = 0.0;
  // ... and under independent Gaussians per primitive and dimension fitted to
  // the training latents: what modelling the dependence between them gains.
  double fitted_gaussian_validation_nll = 0.0;
  std::string stop_reason;
  std::string BriefReport() const;
};

// Posterior means of `count` windows drawn by a WindowSampler over `clips`.
struct LatentSet {
  at::Tensor z;             // [N, m, D]
  at::Tensor betas;         // [N, S]
  at::Tensor log_duration;  // [N], log seconds
  int64_t size() const { return z.defined() ? z.size(0) : 0; }
};
absl::StatusOr<LatentSet> EncodeWindows(model::MotionPriorImpl& prior, const body::BodyModel& body,
                                        const std::vector<motion::BodyMotion>& clips,
                                        const std::vector<double>& clip_weights, const WindowOptions& windows,
                                        int64_t count, uint64_t seed, const char* label, bool show_progress);

// `motion_prior` is the checkpoint the sequence prior is for (its options
// give m, D and S; its identity is recorded and checked at load).
absl::StatusOr<SequencePriorTrainSummary> TrainSequencePrior(const SequencePriorTrainOptions& options,
                                                             const model::SequencePriorOptions& model_options,
                                                             const model::LoadedCheckpoint& motion_prior,
                                                             const motion::Corpus& corpus,
                                                             const body::BodyModel& body);

}  // namespace motionprior::train

#endif  // MOTIONPRIOR_CORE_TRAIN_SEQUENCE_PRIOR_TRAINER_H_
