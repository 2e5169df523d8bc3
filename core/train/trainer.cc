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
  const std::vector<motion::BodyMotion> train_clips = corpus.Clips(motion::Split::kTrain);
  const std::vector<double> clip_weights = ClipWeights(corpus, motion::Split::kTrain, options.dataset_weights);
  // The validation windows are drawn with the same weights, so they measure
  // the mixture training optimizes.
  const std::vector<double> validation_weights =
      ClipWeights(corpus, motion::Split::kValidation, options.dataset_weights);
  for (const auto* w : {&clip_weights, &validation_weights}) {
    if (!w->empty() && *std::max_element(w->begin(), w->end()) <= 0) {
      return absl::InvalidArgumentError("dataset weights leave no clip of a split to sample");
    }
  }
  const std::vector<motion::BodyMotion> validation_clips = corpus.Clips(motion::Split::kValidation);
  if (train_clips.empty()) return absl::FailedPreconditionError("the corpus has no training clips");
  if (validation_clips.empty()) return absl::FailedPreconditionError("the corpus has no validation clips");
  std::filesystem::create_directories(options.output_dir);
  const std::string last_path = options.output_dir + "/last.ckpt";
  const std::string best_path = options.output_dir + "/best.ckpt";
  const std::string csv_path = options.output_dir + "/metrics.csv";

  MP_ASSIGN_OR_RETURN(const c10::Device device, model::ParseDevice(options.device));
  return CatchTorchErrors("Train", [&]() -> absl::StatusOr<TrainSummary> {
    torch::manual_seed(options.seed);
    WindowSampler sampler(&train_clips, &body, options.windows, options.seed, clip_weights);
    model::MotionPrior prior(model_options);
    model::CheckpointMetadata metadata;
    metadata.model_version = options.model_version;
    metadata.options = model_options;
    metadata.body_model_name = body.name();
    metadata.body_model_fingerprint = body.fingerprint();
    metadata.notes = options.notes;
    std::unique_ptr<torch::optim::Adam> optimizer_holder;

    TrainSummary summary;
    summary.device = device.str();
    double best = std::numeric_limits<double>::infinity();
    if (options.resume && std::filesystem::exists(last_path)) {
      MP_ASSIGN_OR_RETURN(model::LoadedCheckpoint loaded, model::LoadCheckpoint(last_path, body.fingerprint()));
      model::MotionPriorOptions architecture = loaded.metadata.options;
      architecture.dropout = model_options.dropout;
      if (architecture.ToJson() != model_options.ToJson()) {
        return absl::FailedPreconditionError(
            absl::StrCat(last_path, ": was trained with other model options; use another output folder"));
      }
      prior = loaded.model;
      if (loaded.metadata.options.dropout != model_options.dropout) {
        fprintf(stderr, "dropout %.3g -> %.3g from this step on\n", loaded.metadata.options.dropout,
                model_options.dropout);
        SetDropout(*prior, model_options.dropout);
      }
      prior->train();
      prior->to(device);  // Before the optimizer: its state is loaded onto the parameters' device.
      optimizer_holder = std::make_unique<torch::optim::Adam>(prior->parameters(),
                                                              torch::optim::AdamOptions(options.learning_rate));
      MP_RETURN_IF_ERROR(model::LoadOptimizerState(last_path, optimizer_holder.get()));
      summary.first_step = loaded.metadata.step;
      metadata.training_seconds = loaded.metadata.training_seconds;
      if (std::filesystem::exists(best_path)) {
        auto best_loaded = model::LoadCheckpoint(best_path, body.fingerprint());
        if (best_loaded.ok() && best_loaded->metadata.validation_mpjpe_mm > 0) {
          summary.best_step = best_loaded->metadata.step;
          best = best_loaded->metadata.validation_mpjpe_mm;
        }
      }
      fprintf(stderr, "resuming %s at step %ld (lr %.2e)\n", last_path.c_str(), static_cast<long>(summary.first_step),
              LearningRate(*optimizer_holder));
    } else {
      MP_RETURN_IF_ERROR(FitTranslationRange(*prior, sampler, 512));
      prior->to(device);
      optimizer_holder = std::make_unique<torch::optim::Adam>(prior->parameters(),
                                                              torch::optim::AdamOptions(options.learning_rate));
      std::ofstream(csv_path) << "step,seconds,lr,loss,rotation,translation,segment,kl,joints,val_mpjpe_mm\n";
    }

    torch::optim::Adam& optimizer = *optimizer_holder;
    // Fixed validation windows: same every evaluation, no augmentation.
    MP_ASSIGN_OR_RETURN(const std::vector<motion::BodyMotion> validation_windows,
                        FixedWindows(validation_clips, body, options.windows, options.validation_windows,
                                     /*seed=*/12345, validation_weights));
    auto validate = [&]() -> absl::StatusOr<double> {
      prior->eval();
      MP_ASSIGN_OR_RETURN(const MpjpeSums sums, WindowsMpjpe(*prior, body, validation_windows, /*batch_size=*/32));
      prior->train();
      return sums.mpjpe_mm / std::max<int64_t>(1, sums.windows);
    };

    const auto start = Clock::now();
    const double previous_seconds = metadata.training_seconds;
    int64_t evaluations_without_gain = 0;
    Metrics window_metrics;
    prior->train();
    int64_t step = summary.first_step;
    summary.stop_reason = "reached the step count";
    auto save_last = [&]() -> absl::Status {
      metadata.step = step;
      metadata.training_seconds = previous_seconds + Seconds(start);
      return model::SaveCheckpoint(last_path, prior, metadata, &optimizer);
    };
    while (step < options.steps) {
      if (options.should_stop && options.should_stop()) {
        summary.stop_reason = "interrupted";
        break;
      }
      if (options.max_seconds > 0 && Seconds(start) > options.max_seconds) {
        summary.stop_reason = "time budget spent";
        break;
      }
      // Every step's randomness (windows, augmentation, z noise, dropout) is a
      // function of (seed, step): a run resumed from last.ckpt takes exactly
      // the steps an uninterrupted run would have taken.
      const uint64_t step_seed = StepSeed(options.seed, step);
      torch::manual_seed(step_seed);
      MP_ASSIGN_OR_RETURN(const std::vector<motion::BodyMotion> windows,
                          sampler.SampleBatch(step_seed, options.batch_size));
      std::vector<const motion::BodyMotion*> pointers;
      for (const auto& w : windows) pointers.push_back(&w);
      MP_ASSIGN_OR_RETURN(model::MotionBatch batch, model::MakeMotionBatch(pointers, model_options.num_betas));
      if (!device.is_cpu()) batch = model::MotionBatchOn(batch, device);

      if (options.schedule == LearningRateSchedule::kCosine || step <= options.warmup_steps) {
        SetLearningRate(optimizer, ScheduledLearningRate(options, step));
      }
      model::LossWeights weights = options.loss;
      const bool use_joints = step >= static_cast<int64_t>(options.joints_3d_start * options.steps);
      weights.joints_3d = use_joints ? options.joints_3d_weight : 0.0;
      model::MotionBatch encoder_input = batch;
      if (options.encoder_rotation_noise > 0) {
        encoder_input.rotations =
            batch.rotations + torch::randn_like(batch.rotations) * options.encoder_rotation_noise;
      }
      const model::EncoderOutput encoded = prior->Encode(encoder_input);
      const torch::Tensor z = encoded.mu + torch::randn_like(encoded.mu) * encoded.log_sigma.exp();
      const model::DecoderOutput decoded =
          prior->Decode(z, batch.betas, batch.duration, batch.tau, options.negligible_blend_weight);
      const model::LossTerms terms =
          model::ComputeLosses(*prior, batch, encoded, decoded, weights, use_joints ? &body : nullptr);
      if (!std::isfinite(terms.total.item<double>())) {
        return absl::InternalError(absl::StrCat("loss became non-finite at step ", step,
                                                "; lower the learning rate or resume from ", last_path));
      }
      optimizer.zero_grad();
      terms.total.backward();
      if (options.gradient_clip > 0) torch::nn::utils::clip_grad_norm_(prior->parameters(), options.gradient_clip);
      optimizer.step();
      ++step;
      window_metrics.Add(terms);
      summary.final_loss = terms.total.item<double>();

      const bool evaluate_now = step % options.eval_every == 0 || step == options.steps;
      double val_mpjpe = std::nan("");
      if (evaluate_now) {
        MP_ASSIGN_OR_RETURN(val_mpjpe, validate());
        if (val_mpjpe < best * 0.99) {
          best = val_mpjpe;
          summary.best_step = step;
          evaluations_without_gain = 0;
          metadata.step = step;
          metadata.training_seconds = previous_seconds + Seconds(start);
          metadata.validation_mpjpe_mm = val_mpjpe;
          MP_RETURN_IF_ERROR(model::SaveCheckpoint(best_path, prior, metadata));
        } else if (options.schedule == LearningRateSchedule::kPlateau &&
                   ++evaluations_without_gain >= options.plateau_patience) {
          const double lr = std::max(options.min_learning_rate, LearningRate(optimizer) * options.plateau_factor);
          SetLearningRate(optimizer, lr);
          evaluations_without_gain = 0;
          fprintf(stderr, "\nvalidation MPJPE plateaued: learning rate -> %.2e\n", lr);
        }
      }
      if (step % options.log_every == 0 || evaluate_now) {
        std::ofstream(csv_path, std::ios::app)
            << absl::StrFormat("%d,%.1f,%.3g,%.5f,%.5f,%.5f,%.5f,%.3f,%.6f,%s\n", step,
                               previous_seconds + Seconds(start), LearningRate(optimizer),
                               window_metrics.Mean(window_metrics.total), window_metrics.Mean(window_metrics.rotation),
                               window_metrics.Mean(window_metrics.translation),
                               window_metrics.Mean(window_metrics.segment), window_metrics.Mean(window_metrics.kl),
                               window_metrics.Mean(window_metrics.joints),
                               std::isnan(val_mpjpe) ? "" : absl::StrFormat("%.2f", val_mpjpe));
        if (options.show_progress) {
          const double elapsed = Seconds(start);
          const double done = static_cast<double>(step - summary.first_step);
          const double rate = done / std::max(elapsed, 1e-9);
          const int width = 24;
          const int filled = static_cast<int>(width * static_cast<double>(step) / options.steps);
          fprintf(stderr, "\rstep %ld/%ld [%s%s] loss %.4f (rot %.4f trans %.4f seg %.4f kl %.1f) %.1f win/s ETA %s  best %.1f mm   ",
                  static_cast<long>(step), static_cast<long>(options.steps), std::string(filled, '=').c_str(),
                  std::string(width - filled, ' ').c_str(), window_metrics.Mean(window_metrics.total),
                  window_metrics.Mean(window_metrics.rotation), window_metrics.Mean(window_metrics.translation),
                  window_metrics.Mean(window_metrics.segment), window_metrics.Mean(window_metrics.kl),
                  rate * options.batch_size, FormatDuration((options.steps - step) / std::max(rate, 1e-9)).c_str(),
                  std::isinf(best) ? 0.0 : best);
          if (evaluate_now) fprintf(stderr, "\n");
        }
        window_metrics = Metrics();
      }
      if (step % options.checkpoint_every == 0) MP_RETURN_IF_ERROR(save_last());
    }
    MP_RETURN_IF_ERROR(save_last());
    if (options.show_progress) fprintf(stderr, "\n");
    summary.steps_done = step;
    summary.seconds = Seconds(start);
    summary.step_ms = 1000.0 * summary.seconds / std::max<int64_t>(1, step - summary.first_step);
    summary.best_validation_mpjpe_mm = std::isinf(best) ? std::nan("") : best;
    summary.best_checkpoint = best_path;
    summary.last_checkpoint = last_path;
    return summary;
  });
}

}  // namespace motionprior::train
