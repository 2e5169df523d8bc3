#include "core/train/trainer.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/model/checkpoint.h"
#include "core/model/device.h"
#include "core/model/motion_batch.h"
#include "core/model/motion_prior.h"
#include "core/train/diagnostics.h"
#include "core/train/evaluation.h"
#include "core/train/training_loop.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::train {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

// Per-axis statistics of the root displacement over sampled training windows
// (as the network sees it: relative to each window's first frame, facing +Z).
// The normalization maps mean -/+ one standard deviation to -1/+1 rather than
// min/max to -1/+1 (METHOD.md's wording): the min/max of a corpus with running
// spans ~30 m, so the decoder's displacement output had a resolution of
// centimetres per 1e-3 units and the first runs learned the root path slowly.
absl::Status FitTranslationRange(model::MotionPriorImpl& prior, WindowSampler& sampler, int64_t windows) {
  std::vector<torch::Tensor> all;
  for (int64_t i = 0; i < windows; ++i) {
    MP_ASSIGN_OR_RETURN(motion::BodyMotion w, sampler.Sample());
    MP_ASSIGN_OR_RETURN(model::MotionBatch b, model::MakeMotionBatch({&w}, prior.options.num_betas));
    all.push_back(b.translation[0]);
  }
  const torch::Tensor frames = torch::cat(all, 0);
  const torch::Tensor mean = frames.mean(0), std = frames.std(0).clamp_min(0.02);
  prior.SetTranslationRange(mean - std, mean + std);
  return absl::OkStatus();
}

// Dropout is a training setting, not part of the architecture: a run resumed
// with another --dropout sets it on every dropout of the loaded network (the
// transformer's residual and feed-forward dropouts and its attention dropout).
void SetDropout(model::MotionPriorImpl& prior, double p) {
  for (const std::shared_ptr<torch::nn::Module>& module : prior.modules()) {
    if (auto* dropout = module->as<torch::nn::Dropout>()) dropout->options.p(p);
    if (auto* attention = module->as<torch::nn::MultiheadAttention>()) attention->options.dropout(p);
  }
  prior.options.dropout = p;
}

struct Metrics {
  double total = 0, rotation = 0, translation = 0, segment = 0, kl = 0, joints = 0;
  int64_t count = 0;
  void Add(const model::LossTerms& t) {
    total += t.total.item<double>();
    rotation += t.rotation.item<double>();
    translation += t.translation.item<double>();
    segment += t.segment.item<double>();
    kl += t.kl.item<double>();
    if (t.joints.defined()) joints += t.joints.item<double>();
    ++count;
  }
  double Mean(double v) const { return count > 0 ? v / count : 0.0; }
};

// The clips a run trains and validates on, with their sampling weights.
struct TrainingSplits {
  std::vector<motion::BodyMotion> train_clips, validation_clips;
  std::vector<double> train_weights, validation_weights;
};

absl::StatusOr<TrainingSplits> SplitsToTrainOn(const motion::Corpus& corpus, const TrainOptions& options) {
  TrainingSplits splits;
  splits.train_clips = corpus.Clips(motion::Split::kTrain);
  splits.validation_clips = corpus.Clips(motion::Split::kValidation);
  splits.train_weights = ClipWeights(corpus, motion::Split::kTrain, options.dataset_weights);
  // The validation windows are drawn with the same weights, so they measure
  // the mixture training optimizes.
  splits.validation_weights = ClipWeights(corpus, motion::Split::kValidation, options.dataset_weights);
  for (const auto* w : {&splits.train_weights, &splits.validation_weights}) {
    if (!w->empty() && *std::max_element(w->begin(), w->end()) <= 0) {
      return absl::InvalidArgumentError("dataset weights leave no clip of a split to sample");
    }
  }
  if (splits.train_clips.empty()) return absl::FailedPreconditionError("the corpus has no training clips");
  if (splits.validation_clips.empty()) return absl::FailedPreconditionError("the corpus has no validation clips");
  return splits;
}

// The step's windows (a function of its seed) as a batch on `device`.
absl::StatusOr<model::MotionBatch> SampleStepBatch(WindowSampler& sampler, uint64_t step_seed, int64_t batch_size,
                                                   int64_t num_betas, const c10::Device& device) {
  MP_ASSIGN_OR_RETURN(const std::vector<motion::BodyMotion> windows, sampler.SampleBatch(step_seed, batch_size));
  std::vector<const motion::BodyMotion*> pointers;
  for (const auto& w : windows) pointers.push_back(&w);
  MP_ASSIGN_OR_RETURN(model::MotionBatch batch, model::MakeMotionBatch(pointers, num_betas));
  if (!device.is_cpu()) batch = model::MotionBatchOn(batch, device);
  return batch;
}

// Where a run keeps its state (TrainOptions::output_dir).
struct RunPaths {
  std::string last, best, csv;
};

// The network, its optimizer and its metadata as a run starts.
struct RunState {
  model::MotionPrior prior{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer;
  model::CheckpointMetadata metadata;
  int64_t first_step = 0;
  int64_t best_step = 0;
  double best_mpjpe_mm = std::numeric_limits<double>::infinity();
};

// Resumed from last.ckpt (the architecture must match; dropout may change),
// with Adam's state and the best so far from best.ckpt beside it; or a new
// network whose displacement range is fitted to the training windows, and a
// new metrics.csv.
absl::StatusOr<RunState> StartOrResume(const TrainOptions& options, const model::MotionPriorOptions& model_options,
                                       const body::BodyModel& body, WindowSampler& sampler, const c10::Device& device,
                                       const RunPaths& paths) {
  RunState run;
  run.prior = model::MotionPrior(model_options);
  run.metadata.model_version = options.model_version;
  run.metadata.options = model_options;
  run.metadata.body_model_name = body.name();
  run.metadata.body_model_fingerprint = body.fingerprint();
  run.metadata.notes = options.notes;
  if (!options.resume || !std::filesystem::exists(paths.last)) {
    MP_RETURN_IF_ERROR(FitTranslationRange(*run.prior, sampler, 512));
    run.prior->to(device);
    run.optimizer =
        std::make_unique<torch::optim::Adam>(run.prior->parameters(), torch::optim::AdamOptions(options.learning_rate));
    std::ofstream(paths.csv) << "step,seconds,lr,loss,rotation,translation,segment,kl,joints,val_mpjpe_mm\n";
    return run;
  }
  MP_ASSIGN_OR_RETURN(model::LoadedCheckpoint loaded, model::LoadCheckpoint(paths.last, body.fingerprint()));
  model::MotionPriorOptions architecture = loaded.metadata.options;
  architecture.dropout = model_options.dropout;
  if (architecture.ToJson() != model_options.ToJson()) {
    return absl::FailedPreconditionError(
        absl::StrCat(paths.last, ": was trained with other model options; use another output folder"));
  }
  run.prior = loaded.model;
  if (loaded.metadata.options.dropout != model_options.dropout) {
    fprintf(stderr, "dropout %.3g -> %.3g from this step on\n", loaded.metadata.options.dropout, model_options.dropout);
    SetDropout(*run.prior, model_options.dropout);
  }
  run.prior->train();
  run.prior->to(device);  // Before the optimizer: its state is loaded onto the parameters' device.
  run.optimizer =
      std::make_unique<torch::optim::Adam>(run.prior->parameters(), torch::optim::AdamOptions(options.learning_rate));
  MP_RETURN_IF_ERROR(model::LoadOptimizerState(paths.last, run.optimizer.get()));
  run.first_step = loaded.metadata.step;
  run.metadata.training_seconds = loaded.metadata.training_seconds;
  if (std::filesystem::exists(paths.best)) {
    auto best_loaded = model::LoadCheckpoint(paths.best, body.fingerprint());
    if (best_loaded.ok() && best_loaded->metadata.validation_mpjpe_mm > 0) {
      run.best_step = best_loaded->metadata.step;
      run.best_mpjpe_mm = best_loaded->metadata.validation_mpjpe_mm;
    }
  }
  fprintf(stderr, "resuming %s at step %ld (lr %.2e)\n", paths.last.c_str(), static_cast<long>(run.first_step),
          LearningRate(*run.optimizer));
  return run;
}

// One optimization step on `batch` at `step`: the encoder (on noisy input
// when asked), z drawn from its posterior, the decoder, the loss terms (the
// 3D joint term once it is on), backward, clipping, Adam.
absl::StatusOr<model::LossTerms> OptimizeStep(model::MotionPriorImpl& prior, torch::optim::Adam& optimizer,
                                              const model::MotionBatch& batch, const TrainOptions& options,
                                              int64_t step, const body::BodyModel& body, const std::string& last_path) {
  model::LossWeights weights = options.loss;
  const bool use_joints = step >= static_cast<int64_t>(options.joints_3d_start * options.steps);
  weights.joints_3d = use_joints ? options.joints_3d_weight : 0.0;
  model::MotionBatch encoder_input = batch;
  if (options.encoder_rotation_noise > 0) {
    encoder_input.rotations = batch.rotations + torch::randn_like(batch.rotations) * options.encoder_rotation_noise;
  }
  const model::EncoderOutput encoded = prior.Encode(encoder_input);
  const torch::Tensor z = encoded.mu + torch::randn_like(encoded.mu) * encoded.log_sigma.exp();
  const model::DecoderOutput decoded =
      prior.Decode(z, batch.betas, batch.duration, batch.tau, options.negligible_blend_weight);
  model::LossTerms terms = model::ComputeLosses(prior, batch, encoded, decoded, weights, use_joints ? &body : nullptr);
  if (!std::isfinite(terms.total.item<double>())) {
    return absl::InternalError(absl::StrCat("loss became non-finite at step ", step,
                                            "; lower the learning rate or resume from ", last_path));
  }
  optimizer.zero_grad();
  terms.total.backward();
  if (options.gradient_clip > 0) torch::nn::utils::clip_grad_norm_(prior.parameters(), options.gradient_clip);
  optimizer.step();
  return terms;
}

// One metrics.csv line: the means since the last line, and the validation
// MPJPE when this step was evaluated (NaN: not).
void AppendMetrics(const std::string& csv_path, int64_t step, double seconds, double learning_rate, const Metrics& m,
                   double val_mpjpe) {
  std::ofstream(csv_path, std::ios::app) << absl::StrFormat(
      "%d,%.1f,%.3g,%.5f,%.5f,%.5f,%.5f,%.3f,%.6f,%s\n", step, seconds, learning_rate, m.Mean(m.total),
      m.Mean(m.rotation), m.Mean(m.translation), m.Mean(m.segment), m.Mean(m.kl), m.Mean(m.joints),
      std::isnan(val_mpjpe) ? "" : absl::StrFormat("%.2f", val_mpjpe));
}

// What the summary says of a run that stopped at `step` after `seconds`.
void FinishSummary(const RunState& run, const RunPaths& paths, int64_t step, double seconds, TrainSummary* summary) {
  summary->steps_done = step;
  summary->seconds = seconds;
  summary->step_ms = 1000.0 * seconds / std::max<int64_t>(1, step - run.first_step);
  summary->best_validation_mpjpe_mm = std::isinf(run.best_mpjpe_mm) ? std::nan("") : run.best_mpjpe_mm;
  summary->best_checkpoint = paths.best;
  summary->last_checkpoint = paths.last;
}

// The progress line on stderr (redrawn; a new line after each evaluation).
void PrintProgress(const TrainOptions& options, int64_t step, int64_t first_step, double elapsed, const Metrics& m,
                   double best_mpjpe_mm, bool evaluated) {
  const double rate = static_cast<double>(step - first_step) / std::max(elapsed, 1e-9);
  const int width = 24;
  const int filled = static_cast<int>(width * static_cast<double>(step) / options.steps);
  fprintf(stderr,
          "\rstep %ld/%ld [%s%s] loss %.4f (rot %.4f trans %.4f seg %.4f kl %.1f) %.1f win/s ETA %s  best %.1f mm   ",
          static_cast<long>(step), static_cast<long>(options.steps), std::string(filled, '=').c_str(),
          std::string(width - filled, ' ').c_str(), m.Mean(m.total), m.Mean(m.rotation), m.Mean(m.translation),
          m.Mean(m.segment), m.Mean(m.kl), rate * options.batch_size,
          FormatDuration((options.steps - step) / std::max(rate, 1e-9)).c_str(),
          std::isinf(best_mpjpe_mm) ? 0.0 : best_mpjpe_mm);
  if (evaluated) fprintf(stderr, "\n");
}

}  // namespace

absl::Status TrainOptions::Validate() const {
  if (steps < 1 || batch_size < 1) return absl::InvalidArgumentError("steps and batch_size must be >= 1");
  if (warmup_steps < 0) return absl::InvalidArgumentError("warmup_steps must be >= 0");
  if (!(negligible_blend_weight >= 0 && negligible_blend_weight < 0.1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("negligible_blend_weight must be in [0, 0.1), got ", negligible_blend_weight));
  }
  for (const auto& [dataset, weight] : dataset_weights) {
    if (!(weight >= 0 && std::isfinite(weight))) {
      return absl::InvalidArgumentError(absl::StrCat("dataset weight of ", dataset, " must be >= 0, got ", weight));
    }
  }
  if (!(learning_rate > 0) || !(min_learning_rate > 0) || !(plateau_factor > 0 && plateau_factor < 1)) {
    return absl::InvalidArgumentError("learning rates must be positive and plateau_factor in (0, 1)");
  }
  if (eval_every < 1 || checkpoint_every < 1 || log_every < 1 || validation_windows < 1) {
    return absl::InvalidArgumentError("eval_every, checkpoint_every, log_every, validation_windows must be >= 1");
  }
  if (!(joints_3d_start >= 0 && joints_3d_start <= 1)) {
    return absl::InvalidArgumentError("joints_3d_start must be in [0, 1]");
  }
  if (!(encoder_rotation_noise >= 0 && encoder_rotation_noise <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("encoder_rotation_noise must be in [0, 1], got ", encoder_rotation_noise));
  }
  if (output_dir.empty()) return absl::InvalidArgumentError("output_dir is required");
  return windows.Validate();
}

absl::StatusOr<std::map<std::string, double>> ParseDatasetWeights(const std::vector<std::string>& entries) {
  std::map<std::string, double> weights;
  for (const std::string& entry : entries) {
    const size_t eq = entry.find('=');
    char* end = nullptr;
    const double weight = eq == std::string::npos ? -1 : std::strtod(entry.c_str() + eq + 1, &end);
    if (eq == std::string::npos || eq == 0 || end == entry.c_str() + eq + 1 || *end != '\0' || !(weight >= 0) ||
        !std::isfinite(weight)) {
      return absl::InvalidArgumentError(absl::StrCat("dataset weight '", entry, "': expected DATASET=W with W >= 0"));
    }
    weights[entry.substr(0, eq)] = weight;
  }
  return weights;
}

std::vector<double> ClipWeights(const motion::Corpus& corpus, motion::Split split,
                                const std::map<std::string, double>& dataset_weights) {
  std::vector<double> weights;
  for (int64_t i : corpus.Indices(split)) {
    const auto it = dataset_weights.find(corpus.info[i].dataset);
    weights.push_back(it == dataset_weights.end() ? 1.0 : it->second);
  }
  return weights;
}

double ScheduledLearningRate(const TrainOptions& options, int64_t step) {
  if (options.schedule == LearningRateSchedule::kPlateau && step >= options.warmup_steps) return options.learning_rate;
  return WarmupCosineLearningRate(options.learning_rate, options.min_learning_rate, options.warmup_steps, options.steps,
                                  step);
}

std::string TrainSummary::BriefReport() const {
  const std::string best =
      std::isnan(best_validation_mpjpe_mm)
          ? std::string("no validation yet")
          : absl::StrFormat("best validation MPJPE %.1f mm at step %d (%s)", best_validation_mpjpe_mm, best_step,
                            best_checkpoint);
  return absl::StrFormat("trained steps %d..%d on %s in %s (%.0f ms/step); final loss %.4f; %s; stopped: %s",
                         first_step, steps_done, device, FormatDuration(seconds), step_ms, final_loss, best,
                         stop_reason);
}

absl::StatusOr<TrainSummary> Train(const TrainOptions& options, const model::MotionPriorOptions& model_options,
                                   const motion::Corpus& corpus, const body::BodyModel& body) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(model_options.Validate());
  MP_ASSIGN_OR_RETURN(const TrainingSplits splits, SplitsToTrainOn(corpus, options));
  std::filesystem::create_directories(options.output_dir);
  const RunPaths paths{options.output_dir + "/last.ckpt", options.output_dir + "/best.ckpt",
                       options.output_dir + "/metrics.csv"};

  MP_ASSIGN_OR_RETURN(const c10::Device device, model::ParseDevice(options.device));
  return CatchTorchErrors("Train", [&]() -> absl::StatusOr<TrainSummary> {
    torch::manual_seed(options.seed);
    WindowSampler sampler(&splits.train_clips, &body, options.windows, options.seed, splits.train_weights);
    MP_ASSIGN_OR_RETURN(RunState run, StartOrResume(options, model_options, body, sampler, device, paths));
    model::MotionPriorImpl& prior = *run.prior;
    torch::optim::Adam& optimizer = *run.optimizer;
    TrainSummary summary;
    summary.device = device.str();
    summary.first_step = run.first_step;
    summary.best_step = run.best_step;

    // Fixed validation windows: same every evaluation, no augmentation.
    MP_ASSIGN_OR_RETURN(const std::vector<motion::BodyMotion> validation_windows,
                        FixedWindows(splits.validation_clips, body, options.windows, options.validation_windows,
                                     /*seed=*/12345, splits.validation_weights));
    auto validate = [&]() -> absl::StatusOr<double> {
      prior.eval();
      MP_ASSIGN_OR_RETURN(const MpjpeSums sums, WindowsMpjpe(prior, body, validation_windows, /*batch_size=*/32));
      prior.train();
      return sums.mpjpe_mm / std::max<int64_t>(1, sums.windows);
    };

    const auto start = Clock::now();
    const double previous_seconds = run.metadata.training_seconds;
    int64_t evaluations_without_gain = 0;
    Metrics window_metrics;
    prior.train();
    int64_t step = run.first_step;
    summary.stop_reason = "reached the step count";
    auto save = [&](const std::string& path, double val_mpjpe, torch::optim::Adam* with_optimizer) -> absl::Status {
      run.metadata.step = step;
      run.metadata.training_seconds = previous_seconds + Seconds(start);
      if (!std::isnan(val_mpjpe)) run.metadata.validation_mpjpe_mm = val_mpjpe;
      return model::SaveCheckpoint(path, run.prior, run.metadata, with_optimizer);
    };
    while (step < options.steps) {
      if (options.should_stop && options.should_stop()) {
        summary.stop_reason = "interrupted";
      } else if (options.max_seconds > 0 && Seconds(start) > options.max_seconds) {
        summary.stop_reason = "time budget spent";
      }
      if (summary.stop_reason != "reached the step count") break;
      // Every step's randomness (windows, augmentation, z noise, dropout) is a
      // function of (seed, step): a run resumed from last.ckpt takes exactly
      // the steps an uninterrupted run would have taken.
      const uint64_t step_seed = StepSeed(options.seed, step);
      torch::manual_seed(step_seed);
      MP_ASSIGN_OR_RETURN(const model::MotionBatch batch,
                          SampleStepBatch(sampler, step_seed, options.batch_size, model_options.num_betas, device));
      if (options.schedule == LearningRateSchedule::kCosine || step <= options.warmup_steps) {
        SetLearningRate(optimizer, ScheduledLearningRate(options, step));
      }
      MP_ASSIGN_OR_RETURN(const model::LossTerms terms,
                          OptimizeStep(prior, optimizer, batch, options, step, body, paths.last));
      ++step;
      window_metrics.Add(terms);
      summary.final_loss = terms.total.item<double>();

      const bool evaluate_now = step % options.eval_every == 0 || step == options.steps;
      double val_mpjpe = std::nan("");
      if (evaluate_now) {
        MP_ASSIGN_OR_RETURN(val_mpjpe, validate());
        if (val_mpjpe < run.best_mpjpe_mm * 0.99) {
          run.best_mpjpe_mm = val_mpjpe;
          summary.best_step = step;
          evaluations_without_gain = 0;
          MP_RETURN_IF_ERROR(save(paths.best, val_mpjpe, nullptr));
        } else if (options.schedule == LearningRateSchedule::kPlateau &&
                   ++evaluations_without_gain >= options.plateau_patience) {
          const double lr = std::max(options.min_learning_rate, LearningRate(optimizer) * options.plateau_factor);
          SetLearningRate(optimizer, lr);
          evaluations_without_gain = 0;
          fprintf(stderr, "\nvalidation MPJPE plateaued: learning rate -> %.2e\n", lr);
        }
      }
      if (step % options.log_every == 0 || evaluate_now) {
        AppendMetrics(paths.csv, step, previous_seconds + Seconds(start), LearningRate(optimizer), window_metrics,
                      val_mpjpe);
        if (options.show_progress) {
          PrintProgress(options, step, run.first_step, Seconds(start), window_metrics, run.best_mpjpe_mm,
                        evaluate_now);
        }
        window_metrics = Metrics();
      }
      if (step % options.checkpoint_every == 0) MP_RETURN_IF_ERROR(save(paths.last, std::nan(""), &optimizer));
    }
    MP_RETURN_IF_ERROR(save(paths.last, std::nan(""), &optimizer));
    if (options.show_progress) fprintf(stderr, "\n");
    FinishSummary(run, paths, step, Seconds(start), &summary);
    return summary;
  });
}

}  // namespace motionprior::train
