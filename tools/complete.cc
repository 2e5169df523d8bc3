// motionprior-complete: motion completion on the user's own point clouds
// (METHOD.md, "Completion"). Clouds in (an .npz, or a folder of .ply / .xyz
// files with timestamps.txt; core/io/point_cloud_files.h), a dense motion
// out at --fps or at --timestamps: BVH in the body model's skeleton, a
// BodyMotion .npz, and/or an OBJ mesh sequence. A progress bar and the
// summary go to stderr.
//
//   motionprior-complete scans/ -o motion.bvh -o motion.npz --obj-dir meshes/ --fps 30
//   motionprior-complete clouds.npz --input-fps 10 --timestamps 0,0.05,0.1 -o out.npz
//   motionprior-complete clouds.npz --method per_frame --pose-prior-corpus build/corpus_v2.npz -o baseline.bvh
//
// Exit codes: 0 success, 2 bad input or failure, 3 file not found.
#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/body/body_model.h"
#include "core/completion/completion.h"
#include "core/completion/per_frame_fit.h"
#include "core/completion/pose_prior.h"
#include "core/io/plain_files.h"
#include "core/io/point_cloud_files.h"
#include "core/model/prior_runtime.h"
#include "core/motion/body_motion_io.h"
#include "core/motion/bvh_export.h"
#include "core/motion/corpus.h"
#include "core/motion/mesh_export.h"
#include "core/util/process_setup.h"
#include "tools/support/program.h"

namespace mc = motionprior::completion;
namespace mm = motionprior::motion;

namespace {

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-complete";

// "[#####.....]  40% optimize 40/100 Chamfer 14.2 mm, 3.1 s left".
std::string ProgressDetail(int64_t iteration, int64_t total, double chamfer_mm, double eta_seconds) {
  return absl::StrFormat("%4d/%-4d Chamfer %7.2f mm, %5.1f s left", iteration, total, chamfer_mm, eta_seconds);
}

mc::PointCloudSequence ToSequence(const std::vector<motionprior::io::PointCloudFrame>& frames) {
  mc::PointCloudSequence clouds;
  for (const auto& frame : frames) {
    clouds.points.push_back(torch::tensor(frame.points_m).reshape({frame.num_points(), 3}));
    clouds.timestamps.push_back(frame.timestamp_s);
  }
  return clouds;
}

// --timestamps when given, else first to last observation at --fps.
absl::StatusOr<at::Tensor> OutputTimestamps(const mc::PointCloudSequence& clouds, const std::vector<double>& given,
                                            double fps) {
  if (!given.empty()) {
    for (size_t i = 0; i < given.size(); ++i) {
      if (!std::isfinite(given[i]) || (i > 0 && !(given[i] > given[i - 1]))) {
        return absl::InvalidArgumentError(absl::StrCat("--timestamps: value ", i, " (", given[i],
                                                       ") is not finite or not after the previous one"));
      }
    }
    return torch::tensor(given, torch::kDouble);
  }
  if (!(fps > 0) || !std::isfinite(fps)) return absl::InvalidArgumentError("--fps must be positive");
  const double t0 = clouds.timestamps.front(), duration = clouds.timestamps.back() - t0;
  const int64_t count = static_cast<int64_t>(std::floor(duration * fps + 1e-6)) + 1;
  std::vector<double> times(count);
  for (int64_t k = 0; k < count; ++k) times[k] = t0 + k / fps;
  return torch::tensor(times, torch::kDouble);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Completes a motion from a sequence of sparse point clouds."};
  std::string input, method = "latent", prior_path = "models/prior.ckpt";
  std::string init_path = "models/completion_encoder.ckpt", body_path = "models/open_body.npz", obj_dir;
  std::string pose_prior_corpus;
  std::vector<std::string> outputs;
  std::vector<double> timestamps;
  double fps = 30.0;
  int threads = 2, every_nth = 1;
  bool quiet = false, per_frame_start = true;
  motionprior::io::PointCloudReadOptions read;
  mc::CompletionOptions latent;
  mc::PerFrameFitOptions per_frame;
  app.add_option("input", input, "an .npz of clouds, or a folder of .ply / .xyz files (+ timestamps.txt)")
      ->required();
  app.add_option("-o,--out", outputs, "output file(s): .bvh, .npz (BodyMotion); repeat for several");
  app.add_option("--obj-dir", obj_dir, "also write one OBJ mesh per output frame into this folder");
  app.add_option("--every-nth", every_nth, "with --obj-dir: write every n-th frame")->capture_default_str();
  app.add_option("--fps", fps, "output frame rate over the observed span")->capture_default_str();
  app.add_option("--timestamps", timestamps, "output timestamps in seconds instead of --fps (comma-separated)")
      ->delimiter(',');
  app.add_option("--input-fps", read.input_fps, "frame rate of inputs that carry no timestamps");
  app.add_option("--method", method, "latent (the motion prior) or per_frame (baseline: per-frame fit + SLERP)")
      ->capture_default_str();
  app.add_option("--prior", prior_path, "motion prior checkpoint")->capture_default_str();
  app.add_option("--init-encoder", init_path, "initialization encoder ('' = start from z = 0)")
      ->capture_default_str();
  app.add_option("--body-model", body_path, "the body model the prior was trained with")->capture_default_str();
  app.add_option("--iterations", latent.max_iterations, "latent optimization: maximum iterations")
      ->capture_default_str();
  app.add_option("--learning-rate", latent.learning_rate, "latent optimization: Adam step")->capture_default_str();
  app.add_option("--prior-weight", latent.prior_weight, "lambda_prior on |z - z_init|^2")->capture_default_str();
  app.add_option("--finalists", latent.finalists,
                 "latent: the facings' starts given a full fit each, the closest to the clouds kept (4: lower error "
                 "in 5 of 6 measured cells for about 2.5x the time, docs/completion.md)")
      ->capture_default_str();
  latent.repair_passes = 1;  // the service's default (completion.default_repair_passes)
  app.add_option("--repair-passes", latent.repair_passes,
                 "latent: segment repairs, each completing the second the fit is worst at on its own and fitting "
                 "the whole again from it, the better kept (docs/completion.md)")
      ->capture_default_str();
  program::AddOnOffFlag(
      app, "per-frame-start", [&per_frame_start](bool on) { per_frame_start = on; },
      "latent: a rough per-frame fit of every cloud gets a full fit of its own beside the best facing's (lower "
      "error in every measured cell, about 2x the time: docs/completion.md; default: on)",
      "latent: the facings' start alone (faster)");
  app.add_option("--fit-iterations", per_frame.iterations, "per_frame: iterations")->capture_default_str();
  app.add_option("--pose-prior-corpus", pose_prior_corpus,
                 "per_frame: fit a Gaussian pose prior to this corpus's training split (e.g. build/corpus_v2.npz)");
  app.add_option("--threads", threads, "libtorch threads")->capture_default_str();
  app.add_flag("-q,--quiet", quiet, "no progress bar");
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  motionprior::ConfigureProcess(argc, argv, threads);
  if (outputs.empty() && obj_dir.empty()) {
    return program::Fail(kProgram, absl::InvalidArgumentError("give -o FILE and/or --obj-dir"));
  }
  for (const std::string& out : outputs) {
    const std::string ext = motionprior::io::Extension(out);
    if (ext != "bvh" && ext != "npz") {
      return program::Fail(
          kProgram, absl::InvalidArgumentError(absl::StrCat("-o ", out, ": the extension must be .bvh or .npz")));
    }
  }
  if (method != "latent" && method != "per_frame") {
    return program::Fail(kProgram, absl::InvalidArgumentError("--method must be latent or per_frame"));
  }
  program::ProgressBar bar;

  auto frames = motionprior::io::ReadPointClouds(input, read);
  if (!frames.ok()) return program::Fail(kProgram, frames.status());
  // ReadPointClouds checked the frames (points, finite numbers, increasing
  // times); Complete and CompletePerFrame check them against their limits.
  const mc::PointCloudSequence clouds = ToSequence(*frames);
  auto times = OutputTimestamps(clouds, timestamps, fps);
  if (!times.ok()) return program::Fail(kProgram, times.status());
  std::fprintf(stderr, "%zu clouds over %.2f s from %s -> %lld output frames\n", clouds.points.size(),
               clouds.timestamps.back() - clouds.timestamps.front(), input.c_str(),
               static_cast<long long>(times->size(0)));

  mm::BodyMotion motion;
  std::unique_ptr<motionprior::model::MotionPriorRuntime> runtime;
  std::optional<motionprior::body::BodyModel> body;
  if (method == "latent") {
    auto loaded = motionprior::model::MotionPriorRuntime::Load({.checkpoint = prior_path, .body_model = body_path});
    if (!loaded.ok()) return program::Fail(kProgram, loaded.status());
    runtime = std::move(*loaded);
    auto completer = mc::MotionCompleter::Load(runtime.get(), init_path);
    if (!completer.ok()) return program::Fail(kProgram, completer.status());
    if (per_frame_start) mc::UsePerFrameStart(&latent);
    if (!quiet) {
      latent.progress = [&](const mc::CompletionProgress& p) {
        bar.Update(p.max_iterations > 0 ? static_cast<double>(p.iteration) / p.max_iterations : 1.0, "optimize",
                   ProgressDetail(p.iteration, p.max_iterations, p.chamfer_mm, p.eta_seconds));
      };
    }
    auto result = (*completer)->Complete(clouds, latent);
    bar.Done();
    if (!result.ok()) return program::Fail(kProgram, result.status());
    std::fprintf(stderr, "%s\n", result->summary.BriefReport().c_str());
    auto decoded = runtime->Decode(result->latents, *times);
    if (!decoded.ok()) return program::Fail(kProgram, decoded.status());
    motion = std::move(decoded->motion);
  } else {
    auto loaded = motionprior::body::BodyModel::Load(body_path);
    if (!loaded.ok()) return program::Fail(kProgram, loaded.status());
    body = std::move(*loaded);
    if (!pose_prior_corpus.empty()) {
      auto corpus = mm::LoadCorpus(pose_prior_corpus);
      if (!corpus.ok()) return program::Fail(kProgram, corpus.status());
      auto prior = mc::FitGaussianPosePrior(corpus->Clips(mm::Split::kTrain));
      if (!prior.ok()) return program::Fail(kProgram, prior.status());
      per_frame.pose_prior = std::move(*prior);
    }
    if (!quiet) {
      per_frame.progress = [&](const mc::PerFrameFitProgress& p) {
        const bool search = p.stage == mc::PerFrameFitProgress::Stage::kHeadingSearch;
        bar.Update(p.max_iterations > 0 ? static_cast<double>(p.iteration) / p.max_iterations : 1.0,
                   search ? "headings" : "fit",
                   ProgressDetail(p.iteration, p.max_iterations, p.chamfer_mm, p.eta_seconds));
        if (p.iteration == p.max_iterations) bar.Done();
      };
    }
    auto completed = mc::CompletePerFrame(*body, clouds, *times, per_frame);
    if (!completed.ok()) return program::Fail(kProgram, completed.status());
    std::fprintf(stderr, "%s\n", completed->summary.BriefReport().c_str());
    motion = std::move(completed->motion);
  }
  const motionprior::body::BodyModel& model = runtime ? runtime->body_model() : *body;
  motion.fps = timestamps.empty() ? fps : 0.0;
  motion.name = input;

  for (const std::string& out : outputs) {
    const absl::Status written = motionprior::io::Extension(out) == "bvh" ? mm::WriteBodyMotionBvh(out, motion, model)
                                                                          : mm::WriteBodyMotionNpz(out, motion);
    if (!written.ok()) return program::Fail(kProgram, written);
    std::fprintf(stderr, "wrote %s\n", out.c_str());
  }
  if (!obj_dir.empty()) {
    mm::MeshSequenceOptions mesh;
    mesh.every_nth = every_nth;
    auto count = mm::WriteMeshSequence(obj_dir, motion, model, mesh);
    if (!count.ok()) return program::Fail(kProgram, count.status());
    std::fprintf(stderr, "wrote %lld meshes to %s\n", static_cast<long long>(*count), obj_dir.c_str());
  }
  return 0;
}
