#include "core/completion/completion_evaluation.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "absl/algorithm/container.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "core/completion/synthetic_clouds.h"
#include "core/geometry/chamfer.h"
#include "core/model/motion_batch.h"
#include "core/motion/resample.h"
#include "core/render/rasterizer.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::completion {
namespace {

using Clock = std::chrono::steady_clock;

// SplitMix64: well-mixed seeds for (seed, clip, cell) so that neighbouring
// indices do not give correlated samples.
uint64_t MixSeed(uint64_t seed, uint64_t a, uint64_t b) {
  uint64_t x = seed ^ (a * 0x9E3779B97F4A7C15ull) ^ (b * 0xC2B2AE3D27D4EB4Full);
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

bool SameCell(const ObservationCell& a, const ObservationCell& b) {
  return a.points_per_frame == b.points_per_frame && std::abs(a.input_fps - b.input_fps) < 1e-9;
}

// Fraction of frames whose root headings differ by more than 90 degrees.
double WrongFacingFraction(const motion::BodyMotion& result, const motion::BodyMotion& truth) {
  const torch::Tensor a = model::RootHeading(result.rotations.select(1, 0).to(torch::kDouble));
  const torch::Tensor b = model::RootHeading(truth.rotations.select(1, 0).to(torch::kDouble));
  const torch::Tensor difference = torch::remainder(a - b + M_PI, 2 * M_PI) - M_PI;
  return (difference.abs() > M_PI / 2).to(torch::kDouble).mean().item<double>();
}

double Mean(const std::vector<double>& values) {
  if (values.empty()) return std::nan("");
  double sum = 0;
  for (double v : values) sum += v;
  return sum / values.size();
}

}  // namespace

std::string ObservationCell::Label() const { return absl::StrFormat("%d pts @ %g fps", points_per_frame, input_fps); }

namespace {

absl::StatusOr<MethodOutput> CompleteAndDecode(const MotionCompleter& completer, const model::MotionPriorRuntime& runtime,
                                               const PointCloudSequence& clouds, const at::Tensor& timestamps,
                                               const CompletionOptions& options) {
  MP_ASSIGN_OR_RETURN(CompletionResult result, completer.Complete(clouds, options));
  MP_ASSIGN_OR_RETURN(model::DecodedMotion decoded, runtime.Decode(result.latents, timestamps));
  MethodOutput out;
  out.motion = std::move(decoded.motion);
  out.report = result.summary.BriefReport();
  return out;
}

}  // namespace

CompletionMethod PerFrameFitMethod(std::string label, const body::BodyModel* body, PerFrameFitOptions options) {
  CompletionMethod method;
  method.label = std::move(label);
  method.complete = [body, options](const PointCloudSequence& clouds, const at::Tensor& timestamps,
                                    const motion::BodyMotion&) -> absl::StatusOr<MethodOutput> {
    MP_ASSIGN_OR_RETURN(PerFrameFitResult completed, CompletePerFrame(*body, clouds, timestamps, options));
    MethodOutput out;
    out.motion = std::move(completed.motion);
    out.report = completed.summary.BriefReport();
    return out;
  };
  return method;
}

CompletionMethod LatentOptimizationMethod(std::string label, const MotionCompleter* completer,
                                          const model::MotionPriorRuntime* runtime, CompletionOptions options) {
  CompletionMethod method;
  method.label = std::move(label);
  method.complete = [completer, runtime, options](const PointCloudSequence& clouds, const at::Tensor& timestamps,
                                                  const motion::BodyMotion&) -> absl::StatusOr<MethodOutput> {
    return CompleteAndDecode(*completer, *runtime, clouds, timestamps, options);
  };
  return method;
}

CompletionMethod PriorReconstructionBound(std::string label, const model::MotionPriorRuntime* runtime) {
  CompletionMethod method;
  method.label = std::move(label);
  method.complete = [runtime](const PointCloudSequence&, const at::Tensor& timestamps,
                              const motion::BodyMotion& truth) -> absl::StatusOr<MethodOutput> {
    MP_ASSIGN_OR_RETURN(model::Latents latents, runtime->Encode(truth));
    MP_ASSIGN_OR_RETURN(model::DecodedMotion decoded, runtime->Decode(latents, timestamps));
    MethodOutput out;
    out.motion = std::move(decoded.motion);
    out.report = "Encode(truth) -> Decode";
    return out;
  };
  return method;
}

CompletionMethod LatentOptimizationFromTruthBound(std::string label, const MotionCompleter* completer,
                                                  const model::MotionPriorRuntime* runtime, CompletionOptions options) {
  CompletionMethod method;
  method.label = std::move(label);
  method.complete = [completer, runtime, options](const PointCloudSequence& clouds, const at::Tensor& timestamps,
                                                  const motion::BodyMotion& truth) -> absl::StatusOr<MethodOutput> {
    CompletionOptions from_truth = options;
    MP_ASSIGN_OR_RETURN(from_truth.initial, runtime->Encode(truth));
    return CompleteAndDecode(*completer, *runtime, clouds, timestamps, from_truth);
  };
  return method;
}

CompletionMethod LatentOptimizationFromPerFrameFitMethod(std::string label, const body::BodyModel* body,
                                                         PerFrameFitOptions fit_options,
                                                         const MotionCompleter* completer,
                                                         const model::MotionPriorRuntime* runtime,
                                                         CompletionOptions options) {
  CompletionMethod method;
  method.label = std::move(label);
  method.complete = [body, fit_options, completer, runtime, options](
                        const PointCloudSequence& clouds, const at::Tensor& timestamps,
                        const motion::BodyMotion&) -> absl::StatusOr<MethodOutput> {
    MP_ASSIGN_OR_RETURN(PerFrameFitResult fit, FitPerFrame(*body, clouds, fit_options));
    CompletionOptions from_fit = options;
    MP_ASSIGN_OR_RETURN(from_fit.initial, runtime->Encode(fit.motion));
    MP_ASSIGN_OR_RETURN(MethodOutput out, CompleteAndDecode(*completer, *runtime, clouds, timestamps, from_fit));
    out.report = absl::StrCat(fit.summary.BriefReport(), "; ", out.report);
    return out;
  };
  return method;
}

std::vector<ObservationCell> CompletionEvaluationOptions::Cells() const {
  std::vector<ObservationCell> cells;
  for (int64_t points : points_per_frame) {
    for (double fps : input_fps) cells.push_back({points, fps});
  }
  return cells;
}

int64_t CompletionEvaluationOptions::SamplingIndex(const ObservationCell& cell) const {
  const std::vector<ObservationCell> defaults = CompletionEvaluationOptions().Cells();
  for (size_t k = 0; k < defaults.size(); ++k) {
    if (SameCell(defaults[k], cell)) return static_cast<int64_t>(k);
  }
  const std::vector<ObservationCell> cells = Cells();
  for (size_t k = 0; k < cells.size(); ++k) {
    if (SameCell(cells[k], cell)) return static_cast<int64_t>(defaults.size() + k);
  }
  return static_cast<int64_t>(defaults.size() + cells.size());
}

absl::Status CompletionEvaluationOptions::Validate() const {
  if (points_per_frame.empty() || input_fps.empty()) {
    return absl::InvalidArgumentError("CompletionEvaluationOptions: points_per_frame and input_fps must not be empty");
  }
  for (int64_t p : points_per_frame) {
    if (p < 1) return absl::InvalidArgumentError(absl::StrCat("CompletionEvaluationOptions.points_per_frame ", p));
  }
  for (double fps : input_fps) {
    if (!(fps > 0) || !std::isfinite(fps)) {
      return absl::InvalidArgumentError(absl::StrCat("CompletionEvaluationOptions.input_fps ", fps));
    }
  }
  if (!(output_fps > 0) || !std::isfinite(output_fps)) {
    return absl::InvalidArgumentError("CompletionEvaluationOptions.output_fps must be positive");
  }
  if (!(clip_seconds > 0) || !std::isfinite(clip_seconds)) {
    return absl::InvalidArgumentError("CompletionEvaluationOptions.clip_seconds must be positive");
  }
  for (double fps : input_fps) {
    if (clip_seconds * fps < 1.0 - 1e-9) {
      return absl::InvalidArgumentError(absl::StrCat("CompletionEvaluationOptions: a ", clip_seconds, " s clip at ",
                                                     fps, " fps has fewer than 2 observed frames"));
    }
  }
  if (num_clips < 1) return absl::InvalidArgumentError("CompletionEvaluationOptions.num_clips must be >= 1");
  if (!(noise_std >= 0) || !std::isfinite(noise_std)) {
    return absl::InvalidArgumentError("CompletionEvaluationOptions.noise_std must be >= 0");
  }
  for (int64_t c : only_clips) {
    if (c < 0 || c >= num_clips) {
      return absl::InvalidArgumentError(absl::StrCat("CompletionEvaluationOptions.only_clips: ", c,
                                                     " is not one of the ", num_clips, " clips"));
    }
  }
  if (keep_cell && (keep_clip < 0 || keep_clip >= num_clips)) {
    return absl::InvalidArgumentError(absl::StrCat("CompletionEvaluationOptions.keep_clip ", keep_clip,
                                                   " is not one of the ", num_clips, " clips"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<motion::BodyMotion>> SelectEvaluationClips(const std::vector<motion::BodyMotion>& clips,
                                                                      const CompletionEvaluationOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  std::vector<size_t> eligible;
  for (size_t i = 0; i < clips.size(); ++i) {
    if (clips[i].num_frames() >= 2 && clips[i].duration() + 1e-6 >= options.clip_seconds) eligible.push_back(i);
  }
  if (eligible.empty()) {
    return absl::FailedPreconditionError(absl::StrCat("SelectEvaluationClips: none of the ", clips.size(),
                                                      " clips lasts ", options.clip_seconds, " s"));
  }
  std::mt19937_64 rng(MixSeed(options.seed, 0x5E1EC7, 0));
  std::shuffle(eligible.begin(), eligible.end(), rng);
  const int64_t frames = static_cast<int64_t>(std::llround(options.clip_seconds * options.output_fps)) + 1;
  std::vector<motion::BodyMotion> windows;
  for (int64_t w = 0; w < options.num_clips; ++w) {
    // More windows than clips: go round again, at other start times.
    const motion::BodyMotion& clip = clips[eligible[w % eligible.size()]];
    const double slack = std::max(0.0, clip.duration() - options.clip_seconds);
    const double start = std::uniform_real_distribution<double>(0.0, slack)(rng);
    const double t0 = clip.timestamps[0].item<double>() + start;
    std::vector<double> times(frames);
    for (int64_t k = 0; k < frames; ++k) times[k] = std::min(t0 + k / options.output_fps, t0 + options.clip_seconds);
    MP_ASSIGN_OR_RETURN(motion::BodyMotion window, motion::ResampleAt(clip, torch::tensor(times, torch::kDouble)));
    window.timestamps = window.timestamps - window.timestamps[0];  // each window's clock starts at 0
    window.fps = options.output_fps;
    window.name = absl::StrFormat("%s@%.2fs", clip.name, start);
    windows.push_back(std::move(window));
  }
  return windows;
}

absl::StatusOr<PointCloudSequence> SampleObservations(const body::BodyModel& body, const motion::BodyMotion& truth,
                                                      const ObservationCell& cell, double noise_std, uint64_t seed) {
  MP_RETURN_IF_ERROR(motion::ValidateBodyMotion(truth));
  if (!(cell.input_fps > 0) || cell.points_per_frame < 1) {
    return absl::InvalidArgumentError(absl::StrCat("SampleObservations: bad cell ", cell.Label()));
  }
  const double t0 = truth.timestamps[0].item<double>();
  const double duration = truth.duration();
  // The timestamps are float32: a 4 s window starting at 13.37 s spans
  // 3.999999 s, which must still give the observation at its end (a
  // thousandth of a frame is far above float32's rounding).
  const int64_t count = static_cast<int64_t>(std::floor(duration * cell.input_fps + 1e-3)) + 1;
  std::vector<double> times(count);
  for (int64_t k = 0; k < count; ++k) times[k] = t0 + k / cell.input_fps;
  MP_ASSIGN_OR_RETURN(motion::BodyMotion observed, motion::ResampleAt(truth, torch::tensor(times, torch::kDouble)));
  geometry::SurfaceSamplingOptions sampling;
  sampling.points_per_frame = cell.points_per_frame;
  sampling.noise_std = noise_std;
  sampling.seed = seed;
  MP_ASSIGN_OR_RETURN(PointCloudSequence clouds, SampleMotionClouds(body, observed, sampling));
  clouds.timestamps = times;  // exact, not through float32
  return clouds;
}

absl::StatusOr<at::Tensor> MeshChamferPerFrameMm(const body::BodyModel& body, const motion::BodyMotion& result,
                                                 const motion::BodyMotion& truth) {
  if (result.num_frames() != truth.num_frames()) {
    return absl::InvalidArgumentError(absl::StrCat("MeshChamferPerFrameMm: ", result.num_frames(),
                                                   " result frames for ", truth.num_frames(), " truth frames"));
  }
  MP_ASSIGN_OR_RETURN(const at::Tensor truth_vertices, MotionVertices(body, truth));
  MP_ASSIGN_OR_RETURN(const at::Tensor result_vertices, MotionVertices(body, result));
  return CatchTorchErrors("MeshChamferPerFrameMm", [&]() -> absl::StatusOr<at::Tensor> {
    std::vector<at::Tensor> frames;
    for (int64_t f = 0; f < truth_vertices.size(0); ++f) frames.push_back(truth_vertices[f]);
    MP_ASSIGN_OR_RETURN(geometry::PointCloudChamfer chamfer, geometry::PointCloudChamfer::Create(frames));
    torch::NoGradGuard no_grad;
    return (chamfer.Distance(result_vertices).to(torch::kDouble) * 1000.0).contiguous();
  });
}

absl::StatusOr<CompletionEvaluationSummary> EvaluateCompletion(const body::BodyModel& body,
                                                               const std::vector<motion::BodyMotion>& truth_clips,
                                                               const std::vector<CompletionMethod>& methods,
                                                               const CompletionEvaluationOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  if (methods.empty()) return absl::InvalidArgumentError("EvaluateCompletion: no methods");
  if (truth_clips.empty()) return absl::InvalidArgumentError("EvaluateCompletion: no clips");
  const auto start = Clock::now();
  CompletionEvaluationSummary summary;
  summary.cells = options.Cells();
  for (const CompletionMethod& m : methods) summary.methods.push_back(m.label);
  auto evaluated = [&](size_t c) {
    return options.only_clips.empty() || absl::c_linear_search(options.only_clips, static_cast<int64_t>(c));
  };
  int64_t clips_evaluated = 0;
  for (size_t c = 0; c < truth_clips.size(); ++c) clips_evaluated += evaluated(c) ? 1 : 0;
  const int64_t runs_total = clips_evaluated * static_cast<int64_t>(summary.cells.size() * methods.size());
  for (size_t c = 0; c < truth_clips.size(); ++c) {
    const motion::BodyMotion& truth = truth_clips[c];
    summary.clip_names.push_back(truth.name);
    if (!evaluated(c)) continue;
    for (size_t k = 0; k < summary.cells.size(); ++k) {
      const ObservationCell& cell = summary.cells[k];
      MP_ASSIGN_OR_RETURN(PointCloudSequence clouds,
                          SampleObservations(body, truth, cell, options.noise_std,
                                             MixSeed(options.seed, c + 1, options.SamplingIndex(cell) + 1)));
      const bool keep = options.keep_cell && SameCell(*options.keep_cell, cell) &&
                        static_cast<int64_t>(c) == options.keep_clip;
      if (keep) summary.kept = KeptSequence{truth, clouds, {}, {}};
      for (const CompletionMethod& method : methods) {
        const std::string where = absl::StrCat(method.label, " on clip ", c, " (", truth.name, "), ", cell.Label());
        const auto method_start = Clock::now();
        absl::StatusOr<MethodOutput> output = method.complete(clouds, truth.timestamps, truth);
        if (!output.ok()) return absl::Status(output.status().code(), absl::StrCat(where, ": ", output.status().message()));
        ObservationRun run;
        run.seconds = std::chrono::duration<double>(Clock::now() - method_start).count();
        MP_ASSIGN_OR_RETURN(const at::Tensor per_frame, MeshChamferPerFrameMm(body, output->motion, truth));
        run.method = method.label;
        run.clip = static_cast<int64_t>(c);
        run.clip_name = truth.name;
        run.cell = cell;
        run.chamfer_mm = per_frame.mean().item<double>();
        run.wrong_facing_fraction = WrongFacingFraction(output->motion, truth);
        run.report = output->report;
        run.runs_done = static_cast<int64_t>(summary.runs.size()) + 1;
        run.runs_total = runs_total;
        if (keep) {
          summary.kept->methods.push_back(method.label);
          summary.kept->results.push_back(output->motion);
        }
        if (options.progress) options.progress(run);
        summary.runs.push_back(std::move(run));
      }
    }
  }
  summary.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return summary;
}

double CompletionEvaluationSummary::MeanChamferMm(const std::string& method, const ObservationCell& cell) const {
  std::vector<double> values;
  for (const ObservationRun& r : runs) {
    if (r.method == method && SameCell(r.cell, cell)) values.push_back(r.chamfer_mm);
  }
  return Mean(values);
}

double CompletionEvaluationSummary::MeanSeconds(const std::string& method, const ObservationCell& cell) const {
  std::vector<double> values;
  for (const ObservationRun& r : runs) {
    if (r.method == method && SameCell(r.cell, cell)) values.push_back(r.seconds);
  }
  return Mean(values);
}

double CompletionEvaluationSummary::MeanWrongFacing(const std::string& method, const ObservationCell& cell) const {
  std::vector<double> values;
  for (const ObservationRun& r : runs) {
    if (r.method == method && SameCell(r.cell, cell)) values.push_back(r.wrong_facing_fraction);
  }
  return Mean(values);
}

std::string CompletionEvaluationSummary::MarkdownTables(const std::string& reference) const {
  auto header = [&](const std::string& first) {
    std::string out = absl::StrCat("| ", first, " |");
    for (const ObservationCell& cell : cells) absl::StrAppend(&out, " ", cell.Label(), " |");
    absl::StrAppend(&out, "\n|---|");
    for (size_t i = 0; i < cells.size(); ++i) absl::StrAppend(&out, "---:|");
    return out + "\n";
  };
  // Every table prints one decimal (a constant format: absl checks it at compile time).
  auto table = [&](const std::string& title, auto value) {
    std::string out = header(title);
    for (const std::string& method : methods) {
      absl::StrAppend(&out, "| ", method, " |");
      for (const ObservationCell& cell : cells) {
        absl::StrAppend(&out, " ", absl::StrFormat("%.1f", value(method, cell)), " |");
      }
      absl::StrAppend(&out, "\n");
    }
    return out;
  };
  std::string out = table("Chamfer (mm)", [&](const std::string& m, const ObservationCell& c) {
    return MeanChamferMm(m, c);
  });
  if (!reference.empty() && std::find(methods.begin(), methods.end(), reference) != methods.end()) {
    for (const std::string& method : methods) {
      if (method == reference) continue;
      absl::StrAppend(&out, "| ", method, " / ", reference, " |");
      for (const ObservationCell& cell : cells) {
        absl::StrAppendFormat(&out, " %.2f |", MeanChamferMm(method, cell) / MeanChamferMm(reference, cell));
      }
      absl::StrAppend(&out, "\n");
    }
  }
  absl::StrAppend(&out, "\n", table("wall time per clip (s)", [&](const std::string& m, const ObservationCell& c) {
    return MeanSeconds(m, c);
  }));
  absl::StrAppend(&out, "\n", table("wrong-facing frames (%)", [&](const std::string& m, const ObservationCell& c) {
    return 100.0 * MeanWrongFacing(m, c);
  }));
  return out;
}

std::string CompletionEvaluationSummary::Csv() const {
  // RFC 4180 quoting: method labels and reports hold commas.
  auto quoted = [](const std::string& text) { return absl::StrCat("\"", absl::StrReplaceAll(text, {{"\"", "\"\""}}), "\""); };
  std::string out =
      "method,clip,clip_name,points_per_frame,input_fps,chamfer_mm,seconds,wrong_facing_fraction,report\n";
  for (const ObservationRun& r : runs) {
    absl::StrAppendFormat(&out, "%s,%d,%s,%d,%g,%.3f,%.3f,%.4f,%s\n", quoted(r.method), r.clip, quoted(r.clip_name),
                          r.cell.points_per_frame, r.cell.input_fps, r.chamfer_mm, r.seconds, r.wrong_facing_fraction,
                          quoted(r.report));
  }
  return out;
}

namespace {

// A small cube per point, so the rasterizer can draw clouds.
void AppendPointCubes(const at::Tensor& points, double size, std::vector<double>* vertices,
                      std::vector<int64_t>* faces) {
  static const int kCorners[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  static const int kTriangles[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                                        {2, 3, 7}, {2, 7, 6}, {1, 2, 6}, {1, 6, 5}, {0, 4, 7}, {0, 7, 3}};
  const at::Tensor p = points.to(at::kDouble).contiguous();
  const double* data = p.data_ptr<double>();
  for (int64_t i = 0; i < p.size(0); ++i) {
    const int64_t base = static_cast<int64_t>(vertices->size() / 3);
    for (const auto& corner : kCorners) {
      for (int a = 0; a < 3; ++a) vertices->push_back(data[3 * i + a] + (corner[a] - 0.5) * size);
    }
    for (const auto& t : kTriangles) {
      for (int a = 0; a < 3; ++a) faces->push_back(base + t[a]);
    }
  }
}

// Copies `tile` into `image` with its top-left corner at (x, y).
void Paste(const render::Image& tile, int x, int y, render::Image* image) {
  for (int row = 0; row < tile.height; ++row) {
    std::copy(tile.rgb.begin() + static_cast<size_t>(row) * tile.width * 3,
              tile.rgb.begin() + static_cast<size_t>(row + 1) * tile.width * 3,
              image->rgb.begin() + (static_cast<size_t>(y + row) * image->width + x) * 3);
  }
}

}  // namespace

absl::StatusOr<render::Image> RenderCompletionFigure(const body::BodyModel& body, const KeptSequence& kept,
                                                     const FigureOptions& options) {
  if (options.columns < 1 || !(options.point_size > 0)) {
    return absl::InvalidArgumentError("FigureOptions: columns must be >= 1 and point_size positive");
  }
  MP_RETURN_IF_ERROR(ValidatePointClouds(kept.clouds));
  std::vector<at::Tensor> meshes;  // [T, V, 3] per row after the cloud row
  MP_ASSIGN_OR_RETURN(at::Tensor truth_vertices, MotionVertices(body, kept.truth));
  meshes.push_back(truth_vertices);
  for (const motion::BodyMotion& result : kept.results) {
    if (result.num_frames() != kept.truth.num_frames()) {
      return absl::InvalidArgumentError("RenderCompletionFigure: a result has another frame count than the truth");
    }
    MP_ASSIGN_OR_RETURN(at::Tensor v, MotionVertices(body, result));
    meshes.push_back(v);
  }
  const at::Tensor faces_tensor = body.data().faces.to(at::kLong).contiguous();
  const std::vector<int64_t> faces(faces_tensor.data_ptr<int64_t>(),
                                   faces_tensor.data_ptr<int64_t>() + faces_tensor.numel());
  // Columns alternate: an observed frame, then the output frame halfway to
  // the next observation (seen by no method, so interpolated by all).
  const int64_t observations = static_cast<int64_t>(kept.clouds.timestamps.size());
  const at::Tensor truth_times = kept.truth.timestamps.to(at::kDouble);
  auto nearest_frame = [&](double t) { return (truth_times - t).abs().argmin().item<int64_t>(); };
  struct Column { int64_t frame; int64_t observation; };  // observation -1: none
  std::vector<Column> columns;
  const int pairs = std::max(1, options.columns / 2);
  for (int i = 0; i < pairs && static_cast<int>(columns.size()) < options.columns; ++i) {
    const int64_t o = pairs == 1 ? 0 : i * (observations - 2) / (pairs - 1);
    columns.push_back({nearest_frame(kept.clouds.timestamps[o]), o});
    if (static_cast<int>(columns.size()) < options.columns) {
      columns.push_back({nearest_frame(0.5 * (kept.clouds.timestamps[o] + kept.clouds.timestamps[o + 1])), -1});
    }
  }
  render::RenderOptions tile;
  tile.width = options.cell_width;
  tile.height = options.cell_height;
  MP_RETURN_IF_ERROR(tile.Validate());
  // Row colours: cloud blue, truth grey, then one colour per result.
  static const std::array<uint8_t, 3> kCloud{40, 90, 200}, kTruth{170, 170, 170};
  static const std::array<uint8_t, 3> kResults[] = {{60, 160, 80}, {220, 130, 40}, {150, 90, 190}, {200, 60, 60}};
  // Look from 30 degrees off the truth's first facing direction, so limbs in
  // front of the body do not hide each other.
  const double heading = model::RootHeading(kept.truth.rotations[0][0].to(at::kDouble)).item<double>() + M_PI / 6;
  render::Camera camera{{std::cos(heading), 0, -std::sin(heading)}, {0, 1, 0}, {-std::sin(heading), 0, -std::cos(heading)}};
  render::Image image;
  image.width = tile.width * static_cast<int>(columns.size());
  image.height = tile.height * static_cast<int>(1 + meshes.size());
  image.rgb.assign(static_cast<size_t>(image.width) * image.height * 3, 255);
  for (size_t col = 0; col < columns.size(); ++col) {
    if (columns[col].observation >= 0) {
      std::vector<double> vertices;
      std::vector<int64_t> cube_faces;
      AppendPointCubes(kept.clouds.points[columns[col].observation], options.point_size, &vertices, &cube_faces);
      tile.colour = kCloud;
      MP_ASSIGN_OR_RETURN(render::Image picture, render::RenderMesh(vertices, cube_faces, camera, tile));
      Paste(picture, static_cast<int>(col) * tile.width, 0, &image);
    }
    for (size_t row = 0; row < meshes.size(); ++row) {
      const at::Tensor v = meshes[row][columns[col].frame].to(at::kDouble).contiguous();
      const std::vector<double> vertices(v.data_ptr<double>(), v.data_ptr<double>() + v.numel());
      tile.colour = row == 0 ? kTruth : kResults[(row - 1) % 4];
      MP_ASSIGN_OR_RETURN(render::Image picture, render::RenderMesh(vertices, faces, camera, tile));
      Paste(picture, static_cast<int>(col) * tile.width, static_cast<int>(row + 1) * tile.height, &image);
    }
  }
  return image;
}

}  // namespace motionprior::completion
