// Completion speed (issue 7: "completion of a 4 s clip from 1,000 points per
// frame at 10 fps takes <= 10 s wall on this 2-core machine"): wall time of
// MotionCompleter::Complete on one 4 s validation window (41 clouds of 1,000
// noisy points), median of --repeats runs, and the cost of one optimization
// iteration split into its parts as Complete runs them: decode (the prior's
// decoder at the 41 timestamps, with gradient), skin (LBS of 41 x 7,000
// vertices), Chamfer (KD-tree matching + distances) and backward (through all
// three). Also the per-frame baseline (a) on the same clouds.
//
//   build/release/bench/completion_bench [--threads 2] [--repeats 3] [--corpus build/corpus_v2.npz]
#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <tuple>

#include "core/completion/completion.h"
#include "core/completion/completion_evaluation.h"
#include "core/completion/per_frame_fit.h"
#include "core/geometry/chamfer.h"
#include "core/model/motion_batch.h"
#include "core/model/prior_runtime.h"
#include "core/motion/corpus.h"
#include "core/util/process_setup.h"
#include "tools/support/program.h"

namespace mc = motionprior::completion;

namespace {

using Clock = std::chrono::steady_clock;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Median wall seconds of `fn` over `repeats` runs after one warm-up.
double TimeMedian(int repeats, const std::function<void()>& fn) {
  fn();
  std::vector<double> seconds;
  for (int r = 0; r < repeats; ++r) {
    const auto start = Clock::now();
    fn();
    seconds.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  return Median(seconds);
}

}  // namespace

namespace program = motionprior::program;
constexpr char kProgram[] = "completion_bench";

int main(int argc, char** argv) {
  CLI::App app{"Completion wall time and per-iteration cost split."};
  std::string corpus_path = "build/corpus_v2.npz", prior_path = "models/prior.ckpt";
  std::string init_path = "models/completion_encoder.ckpt", body_path = "models/open_body.npz";
  int threads = 2, repeats = 3, split_repeats = 20;
  int64_t points = 1000;
  double fps = 10.0;
  mc::CompletionOptions options;
  bool skip_baseline = false, per_frame_start = false;
  app.add_option("--corpus", corpus_path, "corpus (the window comes from its validation split)")
      ->capture_default_str();
  app.add_option("--prior", prior_path)->capture_default_str();
  app.add_option("--init-encoder", init_path, "'' = z_init 0")->capture_default_str();
  app.add_option("--body-model", body_path)->capture_default_str();
  app.add_option("--threads", threads)->capture_default_str();
  app.add_option("--repeats", repeats, "Complete runs (median)")->capture_default_str();
  app.add_option("--split-repeats", split_repeats, "runs per part of the iteration (median)")->capture_default_str();
  app.add_option("--points", points, "points per frame")->capture_default_str();
  app.add_option("--fps", fps, "input frame rate")->capture_default_str();
  app.add_option("--iterations", options.max_iterations, "Complete: maximum iterations")->capture_default_str();
  app.add_option("--chamfer-vertices", options.chamfer_vertices, "Complete: mesh vertices the Chamfer sees (0: all)")
      ->capture_default_str();
  app.add_option("--starts", options.starts, "Complete: facings given a short fit first")->capture_default_str();
  app.add_flag("--skip-baseline", skip_baseline, "do not time the per-frame fit");
  app.add_flag("--per-frame-start", per_frame_start,
               "Complete: with the service's per-frame start (UsePerFrameStart: every cloud, a full fit of its own)");
  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
  if (per_frame_start) mc::UsePerFrameStart(&options);
  motionprior::ConfigureProcess(argc, argv, threads);

  auto runtime = motionprior::model::MotionPriorRuntime::Load({.checkpoint = prior_path, .body_model = body_path});
  if (!runtime.ok()) return program::Fail(kProgram, runtime.status());
  auto completer = mc::MotionCompleter::Load(runtime->get(), init_path);
  if (!completer.ok()) return program::Fail(kProgram, completer.status());
  const motionprior::body::BodyModel& body = (*runtime)->body_model();
  auto corpus = motionprior::motion::LoadCorpus(corpus_path);
  if (!corpus.ok()) return program::Fail(kProgram, corpus.status());
  mc::CompletionEvaluationOptions window;
  window.num_clips = 1;
  auto clips = mc::SelectEvaluationClips(corpus->Clips(motionprior::motion::Split::kValidation), window);
  if (!clips.ok()) return program::Fail(kProgram, clips.status());
  auto clouds = mc::SampleObservations(body, clips->front(), {points, fps}, window.noise_std, 1);
  if (!clouds.ok()) return program::Fail(kProgram, clouds.status());
  const int64_t frames = static_cast<int64_t>(clouds->points.size());
  std::printf("window %s: %lld clouds x %lld points (%g fps, %g s); %d threads; init encoder %s; load %s\n",
              clips->front().name.c_str(), static_cast<long long>(frames), static_cast<long long>(points), fps,
              window.clip_seconds, threads, (*completer)->has_init_encoder() ? init_path.c_str() : "none",
              program::LoadAverage().c_str());

  // End to end.
  mc::CompletionResult last;
  const double complete_s = TimeMedian(repeats, [&] {
    auto result = (*completer)->Complete(*clouds, options);
    if (!result.ok()) {
      program::Fail(kProgram, result.status());
      std::exit(1);
    }
    last = *result;
  });
  std::printf("Complete (4 s, %lld pts @ %g fps): %.2f s wall, median of %d (target <= 10 s) | %s\n",
              static_cast<long long>(points), fps, complete_s, repeats, last.summary.BriefReport().c_str());

  // One iteration, part by part, as Complete computes it, at the completed
  // latents (so the body sits on the clouds as in the late iterations).
  // A holder sharing the runtime's module (Decode is not const); eval mode, never modified.
  motionprior::model::MotionPrior network = (*runtime)->checkpoint().model;
  const auto& prior = network->options;
  auto chamfer = motionprior::geometry::PointCloudChamfer::Create(clouds->points);
  if (!chamfer.ok()) return program::Fail(kProgram, chamfer.status());
  const double t0 = clouds->timestamps.front(), duration = clouds->timestamps.back() - t0;
  torch::Tensor tau = torch::empty({1, frames});
  for (int64_t f = 0; f < frames; ++f) tau[0][f] = (clouds->timestamps[f] - t0) / duration;
  const torch::Tensor duration_tensor = torch::full({1}, duration);
  const torch::Tensor z = last.latents.z.unsqueeze(0).clone().requires_grad_(true);
  const torch::Tensor betas = last.latents.betas.unsqueeze(0).clone().requires_grad_(true);
  const torch::Tensor heading = torch::full({}, last.latents.heading).requires_grad_(true);
  const torch::Tensor origin = last.latents.origin.clone().requires_grad_(true);
  const int64_t shape_count = std::min<int64_t>(prior.num_betas, body.num_betas());
  torch::Tensor rotations, translation, vertices, loss;
  auto decode = [&] {
    const motionprior::model::DecoderOutput decoded = network->Decode(z, betas, duration_tensor, tau);
    std::tie(rotations, translation) =
        motionprior::model::RotateRootAboutVertical(decoded.rotations[0], decoded.translation[0], heading);
    translation = translation + origin;
  };
  auto skin = [&] {
    vertices = body.Forward(betas.narrow(1, 0, shape_count),
                            motionprior::motion::ModelledToSmplRotations(rotations).unsqueeze(0),
                            translation.unsqueeze(0))
                   .vertices[0];
  };
  auto chosen = mc::ChamferVertexSubset(body, options.chamfer_vertices);  // the vertices Complete's Chamfer sees
  if (!chosen.ok()) return program::Fail(kProgram, chosen.status());
  const torch::Tensor subset = *chosen;
  auto distance = [&] {
    const torch::Tensor seen = subset.defined() ? vertices.index_select(1, subset) : vertices;
    loss = chamfer->Distance(seen).mean() + options.prior_weight * z.pow(2).sum();
  };
  auto iteration = [&] {
    decode();
    skin();
    distance();
    loss.backward();
    for (const torch::Tensor& t : {z, betas, heading, origin}) t.mutable_grad().zero_();
  };
  const double decode_s = TimeMedian(split_repeats, decode);
  const double skin_s = TimeMedian(split_repeats, [&] { skin(); });
  const double chamfer_s = TimeMedian(split_repeats, distance);
  const double total_s = TimeMedian(split_repeats, iteration);
  const double backward_s = std::max(0.0, total_s - decode_s - skin_s - chamfer_s);
  std::printf("one iteration (%lld frames, median of %d): decode %.1f ms, skin %.1f ms, Chamfer %.1f ms, backward "
              "%.1f ms; total %.1f ms\n",
              static_cast<long long>(frames), split_repeats, 1e3 * decode_s, 1e3 * skin_s, 1e3 * chamfer_s,
              1e3 * backward_s, 1e3 * total_s);

  if (!skip_baseline) {
    mc::PerFrameFitOptions fit;
    mc::PerFrameFitSummary summary;
    const double fit_s = TimeMedian(std::max(1, repeats / 2), [&] {
      auto result = mc::FitPerFrame(body, *clouds, fit);
      if (!result.ok()) {
        program::Fail(kProgram, result.status());
        std::exit(1);
      }
      summary = result->summary;
    });
    std::printf("baseline (a) per-frame fit: %.2f s wall | %s\n", fit_s, summary.BriefReport().c_str());
  }
  std::printf("load average at the end: %s\n", program::LoadAverage().c_str());
  return 0;
}
