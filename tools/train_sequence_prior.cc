// motionprior-train-sequence-prior: trains the learned prior over primitive
// sequences that Sample draws from (issue 14) for one motion prior.
//
//   motionprior-train-sequence-prior --prior models/prior.ckpt --out runs/sequence_prior
//   cp runs/sequence_prior/best.ckpt models/sequence_prior.ckpt
// A new motion prior needs a new sequence prior: the server refuses one
// trained for another (version and step are checked). Ctrl-C saves
// last.ckpt; running the same command again resumes from it.
#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <optional>
#include <string>
#include <vector>

#include "core/body/body_model.h"
#include "core/model/checkpoint.h"
#include "core/model/sequence_prior_metadata.h"
#include "core/motion/corpus.h"
#include "core/train/sequence_prior_trainer.h"
#include "core/train/trainer.h"
#include "core/util/process_setup.h"
#include "tools/support/corpus_inputs.h"
#include "tools/support/program.h"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-train-sequence-prior";
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Trains the learned prior over primitive sequences (Sample) for one motion prior."};
  std::string prior_path = "models/prior.ckpt", body_path = "models/open_body.npz",
              corpus_path = "build/corpus_v2.npz";
  motionprior::train::SequencePriorTrainOptions options;
  motionprior::model::SequencePriorOptions model;
  std::vector<std::string> dataset_weights = {"ReActIdle=0.25"};
  int threads = 2;
  double max_minutes = 0;
  app.add_option("--prior", prior_path, "motion prior checkpoint whose latents are modelled")->capture_default_str();
  app.add_option("--body-model", body_path, "body model of the prior and the corpus")->capture_default_str();
  app.add_option("--corpus", corpus_path, "corpus file (motionprior-build-corpus)")->capture_default_str();
  app.add_option("--out", options.output_dir, "folder for best.ckpt, last.ckpt and metrics.csv")->capture_default_str();
  app.add_option("--version", options.version, "version string stored in the checkpoint")->capture_default_str();
  app.add_option("--steps", options.steps, "optimizer steps in total")->capture_default_str();
  app.add_option("--batch", options.batch_size, "latent sequences per step")->capture_default_str();
  app.add_option("--lr", options.learning_rate, "peak Adam learning rate")->capture_default_str();
  app.add_option("--min-lr", options.min_learning_rate, "learning rate at the end of the cosine")->capture_default_str();
  app.add_option("--warmup", options.warmup_steps, "steps of linear warm-up")->capture_default_str();
  app.add_option("--train-windows", options.train_windows, "training windows encoded once")->capture_default_str();
  app.add_option("--validation-windows", options.validation_windows, "held-out windows for the validation NLL")
      ->capture_default_str();
  app.add_option("--min-seconds", options.windows.min_seconds, "shortest window")->capture_default_str();
  app.add_option("--max-seconds", options.windows.max_seconds, "longest window")->capture_default_str();
  app.add_option("--betas-noise", options.windows.betas_noise, "shape noise of the windows (as the prior's training)")
      ->capture_default_str();
  app.add_option("--dataset-weight", dataset_weights, "DATASET=W: sampling weight of a dataset's clips")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--eval-every", options.eval_every, "steps between validations")->capture_default_str();
  app.add_option("--seed", options.seed, "random seed (windows and batches)")->capture_default_str();
  app.add_option("--max-minutes", max_minutes, "stop (and save) after this many minutes; 0 = no limit")
      ->capture_default_str();
  app.add_option("--threads", threads, "libtorch threads")->capture_default_str();
  app.add_flag("--no-resume", [&](int64_t) { options.resume = false; }, "start over even if last.ckpt exists");
  app.add_option("--width", model.model_dim, "transformer width")->capture_default_str();
  app.add_option("--layers", model.num_layers, "transformer layers")->capture_default_str();
  app.add_option("--heads", model.num_heads, "attention heads")->capture_default_str();
  app.add_option("--ff", model.feedforward_dim, "feed-forward size")->capture_default_str();
  app.add_option("--dropout", model.dropout, "transformer dropout")->capture_default_str();
  app.add_option("--components", model.num_components, "mixture components per primitive")->capture_default_str();
  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
  auto weights = motionprior::train::ParseDatasetWeights(dataset_weights);
  if (!weights.ok()) return program::Fail(kProgram, weights.status());
  options.dataset_weights = *weights;
  options.max_seconds = max_minutes * 60.0;
  motionprior::ConfigureProcess(argc, argv, threads, motionprior::WorkerWait::kActive);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  options.should_stop = [] { return g_stop.load(); };

  auto inputs = motionprior::tools::LoadBodyAndCorpus(body_path, corpus_path);
  if (!inputs.ok()) return program::Fail(kProgram, inputs.status());
  const motionprior::body::BodyModel& body = inputs->body;
  const motionprior::motion::Corpus& corpus = inputs->corpus;
  auto prior = motionprior::model::LoadCheckpoint(prior_path, body.fingerprint());
  if (!prior.ok()) return program::Fail(kProgram, prior.status());
  options.notes = "corpus " + corpus_path + "; prior " + prior_path;
  fprintf(stderr, "motion prior %s (step %ld); %ld training and %ld validation windows of %.1f-%.1f s\n",
          prior->metadata.model_version.c_str(), static_cast<long>(prior->metadata.step),
          static_cast<long>(options.train_windows), static_cast<long>(options.validation_windows),
          options.windows.min_seconds, options.windows.max_seconds);
  auto summary = motionprior::train::TrainSequencePrior(options, model, *prior, corpus, body);
  if (!summary.ok()) return program::Fail(kProgram, summary.status());
  fprintf(stderr, "%s\n", summary->BriefReport().c_str());
  return 0;
}
