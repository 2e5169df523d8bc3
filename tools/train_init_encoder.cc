// motionprior-train-init-encoder: trains the completion's initialization
// encoder (PointNet + transformer) for a trained prior.
//
//   motionprior-train-init-encoder --prior models/prior.ckpt --out runs/init_encoder
//
// Ctrl-C (SIGINT) or SIGTERM stops after the current step and saves last.ckpt;
// the same command resumes from it. best.ckpt holds the weights with the best
// validation MPJPE of the decoded initialization; ship it as
// models/completion_encoder.ckpt.
#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>

#include "core/completion/init_encoder_trainer.h"
#include "core/motion/corpus.h"
#include "core/util/process_setup.h"
#include "tools/support/corpus_inputs.h"
#include "tools/support/program.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-train-init-encoder";

int main(int argc, char** argv) {
  CLI::App app{"Trains the completion's initialization encoder for a trained motion prior."};
  std::string corpus_path = "build/corpus_v2.npz", body_path = "models/open_body.npz", prior_path = "models/prior.ckpt";
  motionprior::completion::InitEncoderTrainOptions options;
  motionprior::completion::InitEncoderOptions encoder;
  int threads = 2;
  app.add_option("--corpus", corpus_path, "corpus file (motionprior-build-corpus)")->capture_default_str();
  app.add_option("--body-model", body_path, "body model of the prior")->capture_default_str();
  app.add_option("--prior", prior_path, "trained prior checkpoint")->capture_default_str();
  app.add_option("--out", options.output_dir, "folder for checkpoints and metrics.csv")->capture_default_str();
  app.add_option("--steps", options.steps, "optimizer steps in total")->capture_default_str();
  app.add_option("--batch", options.batch_size, "sequences per step")->capture_default_str();
  app.add_option("--lr", options.learning_rate, "Adam learning rate")->capture_default_str();
  app.add_option("--min-fps", options.min_fps, "lowest cloud frame rate")->capture_default_str();
  app.add_option("--max-fps", options.max_fps, "highest cloud frame rate")->capture_default_str();
  app.add_option("--max-cloud-frames", options.max_cloud_frames, "clouds per training sequence at most")
      ->capture_default_str();
  app.add_option("--min-points", options.min_points, "fewest points per cloud")->capture_default_str();
  app.add_option("--max-points", options.max_points, "most points per cloud")->capture_default_str();
  app.add_option("--max-noise", options.max_noise, "largest point noise std (metres)")->capture_default_str();
  app.add_option("--eval-every", options.eval_every, "steps between validations")->capture_default_str();
  app.add_option("--validation-windows", options.validation_windows, "validation sequences")->capture_default_str();
  app.add_option("--max-minutes", options.max_minutes, "stop (and save) after this many minutes; 0 = no limit")
      ->capture_default_str();
  app.add_option("--seed", options.seed, "random seed")->capture_default_str();
  app.add_option("--threads", threads, "libtorch threads")->capture_default_str();
  app.add_flag("--no-resume", [&](int64_t) { options.resume = false; }, "start over even if last.ckpt exists");
  app.add_option("--width", encoder.model_dim, "transformer width")->capture_default_str();
  app.add_option("--layers", encoder.num_layers, "transformer layers")->capture_default_str();
  app.add_option("--ff", encoder.feedforward_dim, "transformer feed-forward size")->capture_default_str();
  app.add_option("--point-width", encoder.point_width, "PointNet hidden width")->capture_default_str();
  app.add_option("--points-per-frame", encoder.points_per_frame, "points per frame the PointNet sees")
      ->capture_default_str();
  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
  motionprior::ConfigureProcess(argc, argv, threads, motionprior::WorkerWait::kActive);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  options.should_stop = [] { return g_stop.load(); };

  auto prior = motionprior::model::MotionPriorRuntime::Load({.checkpoint = prior_path, .body_model = body_path});
  if (!prior.ok()) return program::Fail(kProgram, prior.status());
  auto corpus = motionprior::motion::LoadCorpus(corpus_path);
  if (!corpus.ok()) return program::Fail(kProgram, corpus.status());
  if (absl::Status s =
          motionprior::tools::CheckCorpusBodyModel(*corpus, corpus_path, (*prior)->body_model(), body_path);
      !s.ok()) {
    return program::Fail(kProgram, s);
  }
  fprintf(stderr, "prior %s (step %ld); corpus %.1f min train, %.1f min validation\n",
          (*prior)->metadata().model_version.c_str(), static_cast<long>((*prior)->metadata().step),
          corpus->Minutes(motionprior::motion::Split::kTrain), corpus->Minutes(motionprior::motion::Split::kValidation));
  auto summary = motionprior::completion::TrainInitEncoder(
      **prior, corpus->Clips(motionprior::motion::Split::kTrain),
      corpus->Clips(motionprior::motion::Split::kValidation), encoder, options);
  if (!summary.ok()) return program::Fail(kProgram, summary.status());
  fprintf(stderr, "steps %ld-%ld in %.0f s; best validation MPJPE of the initialization %.1f mm\n",
          static_cast<long>(summary->first_step), static_cast<long>(summary->last_step), summary->seconds,
          summary->best_validation_mpjpe_mm);
  return 0;
}
