// motionprior-evaluate-completion: the paper's Table 1 on this project's data
// (core/completion/completion_evaluation.h): 4 s validation windows, clouds
// of 100 / 1,000 / 10,000 points at 5 and 10 fps, reconstruction at 30 fps,
// mean Chamfer (mm) to the ground-truth mesh, for our latent optimization and
// the baselines (a) per-frame fit + SLERP, (b) a single-latent prior,
// (c) fixed segmentation. Writes Markdown, CSV and a picture.
//
//   motionprior-evaluate-completion --clips 6 --markdown docs/eval/completion_table.md
//       --csv docs/eval/completion.csv --png docs/images/completion_sequence.png
//   motionprior-evaluate-completion --methods ours,per_frame --clips 2 --points 1000 --fps 10
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/body/body_model.h"
#include "core/completion/completion.h"
#include "core/completion/completion_evaluation.h"
#include "core/completion/per_frame_fit.h"
#include "core/completion/pose_prior.h"
#include "core/model/prior_runtime.h"
#include "core/motion/corpus.h"
#include "core/render/png.h"
#include "core/util/process_setup.h"
#include "tools/support/corpus_inputs.h"
#include "tools/support/program.h"

namespace mc = motionprior::completion;
namespace mm = motionprior::model;

namespace {

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-evaluate-completion";

// A prior with its completer, kept alive for the methods that point to them.
struct LoadedPrior {
  std::unique_ptr<mm::MotionPriorRuntime> runtime;
  std::unique_ptr<mc::MotionCompleter> completer;
};

absl::StatusOr<LoadedPrior> LoadPrior(const std::string& checkpoint, const std::string& body_model,
                                      const std::string& init_encoder, const std::string& sequence_prior) {
  LoadedPrior loaded;
  absl::StatusOr<std::unique_ptr<mm::MotionPriorRuntime>> runtime =
      mm::MotionPriorRuntime::Load({.checkpoint = checkpoint, .body_model = body_model});
  if (!runtime.ok()) return runtime.status();
  loaded.runtime = std::move(*runtime);
  if (!sequence_prior.empty()) {
    if (absl::Status s = loaded.runtime->LoadSequencePrior(sequence_prior); !s.ok()) return s;
  }
  absl::StatusOr<std::unique_ptr<mc::MotionCompleter>> completer =
      mc::MotionCompleter::Load(loaded.runtime.get(), init_encoder);
  if (!completer.ok()) return completer.status();
  loaded.completer = std::move(*completer);
  return loaded;
}

std::string PriorLabel(const char* name, const LoadedPrior& prior, const std::string& init_encoder) {
  return absl::StrFormat("%s (m = %d, D = %d%s)", name, prior.runtime->num_primitives(), prior.runtime->latent_dim(),
                         init_encoder.empty() ? ", z_init = 0" : "");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Evaluates motion completion from sparse point clouds (the paper's Table 1)."};
  std::string corpus_path = "build/corpus_v2.npz", body_path = "models/open_body.npz", split_name = "validation";
  std::string prior_path = "models/prior.ckpt", init_path = "models/completion_encoder.ckpt";
  std::string sequence_prior_path = "models/sequence_prior.ckpt";
  std::string single_path = "runs/ablation_m1_d1024/best.ckpt", single_init;
  std::string fixed_path = "runs/ablation_m4_d256_fixed/best.ckpt", fixed_init;
  std::string methods_text = "ours,per_frame,single_latent,fixed_segmentation";
  std::string markdown_path, csv_path, png_path;
  int64_t picture_points = 1000;
  double picture_fps = 5.0;
  int threads = 2;
  mc::CompletionEvaluationOptions options;
  mc::CompletionOptions latent;
  mc::PerFrameFitOptions per_frame;
  int64_t per_frame_start_iterations = 0, per_frame_start_search = mc::PerFrameStartOptions().search_iterations;
  double per_frame_start_prior_weight = 0;
  app.add_option("--corpus", corpus_path, "corpus file")->capture_default_str();
  app.add_option("--body-model", body_path, "body model")->capture_default_str();
  app.add_option("--split", split_name, "train, validation or test")->capture_default_str();
  app.add_option("--methods", methods_text, "comma-separated: ours, per_frame, single_latent, fixed_segmentation, ours_from_per_frame (ours "
                 "started at Encode(per-frame fit)); bounds that look at the truth: reconstruction_bound (Encode -> "
                 "Decode), ours_from_truth (ours started at Encode(truth))")
      ->capture_default_str();
  app.add_option("--prior", prior_path, "our prior")->capture_default_str();
  app.add_option("--init-encoder", init_path, "our initialization encoder ('' = z_init 0)")->capture_default_str();
  app.add_option("--single-latent-prior", single_path, "baseline (b): an m = 1 prior")->capture_default_str();
  app.add_option("--single-latent-init-encoder", single_init, "its initialization encoder ('' = z_init 0)");
  app.add_option("--fixed-segmentation-prior", fixed_path, "baseline (c): a fixed-segmentation prior")
      ->capture_default_str();
  app.add_option("--fixed-segmentation-init-encoder", fixed_init, "its initialization encoder ('' = z_init 0)");
  app.add_option("--clips", options.num_clips, "4 s windows evaluated")->capture_default_str();
  app.add_option("--only-clips", options.only_clips,
                 "evaluate only these of the windows (0-based), each with the clouds it gets in the full run");
  app.add_option("--seed", options.seed, "window choice and point sampling")->capture_default_str();
  app.add_option("--points", options.points_per_frame,
                 "points per frame (columns; each default column gets the full table's clouds)");
  app.add_option("--fps", options.input_fps, "input frame rates (columns)");
  app.add_option("--noise", options.noise_std, "Gaussian noise on the points, metres")->capture_default_str();
  app.add_option("--clip-seconds", options.clip_seconds, "window length")->capture_default_str();
  app.add_option("--iterations", latent.max_iterations, "latent optimization iterations")->capture_default_str();
  app.add_option("--learning-rate", latent.learning_rate, "latent optimization: Adam learning rate")
      ->capture_default_str();
  app.add_option("--prior-weight", latent.prior_weight, "latent optimization: lambda_prior on |z - z_init|^2")
      ->capture_default_str();
  app.add_option("--chamfer-vertices", latent.chamfer_vertices,
                 "latent optimization: mesh vertices the Chamfer sees (0: all)")
      ->capture_default_str();
  app.add_option("--starts", latent.starts, "latent optimization: facings given a short fit first")
      ->capture_default_str();
  app.add_option("--start-iterations", latent.start_iterations, "latent optimization: steps of each start's fit")
      ->capture_default_str();
  app.add_option("--finalists", latent.finalists,
                 "latent optimization: full fits from this many of the best starts, the best kept")
      ->capture_default_str();
  app.add_option("--plausibility-weight", latent.plausibility_weight,
                 "latent optimization: the full fits compared by Chamfer (mm) + this x the sequence prior's -log p(z) "
                 "per latent dimension (0: by Chamfer alone)")
      ->capture_default_str();
  app.add_option("--repair-passes", latent.repair_passes,
                 "latent optimization: segment repairs, each completing the worst-fitted stretch on its own and "
                 "fitting again from the spliced motion (0: none)")
      ->capture_default_str();
  app.add_option("--repair-window", latent.repair_window_seconds, "segment repair: the stretch's length, seconds")
      ->capture_default_str();
  app.add_option("--repair-margin", latent.repair_margin_seconds,
                 "segment repair: clouds either side of the stretch its completion also sees, seconds")
      ->capture_default_str();
  app.add_option("--sequence-prior", sequence_prior_path, "with --plausibility-weight: our prior's sequence prior")
      ->capture_default_str();
  app.add_option("--per-frame-start", per_frame_start_iterations,
                 "latent optimization: a per-frame fit of the start frames, this many iterations, joins the starts "
                 "(0: off)")
      ->capture_default_str();
  app.add_flag("--per-frame-finalist", latent.per_frame_finalist,
              "latent optimization: the per-frame start fits every cloud and gets a full fit of its own");
  app.add_option("--per-frame-start-search", per_frame_start_search,
                 "latent optimization: heading-search steps of that fit")
      ->capture_default_str();
  app.add_option("--per-frame-start-pose-prior-weight", per_frame_start_prior_weight,
                 "latent optimization: that fit's weight of the corpus's Gaussian pose prior (0: none)")
      ->capture_default_str();
  app.add_option("--fit-iterations", per_frame.iterations, "per-frame fit iterations (baseline a)")
      ->capture_default_str();
  app.add_option("--fit-headings", per_frame.heading_candidates, "per-frame fit: yaw candidates per frame")
      ->capture_default_str();
  app.add_option("--fit-search-iterations", per_frame.search_iterations,
                 "per-frame fit: steps of each yaw candidate in the heading search")
      ->capture_default_str();
  app.add_option("--fit-pose-prior-weight", per_frame.pose_prior_weight,
                 "per-frame fit: weight of the Gaussian pose prior (fitted to the corpus's training split)")
      ->capture_default_str();
  app.add_option("--markdown", markdown_path, "write the tables here");
  app.add_option("--csv", csv_path, "write one row per run here");
  app.add_option("--png", png_path, "write a picture of one completed sequence here");
  app.add_option("--picture-clip", options.keep_clip, "which evaluated window the picture shows")
      ->capture_default_str();
  app.add_option("--picture-points", picture_points, "the picture's cell: points per frame")->capture_default_str();
  app.add_option("--picture-fps", picture_fps, "the picture's cell: input fps")->capture_default_str();
  app.add_option("--threads", threads, "libtorch threads")->capture_default_str();
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  motionprior::ConfigureProcess(argc, argv, threads, motionprior::WorkerWait::kActive);
  if (!png_path.empty()) options.keep_cell = mc::ObservationCell{picture_points, picture_fps};
  if (absl::Status s = options.Validate(); !s.ok()) return program::Fail(kProgram, s);
  if (absl::Status s = per_frame.Validate(); !s.ok()) return program::Fail(kProgram, s);
  const std::string load_before = program::LoadAverage();

  auto inputs = motionprior::tools::LoadEvaluationInputs(body_path, corpus_path, split_name);
  if (!inputs.ok()) return program::Fail(kProgram, inputs.status());
  const motionprior::body::BodyModel& body = inputs->body;
  const motionprior::motion::Corpus& corpus = inputs->corpus;
  const motionprior::motion::Split split = inputs->split;
  auto clips = mc::SelectEvaluationClips(corpus.Clips(split), options);
  if (!clips.ok()) return program::Fail(kProgram, clips.status());

  // Baseline (a)'s stand-in for VPoser: a Gaussian over the training split's
  // poses, fitted only when a method fits poses per frame.
  const bool fits_per_frame = per_frame_start_iterations > 0 ||
                              absl::StrContains(absl::StrCat(",", methods_text, ","), ",per_frame,") ||
                              absl::StrContains(methods_text, "ours_from_per_frame");
  if (fits_per_frame) {
    auto pose_prior = mc::FitGaussianPosePrior(corpus.Clips(motionprior::motion::Split::kTrain));
    if (!pose_prior.ok()) {
      return program::Fail(kProgram, absl::Status(pose_prior.status().code(),
                                                  absl::StrCat("the per-frame fit (per_frame, ours_from_per_frame, "
                                                               "--per-frame-start) needs a pose prior fitted "
                                                               "to the corpus's training split: ",
                                                               pose_prior.status().message())));
    }
    per_frame.pose_prior = *pose_prior;
  }
  if (per_frame_start_iterations > 0) {
    mc::PerFrameFitOptions start = mc::PerFrameStartOptions();
    start.iterations = per_frame_start_iterations;
    start.search_iterations = per_frame_start_search;
    start.pose_prior = per_frame.pose_prior;
    start.pose_prior_weight = per_frame_start_prior_weight;
    latent.per_frame_start = start;
  }

  // The methods, in the table's order.
  // Each prior (with its encoder) is loaded once, however many methods use it;
  // the methods keep pointers to what the map owns.
  std::map<std::pair<std::string, std::string>, LoadedPrior> priors;
  std::vector<mc::CompletionMethod> methods;
  std::string per_frame_label;
  for (absl::string_view name : absl::StrSplit(methods_text, ',', absl::SkipEmpty())) {
    if (name == "per_frame") {
      per_frame_label = "(a) per-frame fit + SLERP";
      methods.push_back(mc::PerFrameFitMethod(per_frame_label, &body, per_frame));
      continue;
    }
    const std::string* path = nullptr;
    const std::string* init = nullptr;
    const char* label = nullptr;
    if (name == "ours") path = &prior_path, init = &init_path, label = "ours";
    if (name == "single_latent") path = &single_path, init = &single_init, label = "(b) single latent";
    if (name == "fixed_segmentation") path = &fixed_path, init = &fixed_init, label = "(c) fixed segmentation";
    const bool with_our_prior =
        name == "reconstruction_bound" || name == "ours_from_truth" || name == "ours_from_per_frame";
    if (with_our_prior) path = &prior_path, init = &init_path;
    if (path == nullptr)
      return program::Fail(kProgram,
                           absl::InvalidArgumentError(absl::StrCat("--methods: unknown method '", name, "'")));
    auto [entry, inserted] = priors.try_emplace({*path, *init});
    if (inserted) {
      const bool judged = latent.plausibility_weight > 0 && path == &prior_path;
      absl::StatusOr<LoadedPrior> prior = LoadPrior(*path, body_path, *init, judged ? sequence_prior_path : "");
      if (!prior.ok()) return program::Fail(kProgram, prior.status());
      entry->second = std::move(*prior);
    }
    const LoadedPrior& loaded = entry->second;
    const mm::MotionPriorRuntime* runtime = loaded.runtime.get();
    // Only our prior comes with a sequence prior: the baselines' fits are
    // compared by their Chamfer alone.
    mc::CompletionOptions options = latent;
    if (!runtime->has_sequence_prior()) options.plausibility_weight = 0;
    if (name == "reconstruction_bound") {
      methods.push_back(mc::PriorReconstructionBound("bound: our prior's Encode(truth) -> Decode", runtime));
    } else if (name == "ours_from_per_frame") {
      methods.push_back(mc::LatentOptimizationFromPerFrameFitMethod(
          "ours started at Encode(per-frame fit)", &body, per_frame, loaded.completer.get(), runtime, options));
    } else if (name == "ours_from_truth") {
      methods.push_back(mc::LatentOptimizationFromTruthBound("bound: ours started at Encode(truth)",
                                                             loaded.completer.get(), runtime, options));
    } else {
      methods.push_back(
          mc::LatentOptimizationMethod(PriorLabel(label, loaded, *init), loaded.completer.get(), runtime, options));
    }
  }
  if (methods.empty()) return program::Fail(kProgram, absl::InvalidArgumentError("--methods: none given"));

  const size_t cells = options.Cells().size();
  std::fprintf(stderr, "%zu windows of %g s from %s (%zu clips), %zu cells x %zu methods = %zu runs; load %s\n",
               clips->size(), options.clip_seconds, split_name.c_str(), corpus.Clips(split).size(), cells,
               methods.size(), (options.only_clips.empty() ? clips->size() : options.only_clips.size()) * cells * methods.size(),
               load_before.c_str());
  const auto start = std::chrono::steady_clock::now();
  options.progress = [&](const mc::ObservationRun& run) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double eta = elapsed / run.runs_done * (run.runs_total - run.runs_done);
    absl::FPrintF(stderr, "[%3d/%d] clip %d %-18s %-40s %7.2f mm %6.1f s | elapsed %.0f s, estimated %.0f s more\n",
                  run.runs_done, run.runs_total, run.clip, run.cell.Label(), run.method, run.chamfer_mm, run.seconds,
                  elapsed, eta);
  };
  absl::StatusOr<mc::CompletionEvaluationSummary> summary = mc::EvaluateCompletion(body, *clips, methods, options);
  if (!summary.ok()) return program::Fail(kProgram, summary.status());

  // The header says how every method ran: the table is read without the command line.
  std::string latent_text =
      absl::StrFormat("latent optimization %d iterations from the best of %d facings (%d finalists)",
                      latent.max_iterations, latent.starts, latent.finalists);
  if (latent.per_frame_start) {
    absl::StrAppendFormat(&latent_text,
                          " and the per-frame start (%d iterations, %d-step heading search, pose prior weight %g, %s)",
                          latent.per_frame_start->iterations, latent.per_frame_start->search_iterations,
                          latent.per_frame_start->pose_prior_weight,
                          latent.per_frame_finalist ? "every cloud, a full fit of its own" : "the start frames");
  }
  if (latent.repair_passes > 0) {
    absl::StrAppendFormat(&latent_text, ", up to %d segment repairs (%g s stretches, %g s margins)",
                          latent.repair_passes, latent.repair_window_seconds, latent.repair_margin_seconds);
  }
  if (latent.plausibility_weight > 0) {
    absl::StrAppendFormat(&latent_text, ", our fits compared by Chamfer + %g x the sequence prior's -log p(z) per "
                          "dimension", latent.plausibility_weight);
  }
  std::string markdown = absl::StrFormat(
      "Completion on the %s split: %d windows of %g s (seed %d), points with %g mm Gaussian noise, reconstruction "
      "at %g fps; %s; per-frame fit %d iterations with %d headings and a Gaussian pose prior (weight %g, %d "
      "training frames); %d threads; load average %s at the start, %s at the end; %.0f s in all.\n\nWindows: %s\n\n",
      split_name, clips->size(), options.clip_seconds, options.seed, options.noise_std * 1000, options.output_fps,
      latent_text, per_frame.iterations, per_frame.heading_candidates, per_frame.pose_prior_weight,
      per_frame.pose_prior.frames, threads, load_before, program::LoadAverage(), summary->seconds,
      absl::StrJoin(summary->clip_names, ", "));
  if (!priors.empty()) {
    // Which weights made the numbers: tables of different ships sit side by side in docs/eval.
    std::vector<std::string> used;
    for (const auto& [paths, loaded] : priors) {
      const auto& metadata = loaded.runtime->metadata();
      used.push_back(absl::StrFormat("%s (%s, step %d) with %s", paths.first, metadata.model_version, metadata.step,
                                     paths.second.empty() ? "no initialization encoder" : paths.second));
    }
    markdown += absl::StrCat("Priors: ", absl::StrJoin(used, "; "), "\n\n");
  }
  markdown += summary->MarkdownTables(per_frame_label);
  std::printf("%s", markdown.c_str());
  if (!markdown_path.empty()) std::ofstream(markdown_path) << markdown;
  if (!csv_path.empty()) std::ofstream(csv_path) << summary->Csv();
  if (!png_path.empty()) {
    if (!summary->kept) {
      return program::Fail(kProgram, absl::InvalidArgumentError("--png: the picture's cell is not among the columns"));
    }
    absl::StatusOr<motionprior::render::Image> image = mc::RenderCompletionFigure(body, *summary->kept, {});
    if (!image.ok()) return program::Fail(kProgram, image.status());
    if (absl::Status s = motionprior::render::WritePng(png_path, *image); !s.ok()) return program::Fail(kProgram, s);
    std::fprintf(stderr, "wrote %s (rows: cloud, truth, %s)\n", png_path.c_str(),
                 absl::StrJoin(summary->kept->methods, ", ").c_str());
  }
  return 0;
}
