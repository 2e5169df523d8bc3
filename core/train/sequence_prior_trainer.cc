#include "core/train/sequence_prior_trainer.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/model/foot_height.h"
#include "core/model/motion_batch.h"
#include "core/model/motion_prior.h"
#include "core/model/sequence_prior.h"
#include "core/train/trainer.h"
#include "core/train/training_loop.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::train {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

constexpr int64_t kEncodeBatch = 64;

// Mean -log p per latent dimension over a latent set, in batches.
double MeanNll(model::SequencePriorImpl& prior, const LatentSet& set) {
  torch::NoGradGuard no_grad;
  double total = 0.0;
  for (int64_t i = 0; i < set.size(); i += 512) {
    const int64_t n = std::min<int64_t>(512, set.size() - i);
    total += prior.NegativeLogLikelihood(set.z.narrow(0, i, n), set.betas.narrow(0, i, n),
                                         set.log_duration.narrow(0, i, n))
                 .sum()
                 .item<double>();
  }
  return total / (static_cast<double>(set.size()) * set.z.size(1) * set.z.size(2));
}

// Mean -log N(z; mean, std^2) per dimension: with mean 0 and std 1 the N(0, I)
// that Sample drew from before; with the training set's per-primitive
// statistics the best model that treats every dimension alone.
double DiagonalGaussianNll(const LatentSet& set, const at::Tensor& mean, const at::Tensor& std) {
  return (0.5 * ((set.z - mean) / std).square() + std.log() + 0.5 * std::log(2.0 * M_PI)).mean().item<double>();
}

}  // namespace

SequencePriorTrainOptions::SequencePriorTrainOptions() {
  windows.min_seconds = 1.0;
  windows.max_seconds = 8.0;
  windows.betas_noise = 0.3;
  windows.random_mirror = true;
}

absl::Status SequencePriorTrainOptions::Validate() const {
  if (output_dir.empty()) return absl::InvalidArgumentError("output_dir: empty");
  if (steps < 1) return absl::InvalidArgumentError("steps: must be >= 1");
  if (batch_size < 1) return absl::InvalidArgumentError("batch_size: must be >= 1");
  if (!(learning_rate > 0) || !(min_learning_rate >= 0) || min_learning_rate > learning_rate) {
    return absl::InvalidArgumentError("learning_rate, min_learning_rate: need 0 <= min <= peak, peak > 0");
  }
  if (warmup_steps < 0) return absl::InvalidArgumentError("warmup_steps: must be >= 0");
  if (!(gradient_clip >= 0)) return absl::InvalidArgumentError("gradient_clip: must be >= 0");
  if (train_windows < batch_size) return absl::InvalidArgumentError("train_windows: must be >= batch_size");
  if (validation_windows < 1) return absl::InvalidArgumentError("validation_windows: must be >= 1");
  if (eval_every < 1 || log_every < 1) return absl::InvalidArgumentError("eval_every, log_every: must be >= 1");
  return windows.Validate();
}

std::string SequencePriorTrainSummary::BriefReport() const {
  return absl::StrFormat(
      "trained steps %d..%d in %s; train NLL %.4f nats/dim; best validation NLL %.4f at step %d (N(0, I): %.4f; "
      "independent Gaussians fitted to the training latents: %.4f); stopped: %s",
      first_step, steps_done, FormatDuration(seconds), final_train_nll, best_validation_nll, best_step,
      gaussian_validation_nll, fitted_gaussian_validation_nll, stop_reason);
}

absl::StatusOr<LatentSet> EncodeWindows(model::MotionPriorImpl& prior, const body::BodyModel& body,
                                        const std::vector<motion::BodyMotion>& clips,
                                        const std::vector<double>& clip_weights, const WindowOptions& windows,
                                        int64_t count, uint64_t seed, const char* label, bool show_progress) {
  if (clips.empty()) return absl::FailedPreconditionError(absl::StrCat(label, ": no clips to draw windows from"));
  WindowSampler sampler(&clips, &body, windows, seed, clip_weights);
  const int64_t num_betas = prior.options.num_betas;
  std::vector<at::Tensor> z, betas, log_duration;
  const auto start = Clock::now();
  return CatchTorchErrors("EncodeWindows", [&]() -> absl::StatusOr<LatentSet> {
    torch::NoGradGuard no_grad;
    for (int64_t done = 0; done < count;) {
      const int64_t n = std::min(kEncodeBatch, count - done);
      std::vector<motion::BodyMotion> batch_windows;
      for (int64_t i = 0; i < n; ++i) {
        MP_ASSIGN_OR_RETURN(motion::BodyMotion w, sampler.Sample());
        batch_windows.push_back(std::move(w));
      }
      std::vector<const motion::BodyMotion*> pointers;
      for (const auto& w : batch_windows) pointers.push_back(&w);
      MP_ASSIGN_OR_RETURN(const model::MotionBatch batch, model::MakeMotionBatch(pointers, num_betas));
      z.push_back(prior.Encode(batch).mu);
      betas.push_back(batch.betas);
      log_duration.push_back(batch.duration.log());
      done += n;
      if (show_progress) {
        const double rate = done / std::max(Seconds(start), 1e-9);
        fprintf(stderr, "\rencoding %s windows %ld/%ld (%.0f/s, ETA %s)   ", label, static_cast<long>(done),
                static_cast<long>(count), rate, FormatDuration((count - done) / rate).c_str());
      }
    }
    if (show_progress) fprintf(stderr, "\n");
    return LatentSet{torch::cat(z), torch::cat(betas), torch::cat(log_duration)};
  });
}

namespace {

// The latents the sequence prior learns: the motion prior's encodings of
// training windows (augmented as in training) and of fixed validation windows
// (not augmented), each set drawn with the dataset weights.
struct LatentSets {
  LatentSet train, validation;
};

absl::StatusOr<LatentSets> EncodeLatentSets(const SequencePriorTrainOptions& options,
                                            const model::LoadedCheckpoint& motion_prior, const motion::Corpus& corpus,
                                            const body::BodyModel& body) {
  model::MotionPriorImpl& encoder = *motion_prior.model.ptr();
  encoder.eval();
  LatentSets sets;
  MP_ASSIGN_OR_RETURN(sets.train,
                      EncodeWindows(encoder, body, corpus.Clips(motion::Split::kTrain),
                                    ClipWeights(corpus, motion::Split::kTrain, options.dataset_weights),
                                    options.windows, options.train_windows, options.seed, "training",
                                    options.show_progress));
  WindowOptions validation_windows = options.windows;
  validation_windows.random_mirror = false;
  validation_windows.betas_noise = 0.0;
  validation_windows.pose_offset_degrees = 0.0;
  validation_windows.max_speed_factor = 1.0;
  MP_ASSIGN_OR_RETURN(sets.validation,
                      EncodeWindows(encoder, body, corpus.Clips(motion::Split::kValidation),
                                    ClipWeights(corpus, motion::Split::kValidation, options.dataset_weights),
                                    validation_windows, options.validation_windows, /*seed=*/12345, "validation",
                                    options.show_progress));
  return sets;
}

// The network, its optimizer and metadata as a run starts: resumed from
// last.ckpt (the options must match) with the best so far from best.ckpt, or
// new, normalized by the training latents' statistics, with a new metrics.csv.
struct SequencePriorRun {
  model::SequencePrior prior{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer;
  model::SequencePriorMetadata metadata;
  int64_t first_step = 0;
  int64_t best_step = 0;
  double best_validation_nll = std::numeric_limits<double>::infinity();
};

absl::StatusOr<SequencePriorRun> StartOrResume(const SequencePriorTrainOptions& options,
                                               const model::SequencePriorOptions& model_options,
                                               const model::LoadedCheckpoint& motion_prior, const LatentSet& train_set,
                                               const std::string& last_path, const std::string& best_path,
                                               const std::string& csv_path) {
  SequencePriorRun run;
  run.prior = model::SequencePrior(model_options);
  run.metadata.options = model_options;
  run.metadata.version = options.version;
  run.metadata.prior_model_version = motion_prior.metadata.model_version;
  run.metadata.prior_step = motion_prior.metadata.step;
  run.metadata.body_model_fingerprint = motion_prior.metadata.body_model_fingerprint;
  run.metadata.notes = options.notes;
  if (!options.resume || !std::filesystem::exists(last_path)) {
    // Per primitive and dimension: the primitives' codes differ in scale.
    const at::Tensor std = train_set.z.std(0);
    run.prior->SetLatentStatistics(train_set.z.mean(0), std.clamp_min(1e-3 * std.mean().item<double>()));
    run.optimizer =
        std::make_unique<torch::optim::Adam>(run.prior->parameters(), torch::optim::AdamOptions(options.learning_rate));
    std::ofstream(csv_path) << "step,seconds,lr,train_nll,val_nll\n";
    return run;
  }
  MP_ASSIGN_OR_RETURN(model::LoadedSequencePrior loaded, model::LoadSequencePrior(last_path, &motion_prior.metadata));
  if (loaded.metadata.options.ToJson() != model_options.ToJson()) {
    return absl::FailedPreconditionError(
        absl::StrCat(last_path, ": was trained with other options; use another output folder"));
  }
  run.prior = loaded.prior;
  run.optimizer =
      std::make_unique<torch::optim::Adam>(run.prior->parameters(), torch::optim::AdamOptions(options.learning_rate));
  MP_RETURN_IF_ERROR(model::LoadSequencePriorOptimizer(last_path, run.optimizer.get()));
  run.first_step = loaded.metadata.step;
  run.metadata.training_seconds = loaded.metadata.training_seconds;
  if (auto best = model::LoadSequencePrior(best_path, &motion_prior.metadata); best.ok()) {
    run.best_validation_nll = best->metadata.validation_nll;
    run.best_step = best->metadata.step;
  }
  if (options.show_progress) {
    fprintf(stderr, "resuming %s at step %ld\n", last_path.c_str(), static_cast<long>(run.first_step));
  }
  return run;
}

// One Adam step on a batch of training latents drawn for `step`; returns the
// batch's NLL per dimension.
absl::StatusOr<double> OptimizeStep(model::SequencePriorImpl& prior, torch::optim::Adam& optimizer,
                                    const LatentSet& train_set, const SequencePriorTrainOptions& options,
                                    int64_t step, int64_t dims, const std::string& last_path) {
  // Each step's batch and dropout are a function of (seed, step): resuming is exact.
  torch::manual_seed(StepSeed(options.seed, step));
  const torch::Tensor index = torch::randint(train_set.size(), {options.batch_size}, torch::kLong);
  SetLearningRate(optimizer, WarmupCosineLearningRate(options.learning_rate, options.min_learning_rate,
                                                      options.warmup_steps, options.steps, step));
  const torch::Tensor nll =
      prior
          .NegativeLogLikelihood(train_set.z.index_select(0, index), train_set.betas.index_select(0, index),
                                 train_set.log_duration.index_select(0, index))
          .mean() /
      dims;
  if (!std::isfinite(nll.item<double>())) {
    return absl::InternalError(absl::StrCat("step ", step, ": the likelihood is not finite; lower the learning "
                                            "rate or resume from ", last_path));
  }
  optimizer.zero_grad();
  nll.backward();
  if (options.gradient_clip > 0) torch::nn::utils::clip_grad_norm_(prior.parameters(), options.gradient_clip);
  optimizer.step();
  return nll.item<double>();
}

void PrintProgress(const SequencePriorTrainOptions& options, const SequencePriorTrainSummary& summary, int64_t step,
                   double elapsed, bool evaluated) {
  const double rate = (step - summary.first_step) / std::max(elapsed, 1e-9);
  const int width = 24, filled = static_cast<int>(width * static_cast<double>(step) / options.steps);
  fprintf(stderr, "\rstep %ld/%ld [%s%s] NLL %.4f nats/dim  best validation %.4f (N(0,I) %.4f)  ETA %s   ",
          static_cast<long>(step), static_cast<long>(options.steps), std::string(filled, '=').c_str(),
          std::string(width - filled, ' ').c_str(), summary.final_train_nll,
          std::isinf(summary.best_validation_nll) ? 0.0 : summary.best_validation_nll, summary.gaussian_validation_nll,
          FormatDuration((options.steps - step) / std::max(rate, 1e-9)).c_str());
  if (evaluated) fprintf(stderr, "\n");
}

}  // namespace

absl::StatusOr<SequencePriorTrainSummary> TrainSequencePrior(const SequencePriorTrainOptions& options,
                                                             const model::SequencePriorOptions& requested,
                                                             const model::LoadedCheckpoint& motion_prior,
                                                             const motion::Corpus& corpus,
                                                             const body::BodyModel& body) {
  MP_RETURN_IF_ERROR(options.Validate());
  if (motion_prior.model.is_empty()) return absl::InvalidArgumentError("motion_prior: no network");
  // m, D and S are the motion prior's, whatever was asked.
  model::SequencePriorOptions model_options = requested;
  model_options.num_primitives = motion_prior.metadata.options.num_primitives;
  model_options.latent_dim = motion_prior.metadata.options.latent_dim;
  model_options.num_betas = motion_prior.metadata.options.num_betas;
  MP_RETURN_IF_ERROR(model_options.Validate());
  std::filesystem::create_directories(options.output_dir);
  const std::string last_path = options.output_dir + "/last.ckpt";
  const std::string best_path = options.output_dir + "/best.ckpt";
  const std::string csv_path = options.output_dir + "/metrics.csv";
  MP_ASSIGN_OR_RETURN(const LatentSets sets, EncodeLatentSets(options, motion_prior, corpus, body));
  // Where the training motions' feet are, for Sample's grounding.
  MP_ASSIGN_OR_RETURN(const double foot_height, model::TypicalFootHeight(model::JointRig::FromBodyModel(body),
                                                                         corpus.Clips(motion::Split::kTrain)));

  return CatchTorchErrors("TrainSequencePrior", [&]() -> absl::StatusOr<SequencePriorTrainSummary> {
    torch::manual_seed(options.seed);
    MP_ASSIGN_OR_RETURN(SequencePriorRun run,
                        StartOrResume(options, model_options, motion_prior, sets.train, last_path, best_path, csv_path));
    model::SequencePriorImpl& prior = *run.prior;
    run.metadata.foot_height = foot_height;
    SequencePriorTrainSummary summary;
    summary.gaussian_validation_nll = DiagonalGaussianNll(sets.validation, torch::zeros({}), torch::ones({}));
    summary.fitted_gaussian_validation_nll =
        DiagonalGaussianNll(sets.validation, sets.train.z.mean(0), sets.train.z.std(0).clamp_min(1e-6));
    summary.first_step = run.first_step;
    summary.best_step = run.best_step;
    summary.best_validation_nll = run.best_validation_nll;
    prior.train();
    auto save = [&](const std::string& path, int64_t step, torch::optim::Optimizer* state) {
      run.metadata.step = step;
      return model::SaveSequencePrior(path, run.prior, run.metadata, state);
    };
    const auto start = Clock::now();
    const double previous_seconds = run.metadata.training_seconds;
    const int64_t dims = model_options.num_primitives * model_options.latent_dim;
    double logged_nll = 0.0;
    int64_t logged_steps = 0;
    int64_t step = run.first_step;
    summary.stop_reason = "reached the step count";
    while (step < options.steps) {
      if (options.should_stop && options.should_stop()) {
        summary.stop_reason = "interrupted";
        break;
      }
      if (options.max_seconds > 0 && Seconds(start) > options.max_seconds) {
        summary.stop_reason = "time budget";
        break;
      }
      MP_ASSIGN_OR_RETURN(const double nll,
                          OptimizeStep(prior, *run.optimizer, sets.train, options, step, dims, last_path));
      ++step;
      logged_nll += nll;
      ++logged_steps;
      const bool evaluate_now = step % options.eval_every == 0 || step == options.steps;
      if (step % options.log_every != 0 && !evaluate_now) continue;
      run.metadata.training_seconds = previous_seconds + Seconds(start);
      double val_nll = std::nan("");
      if (evaluate_now) {
        prior.eval();
        val_nll = MeanNll(prior, sets.validation);
        run.metadata.validation_nll = val_nll;
        if (val_nll < summary.best_validation_nll) {
          summary.best_validation_nll = val_nll;
          summary.best_step = step;
          MP_RETURN_IF_ERROR(save(best_path, step, nullptr));
        }
        prior.train();
        MP_RETURN_IF_ERROR(save(last_path, step, run.optimizer.get()));
      }
      summary.final_train_nll = logged_nll / logged_steps;
      std::ofstream(csv_path, std::ios::app) << absl::StrFormat(
          "%d,%.1f,%.3g,%.5f,%s\n", step, run.metadata.training_seconds, LearningRate(*run.optimizer),
          summary.final_train_nll, std::isnan(val_nll) ? "" : absl::StrFormat("%.5f", val_nll));
      if (options.show_progress) PrintProgress(options, summary, step, Seconds(start), evaluate_now);
      logged_nll = 0.0;
      logged_steps = 0;
    }
    run.metadata.training_seconds = previous_seconds + Seconds(start);
    MP_RETURN_IF_ERROR(save(last_path, step, run.optimizer.get()));
    if (options.show_progress) fprintf(stderr, "\n");
    summary.steps_done = step;
    summary.seconds = Seconds(start);
    return summary;
  });
}

}  // namespace motionprior::train
