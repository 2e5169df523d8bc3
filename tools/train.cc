// motionprior-train: trains the motion prior on a corpus.
//
//   motionprior-train --corpus build/corpus_v2.npz --out runs/default
//   motionprior-train --corpus ... --out runs/m1 --primitives 1 --latent-dim 1024   # ablation
// Ctrl-C (SIGINT) or SIGTERM stops after the current step and saves
// runs/.../last.ckpt; running the same command again resumes from it.
#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/body/body_model.h"
#include "core/model/device.h"
#include "core/motion/corpus.h"
#include "core/train/trainer.h"
#include "core/util/process_setup.h"
#include "tools/support/corpus_inputs.h"
#include "tools/support/program.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-train";

int main(int argc, char** argv) {
  CLI::App app{"Trains the sequence-of-latent-primitives motion prior."};
  std::string corpus_path = "build/corpus_v2.npz", body_path = "models/open_body.npz";
  motionprior::train::TrainOptions options;
  options.output_dir = "runs/default";
  motionprior::model::MotionPriorOptions model;
  int threads = 2;
  double max_minutes = 0;
  app.add_option("--corpus", corpus_path, "corpus file (motionprior-build-corpus)")->capture_default_str();
  app.add_option("--body-model", body_path, "body model the corpus was retargeted to")->capture_default_str();
  app.add_option("--out", options.output_dir, "folder for checkpoints and metrics.csv")->capture_default_str();
  app.add_option("--steps", options.steps, "optimizer steps in total")->capture_default_str();
  app.add_option("--batch", options.batch_size, "windows per step")->capture_default_str();
  app.add_option("--sparse-pairs", options.negligible_blend_weight,
                 "decode only primitive-timestamp pairs with at least this blend weight (0: all pairs)")
      ->capture_default_str();
  app.add_option("--lr", options.learning_rate, "peak Adam learning rate (after the warm-up)")->capture_default_str();
  app.add_option("--min-lr", options.min_learning_rate, "learning rate at the end of the cosine, or the plateau floor")
      ->capture_default_str();
  app.add_option("--warmup", options.warmup_steps, "steps of linear learning-rate warm-up")->capture_default_str();
  const std::map<std::string, motionprior::train::LearningRateSchedule> schedules = {
      {"cosine", motionprior::train::LearningRateSchedule::kCosine},
      {"plateau", motionprior::train::LearningRateSchedule::kPlateau}};
  app.add_option("--schedule", options.schedule, "learning-rate schedule after the warm-up: cosine (to --min-lr at "
                 "--steps) or plateau (x0.1 when validation stalls)")
      ->transform(CLI::CheckedTransformer(schedules, CLI::ignore_case))
      ->capture_default_str();
  std::vector<std::string> dataset_weights;
  app.add_option("--dataset-weight", dataset_weights,
                 "DATASET=W: multiply the sampling probability of that dataset's clips (e.g. ReActIdle=0.25); "
                 "repeatable");
  app.add_option("--frames", options.windows.frames, "frames per training window")->capture_default_str();
  app.add_option("--joints-3d-weight", options.joints_3d_weight, "lambda_3D once enabled")->capture_default_str();
  app.add_option("--translation-weight", options.loss.translation, "weight of the displacement terms, per m^2")
      ->capture_default_str();
  app.add_option("--kl-weight", options.loss.kl, "lambda_KL")->capture_default_str();
  app.add_option("--joints-3d-start", options.joints_3d_start, "fraction of steps before lambda_3D is on")
      ->capture_default_str();
  app.add_option("--speed-factor", options.windows.max_speed_factor,
                 "speed augmentation: play each window at a factor in [1/s, s] (1: off); validation is never augmented")
      ->capture_default_str();
  app.add_option("--encoder-rotation-noise", options.encoder_rotation_noise,
                 "std of Gaussian noise on the rotations (6D) the encoder sees, not on the targets (0: off)")
      ->capture_default_str();
  app.add_option("--betas-noise", options.windows.betas_noise,
                 "std of Gaussian noise added to each window's betas (augmentation)")
      ->capture_default_str();
  app.add_option("--pose-offset-degrees", options.windows.pose_offset_degrees,
                 "posture augmentation: one fixed rotation per joint and window, axis-angle std in degrees (0: off)")
      ->capture_default_str();
  app.add_option("--eval-every", options.eval_every, "steps between validations")->capture_default_str();
  app.add_option("--checkpoint-every", options.checkpoint_every, "steps between checkpoints")->capture_default_str();
  app.add_option("--log-every", options.log_every, "steps between progress/CSV lines")->capture_default_str();
  app.add_option("--seed", options.seed, "random seed")->capture_default_str();
  app.add_option("--max-minutes", max_minutes, "stop (and save) after this many minutes; 0 = no limit")
      ->capture_default_str();
  app.add_option("--threads", threads, "libtorch threads (window sampling runs on them too)")->capture_default_str();
  app.add_option("--device", options.device,
                 "cpu, cuda, cuda:N or auto (a CUDA-enabled libtorch build: tools/gpu/train_on_gpu.sh)")
      ->capture_default_str();
  app.add_flag("--no-resume", [&](int64_t) { options.resume = false; }, "start over even if last.ckpt exists");
  app.add_option("--model-version", options.model_version, "version string stored in checkpoints")
      ->capture_default_str();
  app.add_option("--primitives", model.num_primitives, "m: latent primitives")->capture_default_str();
  app.add_option("--latent-dim", model.latent_dim, "D: size of each primitive's code")->capture_default_str();
  app.add_option("--width", model.model_dim, "transformer width d")->capture_default_str();
  app.add_option("--layers", model.num_layers, "transformer layers")->capture_default_str();
  app.add_option("--heads", model.num_heads, "attention heads")->capture_default_str();
  app.add_option("--ff", model.feedforward_dim, "transformer feed-forward size")->capture_default_str();
  app.add_option("--decoder-width", model.decoder_width, "decoder MLP width")->capture_default_str();
  app.add_option("--decoder-layers", model.decoder_layers, "decoder MLP hidden layers")->capture_default_str();
  app.add_option("--dropout", model.dropout, "transformer dropout")->capture_default_str();
  app.add_flag("--fixed-segmentation", model.fixed_segmentation, "ablation: delta_i = 1/m");
  app.add_flag("!--no-query-time", model.query_time,
               "ablation: query tokens without their segment centre (checkpoints before issue 13)");
  app.add_option("--time-cycles", model.time_max_cycles, "highest frequency of the frames' time encoding, cycles "
                 "per clip")->capture_default_str();
  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
  auto parsed_weights = motionprior::train::ParseDatasetWeights(dataset_weights);
  if (!parsed_weights.ok()) return program::Fail(kProgram, parsed_weights.status());
  options.dataset_weights = *parsed_weights;
  motionprior::ConfigureProcess(argc, argv, threads, motionprior::WorkerWait::kActive);
  // Before minutes of corpus loading: a device this build or machine lacks is refused at once.
  auto device = motionprior::model::ParseDevice(options.device);
  if (!device.ok()) return program::Fail(kProgram, device.status());
  fprintf(stderr, "training on %s\n", device->str().c_str());
  options.max_seconds = max_minutes * 60.0;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  options.should_stop = [] { return g_stop.load(); };

  auto inputs = motionprior::tools::LoadBodyAndCorpus(body_path, corpus_path);
  if (!inputs.ok()) return program::Fail(kProgram, inputs.status());
  const motionprior::body::BodyModel& body = inputs->body;
  const motionprior::motion::Corpus& corpus = inputs->corpus;
  options.notes = "corpus " + corpus_path + "; train " +
                  std::to_string(corpus.Minutes(motionprior::motion::Split::kTrain)) + " min; validation " +
                  std::to_string(corpus.Minutes(motionprior::motion::Split::kValidation)) + " min";
  fprintf(stderr, "corpus: %.1f min train, %.1f min validation; model %s\n",
          corpus.Minutes(motionprior::motion::Split::kTrain), corpus.Minutes(motionprior::motion::Split::kValidation),
          model.ToJson().c_str());
  auto summary = motionprior::train::Train(options, model, corpus, body);
  if (!summary.ok()) return program::Fail(kProgram, summary.status());
  fprintf(stderr, "%s\n", summary->BriefReport().c_str());
  return 0;
}
