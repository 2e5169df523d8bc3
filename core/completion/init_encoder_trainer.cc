#include "core/completion/init_encoder_trainer.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/completion/synthetic_clouds.h"
#include "core/model/losses.h"
#include "core/model/motion_batch.h"
#include "core/motion/augment.h"
#include "core/motion/resample.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::completion {
namespace {

using Clock = std::chrono::steady_clock;

// A training or validation example: clouds at a low rate, and the same span of
// the motion at (up to) 100 evenly spaced timestamps for the motion encoder.
// Both share their first and last timestamps, so the two normalized times agree.
struct Example {
  InitEncoderInput input;
  motion::BodyMotion target;
};

constexpr int64_t kTargetFrames = 100;
constexpr double kFacingJitter = M_PI / 8;

class ExampleMaker {
 public:
  ExampleMaker(const std::vector<motion::BodyMotion>* clips, const body::BodyModel* body,
               const InitEncoderTrainOptions& options, int64_t points_per_frame)
      : clips_(clips), body_(body), options_(options), points_per_frame_(points_per_frame) {
    std::vector<double> durations;
    for (const motion::BodyMotion& clip : *clips_) {
      durations.push_back(std::max(clip.duration(), 1e-3));
      const int64_t s = std::min<int64_t>(clip.betas.size(0), body->num_betas());
      const at::Tensor betas = clip.betas.narrow(0, 0, s).to(at::kDouble).unsqueeze(0);
      pelvis_rest_.push_back(body->RestJoints(body->ShapedVertices(betas))[0][0].to(at::kFloat));
    }
    choice_ = std::discrete_distribution<size_t>(durations.begin(), durations.end());
  }

  absl::StatusOr<Example> Make(std::mt19937_64& rng, bool mirror_allowed) {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const size_t c = choice_(rng);
    const motion::BodyMotion& clip = (*clips_)[c];
    const double fps = options_.min_fps + unit(rng) * (options_.max_fps - options_.min_fps);
    double seconds = options_.min_seconds + unit(rng) * (options_.max_seconds - options_.min_seconds);
    seconds = std::min({seconds, (options_.max_cloud_frames - 1) / fps, clip.duration()});
    const int64_t k = std::max<int64_t>(1, static_cast<int64_t>(std::floor(seconds * fps)));
    const double span = std::min(k / fps, clip.duration());
    const double t0 = clip.timestamps[0].item<double>() + unit(rng) * (clip.duration() - span);
    const at::Tensor cloud_times = at::linspace(t0, t0 + span, k + 1, at::kDouble);
    const at::Tensor target_times = at::linspace(t0, t0 + span, kTargetFrames, at::kDouble);
    MP_ASSIGN_OR_RETURN(motion::BodyMotion observed, motion::ResampleAt(clip, cloud_times));
    MP_ASSIGN_OR_RETURN(motion::BodyMotion target, motion::ResampleAt(clip, target_times));
    // Clouds come with any heading; mirrored motion is still human motion.
    const double angle = 2 * M_PI * unit(rng);
    const bool mirror = mirror_allowed && unit(rng) < 0.5;
    for (motion::BodyMotion* m : {&observed, &target}) {
      if (mirror) {
        MP_ASSIGN_OR_RETURN(*m, motion::MirrorLeftRight(*m, pelvis_rest_[c]));
      }
      MP_ASSIGN_OR_RETURN(*m, motion::RotateAboutVertical(*m, angle, pelvis_rest_[c]));
    }
    const double log_low = std::log(static_cast<double>(options_.min_points));
    const double log_high = std::log(static_cast<double>(options_.max_points));
    const int64_t points = static_cast<int64_t>(std::exp(log_low + unit(rng) * (log_high - log_low)));
    geometry::SurfaceSamplingOptions sampling;
    // The PointNet sees `points_per_frame` of the points: a subset of a large
    // cloud is distributed like a small cloud, so only that many are made.
    sampling.points_per_frame = std::min(points, points_per_frame_);
    sampling.noise_std = unit(rng) * options_.max_noise;
    sampling.seed = rng();
    MP_ASSIGN_OR_RETURN(PointCloudSequence clouds, SampleMotionClouds(*body_, observed, sampling));
    // The facing guess is the true heading give or take half the spacing of
    // the guesses tried at inference (init_encoder.h).
    const double heading = model::RootHeading(observed.rotations[0][0].to(at::kFloat)).item<double>();
    const double facing = heading + (2 * unit(rng) - 1) * kFacingJitter;
    Example example;
    example.input = MakeInitEncoderInput(clouds.points, clouds.timestamps, points_per_frame_, rng(), facing);
    example.target = std::move(target);
    return example;
  }

 private:
  const std::vector<motion::BodyMotion>* clips_;
  const body::BodyModel* body_;
  InitEncoderTrainOptions options_;
  int64_t points_per_frame_;
  std::vector<at::Tensor> pelvis_rest_;
  std::discrete_distribution<size_t> choice_;
};

struct Targets {
  torch::Tensor mu, betas, heading, origin;
};

absl::StatusOr<Targets> EncodeTargets(const model::MotionPriorRuntime& prior, const std::vector<Example>& batch) {
  std::vector<const motion::BodyMotion*> motions;
  for (const Example& e : batch) motions.push_back(&e.target);
  MP_ASSIGN_OR_RETURN(std::vector<model::Latents> latents, prior.EncodeBatch(motions));
  std::vector<torch::Tensor> mu, betas, heading, origin;
  for (const model::Latents& l : latents) {
    mu.push_back(l.mu);
    betas.push_back(l.betas);
    heading.push_back(torch::full({}, l.heading, torch::kFloat));
    origin.push_back(l.origin);
  }
  return Targets{torch::stack(mu), torch::stack(betas), torch::stack(heading), torch::stack(origin)};
}

struct LossParts {
  torch::Tensor total, latent, betas, heading, origin;
};

LossParts Loss(const InitEncoderOutput& out, const torch::Tensor& facing, const Targets& t,
               const InitEncoderTrainOptions& o) {
  LossParts l;
  l.latent = (out.mu - t.mu).square().mean();
  l.betas = (out.betas - t.betas).square().mean();
  const torch::Tensor unit = out.residual_vector / out.residual_vector.norm(2, -1, true).clamp_min(1e-6);
  const torch::Tensor residual = t.heading - facing;
  l.heading = (unit - torch::stack({residual.cos(), residual.sin()}, -1)).square().sum(-1).mean();
  l.origin = (out.origin - t.origin).square().sum(-1).mean();
  l.total = l.latent + o.betas_weight * l.betas + o.heading_weight * l.heading + o.origin_weight * l.origin;
  return l;
}

struct Validation {
  double latent_mse = 0.0, mpjpe_mm = 0.0, heading_error_deg = 0.0, origin_error_cm = 0.0;
};

absl::StatusOr<Validation> Validate(InitEncoder& encoder, const model::MotionPriorRuntime& prior,
                                    const std::vector<Example>& examples, int64_t batch_size) {
  torch::NoGradGuard no_grad;
  encoder->eval();
  Validation v;
  double joint_error = 0.0;
  int64_t joint_count = 0;
  for (size_t begin = 0; begin < examples.size(); begin += batch_size) {
    const std::vector<Example> batch(examples.begin() + begin,
                                     examples.begin() + std::min(examples.size(), begin + batch_size));
    std::vector<InitEncoderInput> inputs;
    for (const Example& e : batch) inputs.push_back(e.input);
    const InitEncoderOutput out = encoder->forward(StackInitEncoderInputs(inputs));
    MP_ASSIGN_OR_RETURN(Targets t, EncodeTargets(prior, batch));
    v.latent_mse += (out.mu - t.mu).square().mean().item<double>() * batch.size();
    const torch::Tensor dh = torch::atan2((out.heading - t.heading).sin(), (out.heading - t.heading).cos()).abs();
    v.heading_error_deg += dh.sum().item<double>() * 180.0 / M_PI;
    v.origin_error_cm += (out.origin - t.origin).norm(2, -1).sum().item<double>() * 100.0;
    for (size_t i = 0; i < batch.size(); ++i) {
      model::Latents l;
      l.z = out.mu[i];
      l.mu = l.z;
      l.sigma = torch::ones_like(l.z);
      l.betas = out.betas[i];
      l.duration = batch[i].target.duration();
      l.start_time = batch[i].target.timestamps[0].item<double>();
      l.origin = out.origin[i];
      l.heading = out.heading[i].item<double>();
      MP_ASSIGN_OR_RETURN(model::DecodedMotion decoded, prior.Decode(l, batch[i].target.timestamps, {.joints = true}));
      const motion::BodyMotion& target = batch[i].target;
      const torch::Tensor truth = model::BodyJoints(prior.body_model(), target.betas.to(torch::kFloat).unsqueeze(0),
                                                    target.rotations.to(torch::kFloat).unsqueeze(0),
                                                    target.translation.to(torch::kFloat).unsqueeze(0))[0];
      joint_error += (decoded.joints - truth).norm(2, -1).sum().item<double>();
      joint_count += truth.size(0) * truth.size(1);
    }
  }
  const double n = static_cast<double>(examples.size());
  v.latent_mse /= n;
  v.heading_error_deg /= n;
  v.origin_error_cm /= n;
  v.mpjpe_mm = 1000.0 * joint_error / std::max<int64_t>(joint_count, 1);
  encoder->train();
  return v;
}

// The encoder and its metadata as a run starts: fine-tuned from last.ckpt
// (made for this prior or an earlier snapshot of it; the architecture must
// match), with the best so far from a best.ckpt made for this very prior; or
// new, with a new metrics.csv.
struct InitEncoderRun {
  InitEncoder encoder{nullptr};
  InitEncoderMetadata metadata;
  int64_t first_step = 0;
  double best_mpjpe_mm = std::numeric_limits<double>::infinity();
};

absl::StatusOr<InitEncoderRun> StartOrResume(const model::MotionPriorRuntime& prior, size_t train_clip_count,
                                             const InitEncoderOptions& encoder_options,
                                             const InitEncoderTrainOptions& options, const std::string& last_path,
                                             const std::string& best_path, const std::string& csv_path) {
  const model::CheckpointMetadata& prior_meta = prior.metadata();
  InitEncoderRun run;
  run.metadata.options = encoder_options;
  run.metadata.prior_model_version = prior_meta.model_version;
  run.metadata.prior_step = prior_meta.step;
  run.metadata.body_model_fingerprint = prior_meta.body_model_fingerprint;
  run.metadata.notes = absl::StrCat("point clouds from ", train_clip_count, " training clips; ", options.min_fps, "-",
                                    options.max_fps, " fps; ", options.min_points, "-", options.max_points, " points");
  run.encoder = InitEncoder(encoder_options);
  if (!options.resume || !std::filesystem::exists(last_path)) {
    std::ofstream(csv_path) << "step,seconds,loss,latent,betas,heading,origin,val_latent_mse,val_mpjpe_mm,"
                               "val_heading_deg,val_origin_cm\n";
    return run;
  }
  MP_ASSIGN_OR_RETURN(LoadedInitEncoder loaded, LoadInitEncoder(last_path));
  if (loaded.metadata.options.ToJson() != encoder_options.ToJson()) {
    return absl::FailedPreconditionError(absl::StrCat(last_path, ": has another architecture; use a new --out"));
  }
  {
    torch::NoGradGuard no_grad;
    auto from = loaded.encoder->parameters();
    auto to = run.encoder->parameters();
    for (size_t i = 0; i < to.size(); ++i) to[i].copy_(from[i]);
  }
  run.first_step = loaded.metadata.step;
  run.metadata.training_seconds = loaded.metadata.training_seconds;
  if (std::filesystem::exists(best_path)) {
    auto b = LoadInitEncoder(best_path, &prior_meta);
    if (b.ok()) run.best_mpjpe_mm = b->metadata.validation_mpjpe_mm;
  }
  fprintf(stderr, "resuming %s at step %ld\n", last_path.c_str(), static_cast<long>(run.first_step));
  return run;
}

// `count` examples from `maker`.
absl::StatusOr<std::vector<Example>> MakeExamples(ExampleMaker& maker, std::mt19937_64& rng, int64_t count,
                                                  bool mirror_allowed) {
  std::vector<Example> examples;
  for (int64_t i = 0; i < count; ++i) {
    MP_ASSIGN_OR_RETURN(Example e, maker.Make(rng, mirror_allowed));
    examples.push_back(std::move(e));
  }
  return examples;
}

// One Adam step on a batch: the prior's encodings of the windows are the
// targets of the encoder's guesses from their clouds.
absl::StatusOr<LossParts> OptimizeStep(InitEncoder& encoder, torch::optim::Adam& optimizer,
                                       const model::MotionPriorRuntime& prior, const std::vector<Example>& batch,
                                       const InitEncoderTrainOptions& options) {
  MP_ASSIGN_OR_RETURN(Targets targets, EncodeTargets(prior, batch));
  std::vector<InitEncoderInput> inputs;
  for (const Example& e : batch) inputs.push_back(e.input);
  optimizer.zero_grad();
  const InitEncoderInput stacked = StackInitEncoderInputs(inputs);
  LossParts loss = Loss(encoder->forward(stacked), stacked.facing, targets, options);
  loss.total.backward();
  torch::nn::utils::clip_grad_norm_(encoder->parameters(), 1.0);
  optimizer.step();
  return loss;
}

void PrintProgress(int64_t step, const InitEncoderTrainOptions& options, int64_t first_step, double elapsed,
                   const LossParts& last, double best_mpjpe_mm) {
  const double done = step - first_step;
  const double rate = done * options.batch_size / std::max(elapsed, 1e-9);
  const double eta = (options.steps - step) * options.batch_size / std::max(rate, 1e-9);
  fprintf(stderr,
          "\rstep %ld/%ld loss %.4f (latent %.4f betas %.3f heading %.3f origin %.4f) %.1f win/s ETA %dm%02ds"
          " best %.1f mm   ",
          static_cast<long>(step), static_cast<long>(options.steps), last.total.item<double>(),
          last.latent.item<double>(), last.betas.item<double>(), last.heading.item<double>(),
          last.origin.item<double>(), rate, static_cast<int>(eta) / 60, static_cast<int>(eta) % 60,
          std::isfinite(best_mpjpe_mm) ? best_mpjpe_mm : 0.0);
}

}  // namespace

absl::Status InitEncoderTrainOptions::Validate() const {
  if (steps < 1) return absl::InvalidArgumentError("steps: must be >= 1");
  if (batch_size < 1) return absl::InvalidArgumentError("batch_size: must be >= 1");
  if (!(min_fps > 0 && max_fps >= min_fps)) {
    return absl::InvalidArgumentError("min_fps, max_fps: must satisfy 0 < min <= max");
  }
  if (!(min_points >= 1 && max_points >= min_points)) {
    return absl::InvalidArgumentError("min_points, max_points: must satisfy 1 <= min <= max");
  }
  return absl::OkStatus();
}

absl::StatusOr<InitEncoderTrainSummary> TrainInitEncoder(const model::MotionPriorRuntime& prior,
                                                         const std::vector<motion::BodyMotion>& train_clips,
                                                         const std::vector<motion::BodyMotion>& validation_clips,
                                                         const InitEncoderOptions& encoder_options_in,
                                                         const InitEncoderTrainOptions& options) {
  if (train_clips.empty()) return absl::InvalidArgumentError("no training clips");
  if (validation_clips.empty()) return absl::InvalidArgumentError("no validation clips");
  MP_RETURN_IF_ERROR(options.Validate());
  InitEncoderOptions encoder_options = encoder_options_in;
  const model::CheckpointMetadata& prior_meta = prior.metadata();
  encoder_options.num_primitives = prior_meta.options.num_primitives;
  encoder_options.latent_dim = prior_meta.options.latent_dim;
  encoder_options.num_betas = prior_meta.options.num_betas;
  MP_RETURN_IF_ERROR(encoder_options.Validate());
  std::error_code error;
  std::filesystem::create_directories(options.output_dir, error);
  if (error) return absl::PermissionDeniedError(absl::StrCat(options.output_dir, ": ", error.message()));

  return CatchTorchErrors("TrainInitEncoder", [&]() -> absl::StatusOr<InitEncoderTrainSummary> {
    torch::manual_seed(options.seed);
    const std::string last_path = options.output_dir + "/last.ckpt", best_path = options.output_dir + "/best.ckpt";
    const std::string csv_path = options.output_dir + "/metrics.csv";
    MP_ASSIGN_OR_RETURN(InitEncoderRun run, StartOrResume(prior, train_clips.size(), encoder_options, options,
                                                          last_path, best_path, csv_path));
    InitEncoder& encoder = run.encoder;
    InitEncoderMetadata& metadata = run.metadata;
    InitEncoderTrainSummary summary;
    summary.first_step = run.first_step;
    encoder->train();
    torch::optim::Adam optimizer(encoder->parameters(), torch::optim::AdamOptions(options.learning_rate));

    ExampleMaker train_maker(&train_clips, &prior.body_model(), options, encoder_options.points_per_frame);
    ExampleMaker validation_maker(&validation_clips, &prior.body_model(), options, encoder_options.points_per_frame);
    std::mt19937_64 rng(options.seed + 1000003ull * static_cast<uint64_t>(summary.first_step));
    std::mt19937_64 validation_rng(12345);
    MP_ASSIGN_OR_RETURN(const std::vector<Example> validation,
                        MakeExamples(validation_maker, validation_rng, options.validation_windows, false));

    const Clock::time_point start = Clock::now();
    const double seconds_before = metadata.training_seconds;
    auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - start).count(); };
    std::ofstream csv(csv_path, std::ios::app);
    LossParts last;
    for (int64_t step = summary.first_step + 1; step <= options.steps; ++step) {
      MP_ASSIGN_OR_RETURN(const std::vector<Example> batch, MakeExamples(train_maker, rng, options.batch_size, true));
      MP_ASSIGN_OR_RETURN(last, OptimizeStep(encoder, optimizer, prior, batch, options));
      summary.last_step = step;

      const bool stop_for_time = (options.max_minutes > 0 && elapsed() > 60.0 * options.max_minutes) ||
                                 (options.should_stop && options.should_stop());
      const bool evaluate = step % options.eval_every == 0 || step == options.steps || stop_for_time;
      std::string validation_columns = ",,,";
      if (evaluate) {
        MP_ASSIGN_OR_RETURN(Validation v, Validate(encoder, prior, validation, options.batch_size));
        summary.last_validation_latent_mse = v.latent_mse;
        validation_columns = absl::StrFormat("%.5f,%.2f,%.2f,%.2f", v.latent_mse, v.mpjpe_mm, v.heading_error_deg,
                                             v.origin_error_cm);
        fprintf(stderr, "\nvalidation at step %ld: latent MSE %.4f, MPJPE of the initialization %.1f mm, heading %.1f"
                        " deg, origin %.1f cm\n",
                static_cast<long>(step), v.latent_mse, v.mpjpe_mm, v.heading_error_deg, v.origin_error_cm);
        metadata.validation_latent_mse = v.latent_mse;
        metadata.validation_mpjpe_mm = v.mpjpe_mm;
        metadata.step = step;
        metadata.training_seconds = seconds_before + elapsed();
        if (v.mpjpe_mm < run.best_mpjpe_mm) {
          run.best_mpjpe_mm = v.mpjpe_mm;
          MP_RETURN_IF_ERROR(SaveInitEncoder(best_path, encoder, metadata));
        }
      }
      if (step % options.log_every == 0 || evaluate) {
        PrintProgress(step, options, summary.first_step, elapsed(), last, run.best_mpjpe_mm);
        csv << absl::StrFormat("%d,%.1f,%.5f,%.5f,%.5f,%.5f,%.5f,%s\n", step, seconds_before + elapsed(),
                               last.total.item<double>(), last.latent.item<double>(), last.betas.item<double>(),
                               last.heading.item<double>(), last.origin.item<double>(), validation_columns);
        csv.flush();
      }
      if (step % options.checkpoint_every == 0 || step == options.steps || stop_for_time) {
        metadata.step = step;
        metadata.training_seconds = seconds_before + elapsed();
        MP_RETURN_IF_ERROR(SaveInitEncoder(last_path, encoder, metadata));
      }
      if (stop_for_time) {
        fprintf(stderr, "\nstopping after %.1f minutes\n", elapsed() / 60.0);
        break;
      }
    }
    fprintf(stderr, "\n");
    summary.seconds = elapsed();
    summary.best_validation_mpjpe_mm = std::isfinite(run.best_mpjpe_mm) ? run.best_mpjpe_mm : 0.0;
    return summary;
  });
}

}  // namespace motionprior::completion
