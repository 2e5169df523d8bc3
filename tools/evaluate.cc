// motionprior-evaluate: MPJPE of trained priors against clip duration on a
// corpus split (the paper's Fig. 4), as CSV, a PNG plot and a Markdown table.
//
//   motionprior-evaluate --checkpoint models/prior.ckpt --corpus build/corpus_v2.npz
//       --csv docs/eval/mpjpe_vs_duration.csv --png docs/images/mpjpe_vs_duration.png
//   motionprior-evaluate --checkpoint a.ckpt --label "m=8" --checkpoint b.ckpt --label "m=1" --markdown table.md
//   motionprior-evaluate --checkpoint models/prior.ckpt --diagnose --markdown docs/eval/diagnostic.md
//       (encoder alone / refined / decoder bound on fixed training and validation windows: diagnostics.h)
#include <CLI/CLI.hpp>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "core/body/body_model.h"
#include "core/model/checkpoint.h"
#include "core/motion/corpus.h"
#include "core/render/plot.h"
#include "core/train/diagnostics.h"
#include "core/train/evaluation.h"
#include "core/train/trainer.h"
#include "core/util/process_setup.h"
#include "tools/support/corpus_inputs.h"
#include "tools/support/program.h"

namespace {

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-evaluate";

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Evaluates trained motion priors: MPJPE (mm) against clip duration."};
  std::vector<std::string> checkpoints, labels;
  std::string corpus_path = "build/corpus_v2.npz", body_path = "models/open_body.npz", split_name = "validation";
  std::string csv_path, png_path, markdown_path;
  motionprior::train::EvaluationOptions options;
  int threads = 2;
  app.add_option("--checkpoint", checkpoints, "checkpoint(s) to evaluate")->required();
  app.add_option("--label", labels, "a label per checkpoint (default: its file name)");
  app.add_option("--corpus", corpus_path, "corpus file")->capture_default_str();
  app.add_option("--body-model", body_path, "body model")->capture_default_str();
  app.add_option("--split", split_name, "train, validation or test")->capture_default_str();
  app.add_option("--durations", options.durations, "window durations in seconds, e.g. 3,4,5")->delimiter(',');
  app.add_option("--fps", options.fps, "frame rate of the evaluated windows")->capture_default_str();
  app.add_option("--encoder-frames", options.max_encoder_frames,
                 "the encoder sees at most this many evenly spaced frames of a window (0: all)")
      ->capture_default_str();
  app.add_option("--windows-per-clip", options.windows_per_clip, "windows per clip and duration")
      ->capture_default_str();
  app.add_option("--csv", csv_path, "write label,seconds,windows,mpjpe_mm rows here");
  app.add_option("--png", png_path, "write a plot of MPJPE against duration here");
  app.add_option("--markdown", markdown_path, "write a Markdown table here");
  app.add_option("--threads", threads, "libtorch threads")->capture_default_str();
  bool diagnose = false;
  int64_t diagnostic_windows = 256;
  std::vector<std::string> diagnostic_splits = {"train", "validation"};
  motionprior::train::DiagnosticOptions diagnostic;
  app.add_flag("--diagnose", diagnose,
               "instead of the duration sweep: MPJPE of the encoder alone, refined, and the decoder's bound on fixed "
               "3-5 s windows of each --diagnose-split");
  app.add_option("--diagnose-windows", diagnostic_windows, "fixed windows per split")->capture_default_str();
  app.add_option("--diagnose-split", diagnostic_splits, "splits to diagnose, e.g. train,validation")
      ->delimiter(',')->capture_default_str();
  app.add_option("--refine", diagnostic.refine_iterations, "refinement budgets (steps) to report, e.g. 10,50")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--bound-iterations", diagnostic.bound_max_iterations,
                 "most refinement steps of the decoder's bound (0: no bound row)")
      ->capture_default_str();
  std::vector<std::string> dataset_weights;
  app.add_option("--dataset-weight", dataset_weights,
                 "DATASET=W: weight of that dataset's clips when drawing the diagnostic's windows (as in training)");
  app.add_option("--refine-lr", diagnostic.refinement.learning_rate, "Adam step of the refinement")
      ->capture_default_str();
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  motionprior::ConfigureProcess(argc, argv, threads, motionprior::WorkerWait::kActive);
  if (!labels.empty() && labels.size() != checkpoints.size()) {
    return program::Fail(kProgram, absl::InvalidArgumentError("give one --label per --checkpoint"));
  }

  auto inputs = motionprior::tools::LoadEvaluationInputs(body_path, corpus_path, split_name);
  if (!inputs.ok()) return program::Fail(kProgram, inputs.status());
  const motionprior::body::BodyModel& body = inputs->body;
  const motionprior::motion::Corpus& corpus = inputs->corpus;
  const motionprior::motion::Split split = inputs->split;
  if (diagnose) {
    auto weights = motionprior::train::ParseDatasetWeights(dataset_weights);
    if (!weights.ok()) return program::Fail(kProgram, weights.status());
    std::string markdown = motionprior::train::DiagnosticSummary::MarkdownHeader();
    std::string csv = "label,split,stage,steps,joint,mpjpe_mm\n";
    for (size_t c = 0; c < checkpoints.size(); ++c) {
      auto loaded = motionprior::model::LoadCheckpoint(checkpoints[c], body.fingerprint());
      if (!loaded.ok()) return program::Fail(kProgram, loaded.status());
      const std::string label = labels.empty() ? checkpoints[c] : labels[c];
      for (const std::string& name : diagnostic_splits) {
        auto diagnosed_split = motionprior::motion::ParseSplit(name);
        if (!diagnosed_split.ok()) return program::Fail(kProgram, diagnosed_split.status());
        if (corpus.Clips(*diagnosed_split).empty()) {
          return program::Fail(kProgram, absl::FailedPreconditionError(absl::StrCat(
                                             corpus_path, " has no ", name, " clips: nothing to diagnose")));
        }
        auto windows =
            motionprior::train::FixedWindows(corpus.Clips(*diagnosed_split), body, {}, diagnostic_windows, /*seed=*/777,
                                             motionprior::train::ClipWeights(corpus, *diagnosed_split, *weights));
        if (!windows.ok()) return program::Fail(kProgram, windows.status());
        fprintf(stderr, "%s: diagnosing %zu %s windows...\n", label.c_str(), windows->size(), name.c_str());
        auto result = motionprior::train::DiagnoseReconstruction(*loaded->model, body, *windows, diagnostic);
        if (!result.ok()) return program::Fail(kProgram, result.status());
        const std::string rows = result->MarkdownRows(absl::StrCat(label, " ", name));
        fprintf(stderr, "%s", rows.c_str());
        markdown += rows;
        for (absl::string_view line : absl::StrSplit(result->CsvRows(name), '\n', absl::SkipEmpty())) {
          absl::StrAppend(&csv, label, ",", line, "\n");
        }
      }
    }
    printf("%s", markdown.c_str());
    if (!csv_path.empty()) std::ofstream(csv_path) << csv;
    if (!markdown_path.empty()) std::ofstream(markdown_path) << markdown;
    return 0;
  }
  const std::vector<motionprior::motion::BodyMotion> clips = corpus.Clips(split);
  if (clips.empty()) {
    // A table of NaNs would look like a result.
    return program::Fail(kProgram, absl::FailedPreconditionError(absl::StrCat(
                                       corpus_path, " has no ", split_name, " clips: nothing to evaluate")));
  }
  fprintf(stderr, "%zu %s clips, %.1f min\n", clips.size(), split_name.c_str(), corpus.Minutes(split));

  std::string csv = "label,seconds,windows,mpjpe_mm,root_relative_mpjpe_mm\n";
  std::string markdown = "| model | params | steps | MPJPE 3-5 s (mm) | root-relative 3-5 s (mm) |";
  for (double d : options.durations) absl::StrAppendFormat(&markdown, " %g s |", d);
  markdown += "\n|---|---|---|---|---|";
  for (size_t i = 0; i < options.durations.size(); ++i) markdown += "---|";
  markdown += "\n";
  std::vector<motionprior::render::PlotSeries> series;
  static const uint8_t kColors[][3] = {{31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {255, 127, 14}, {148, 103, 189}};
  for (size_t c = 0; c < checkpoints.size(); ++c) {
    auto loaded = motionprior::model::LoadCheckpoint(checkpoints[c], body.fingerprint());
    if (!loaded.ok()) return program::Fail(kProgram, loaded.status());
    const std::string label = labels.empty() ? checkpoints[c] : labels[c];
    auto summary = motionprior::train::EvaluateReconstruction(*loaded->model, body, clips, options);
    if (!summary.ok()) return program::Fail(kProgram, summary.status());
    fprintf(stderr, "%s: %s\n", label.c_str(), summary->BriefReport().c_str());
    int64_t params = 0;
    for (const auto& p : loaded->model->parameters()) params += p.numel();
    absl::StrAppendFormat(&markdown, "| %s | %.2f M | %d | %.1f | %.1f |", label, params / 1e6,
                          loaded->metadata.step, summary->mpjpe_3_to_5_mm, summary->root_relative_mpjpe_3_to_5_mm);
    motionprior::render::PlotSeries s;
    s.label = label;
    std::copy(kColors[c % 5], kColors[c % 5] + 3, s.rgb);
    for (const auto& r : summary->per_duration) {
      absl::StrAppendFormat(&csv, "%s,%g,%d,%.3f,%.3f\n", label, r.seconds, r.windows, r.mpjpe_mm,
                            r.root_relative_mpjpe_mm);
      absl::StrAppendFormat(&markdown, " %.1f |", r.mpjpe_mm);
      s.x.push_back(r.seconds);
      s.y.push_back(r.mpjpe_mm);
    }
    markdown += "\n";
    series.push_back(std::move(s));
  }
  printf("%s", markdown.c_str());
  if (!csv_path.empty()) std::ofstream(csv_path) << csv;
  if (!markdown_path.empty()) std::ofstream(markdown_path) << markdown;
  if (!png_path.empty()) {
    motionprior::render::PlotOptions plot;
    plot.title = absl::StrCat("Reconstruction error on the ", split_name, " split");
    plot.x_label = "clip duration (s)";
    plot.y_label = "MPJPE (mm)";
    auto image = motionprior::render::LinePlot(series, plot);
    if (!image.ok()) return program::Fail(kProgram, image.status());
    if (auto s = motionprior::render::WritePng(png_path, *image); !s.ok()) return program::Fail(kProgram, s);
  }
  return 0;
}
