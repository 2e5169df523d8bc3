// File: completion_evaluation.h
//
// The paper's Table 1 on this project's data (METHOD.md, "Completion"): 4 s
// windows of validation clips, their ground-truth meshes from the body
// model, synthetic observations of 100 / 1,000 / 10,000 points per frame at 5
// and 10 fps (area-weighted surface samples with small Gaussian noise,
// seeded), reconstruction at 30 fps by every method, and the error
//
//   E = mean over output frames of Chamfer(result mesh, ground-truth mesh)  (mm),
//
// with the symmetric Chamfer of METHOD.md between the two meshes' vertex sets
// (geometry::PointCloudChamfer). The truth is the window resampled to the
// output rate, so every output frame has a ground-truth mesh.
//
// A method is anything that turns clouds into a motion at given timestamps
// (CompletionMethod); PerFrameFitMethod (baseline (a)) and
// LatentOptimizationMethod (ours, and baselines (b) and (c) with another
// prior) adapt the two solvers.
//
//   MP_ASSIGN_OR_RETURN(auto clips, SelectEvaluationClips(corpus.Clips(motion::Split::kValidation), options));
//   MP_ASSIGN_OR_RETURN(auto summary, EvaluateCompletion(body, clips, methods, options));
//   std::cout << summary.MarkdownTables();
#ifndef MOTIONPRIOR_CORE_COMPLETION_COMPLETION_EVALUATION_H_
#define MOTIONPRIOR_CORE_COMPLETION_COMPLETION_EVALUATION_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/completion/completion.h"
#include "core/completion/per_frame_fit.h"
#include "core/model/prior_runtime.h"
#include "core/motion/body_motion.h"
#include "core/render/png.h"

namespace motionprior::completion {

// One column of the table: how sparse the observations are.
struct ObservationCell {
  int64_t points_per_frame = 1000;
  double input_fps = 10.0;
  std::string Label() const;  // e.g. "1000 pts @ 10 fps"
};

// What one method gives back for one clip: the motion at the requested
// timestamps and a line for the log.
struct MethodOutput {
  motion::BodyMotion motion;
  std::string report;
};

// A completion method under evaluation: clouds -> motion at `timestamps`.
// `truth` is the window the clouds were sampled from: the methods ignore it,
// only the bounds below (which say what the prior could reach, not what a
// user gets) look at it.
struct CompletionMethod {
  std::string label;
  std::function<absl::StatusOr<MethodOutput>(const PointCloudSequence& clouds, const at::Tensor& timestamps,
                                             const motion::BodyMotion& truth)>
      complete;
};

// Baseline (a): FitPerFrame + SLERP. `body` must outlive the method.
CompletionMethod PerFrameFitMethod(std::string label, const body::BodyModel* body, PerFrameFitOptions options);
// Latent optimization with `completer`'s prior, decoded by `runtime` (the
// completer's); both must outlive the method.
CompletionMethod LatentOptimizationMethod(std::string label, const MotionCompleter* completer,
                                          const model::MotionPriorRuntime* runtime, CompletionOptions options);

// Bounds, for the note on what limits the method. The prior's own
// reconstruction of the truth (Encode, then Decode at `timestamps`; no clouds):
// how close its latent space comes with the encoder's latents.
CompletionMethod PriorReconstructionBound(std::string label, const model::MotionPriorRuntime* runtime);
// Latent optimization on the clouds started at Encode(truth) instead of the
// initialization encoder's guess: what the fit reaches from the best start
// the prior offers.
CompletionMethod LatentOptimizationFromTruthBound(std::string label, const MotionCompleter* completer,
                                                  const model::MotionPriorRuntime* runtime, CompletionOptions options);

// Latent optimization started at Encode(baseline (a)'s per-frame fit) instead
// of the initialization encoder's guess: a start that sees every observed
// pose (a method: it does not look at the truth), at the cost of the
// per-frame fit's time.
CompletionMethod LatentOptimizationFromPerFrameFitMethod(std::string label, const body::BodyModel* body,
                                                         PerFrameFitOptions fit_options,
                                                         const MotionCompleter* completer,
                                                         const model::MotionPriorRuntime* runtime,
                                                         CompletionOptions options);

struct ObservationRun;

struct CompletionEvaluationOptions {
  // The table's columns: every points_per_frame with every input_fps. A
  // cell's clouds depend on the cell, not on the other columns asked for:
  // a subset of the default columns gets the clouds of the full table.
  std::vector<int64_t> points_per_frame = {100, 1000, 10000};
  std::vector<double> input_fps = {5.0, 10.0};
  // Frame rate of the reconstruction and of the ground truth (Hz).
  double output_fps = 30.0;
  // Window length (seconds); the paper's comparison uses 4 s.
  double clip_seconds = 4.0;
  // Windows evaluated; each from a different clip while clips last (clips
  // shorter than clip_seconds are skipped).
  int64_t num_clips = 6;
  // Evaluate only these of the windows (indices into them), each with the
  // clouds it gets in the full run; empty: all of them.
  std::vector<int64_t> only_clips;
  // Chooses the windows and seeds the point sampling.
  uint64_t seed = 0;
  // Standard deviation of the isotropic Gaussian noise on every observed
  // point (metres): a few millimetres, as from multi-view stereo.
  double noise_std = 0.005;
  // Called after every (clip, cell, method) run.
  std::function<void(const ObservationRun&)> progress;
  // Keep the observations and every method's result for this clip (index
  // into the evaluated clips) and cell, for pictures (summary.kept).
  std::optional<ObservationCell> keep_cell;
  int64_t keep_clip = 0;

  std::vector<ObservationCell> Cells() const;
  // What seeds `cell`'s point sampling (with the window and `seed`): its index
  // among the default columns (100, 1,000, 10,000 points x 5, 10 fps), or
  // for another cell 6 + its index among Cells().
  int64_t SamplingIndex(const ObservationCell& cell) const;
  absl::Status Validate() const;
};

// One method on one clip for one cell.
struct ObservationRun {
  std::string method;
  int64_t clip = 0;  // index into the evaluated clips
  std::string clip_name;
  ObservationCell cell;
  double chamfer_mm = 0.0;             // E above, for this clip
  double seconds = 0.0;                // wall time of the method's call
  double wrong_facing_fraction = 0.0;  // output frames whose root heading is > 90 degrees off the truth's
  std::string report;
  int64_t runs_done = 0;  // progress: runs finished so far, of runs_total
  int64_t runs_total = 0;
};

struct KeptSequence {
  motion::BodyMotion truth;  // at the output rate
  PointCloudSequence clouds;
  std::vector<std::string> methods;
  std::vector<motion::BodyMotion> results;  // parallel to methods
};

struct CompletionEvaluationSummary {
  std::vector<std::string> methods;
  std::vector<ObservationCell> cells;
  std::vector<std::string> clip_names;
  std::vector<ObservationRun> runs;
  std::optional<KeptSequence> kept;
  double seconds = 0.0;

  // Mean over clips of a field of the runs of (method, cell); NaN when none.
  double MeanChamferMm(const std::string& method, const ObservationCell& cell) const;
  double MeanSeconds(const std::string& method, const ObservationCell& cell) const;
  double MeanWrongFacing(const std::string& method, const ObservationCell& cell) const;
  // Three Markdown tables (Chamfer mm; wall seconds per clip; wrong-facing
  // frames %), one row per method, one column per cell; when `reference`
  // names a method, the Chamfer table gains a row per other method with its
  // ratio to the reference.
  std::string MarkdownTables(const std::string& reference = "") const;
  // One row per run: method,clip,clip_name,points_per_frame,input_fps,chamfer_mm,seconds,wrong_facing_fraction,
  // report (text fields quoted).
  std::string Csv() const;
};

// Windows of options.clip_seconds from `clips` (seeded choice of clips and
// start times), resampled to options.output_fps and named "<clip>@<start>s".
absl::StatusOr<std::vector<motion::BodyMotion>> SelectEvaluationClips(const std::vector<motion::BodyMotion>& clips,
                                                                      const CompletionEvaluationOptions& options);

// The observations of `truth` for `cell`: poses at t_0 + k / input_fps
// (k = 0, 1, ... within the clip; SLERP between the truth's frames), each
// mesh sampled with `points_per_frame` points plus noise.
absl::StatusOr<PointCloudSequence> SampleObservations(const body::BodyModel& body, const motion::BodyMotion& truth,
                                                      const ObservationCell& cell, double noise_std, uint64_t seed);

// Chamfer (mm) between the meshes of `result` and `truth` at each of their
// frames (same frame count) -> [T] double.
absl::StatusOr<at::Tensor> MeshChamferPerFrameMm(const body::BodyModel& body, const motion::BodyMotion& result,
                                                 const motion::BodyMotion& truth);

// Every method on every clip and cell. A method's error ends the evaluation
// with that error (naming the method, clip and cell).
absl::StatusOr<CompletionEvaluationSummary> EvaluateCompletion(const body::BodyModel& body,
                                                               const std::vector<motion::BodyMotion>& truth_clips,
                                                               const std::vector<CompletionMethod>& methods,
                                                               const CompletionEvaluationOptions& options);

struct FigureOptions {
  int columns = 8;          // frames shown, evenly spread over the clip
  int cell_width = 150;     // pixels per frame
  int cell_height = 240;
  double point_size = 0.012;  // metres: edge of the cube drawn for each observed point
};

// A picture of one completed sequence: the rows are the observed cloud (at
// frames with an observation; blank between), the ground truth, then every
// result in `kept`; the columns are output frames.
absl::StatusOr<render::Image> RenderCompletionFigure(const body::BodyModel& body, const KeptSequence& kept,
                                                     const FigureOptions& options);

}  // namespace motionprior::completion

#endif  // MOTIONPRIOR_CORE_COMPLETION_COMPLETION_EVALUATION_H_
