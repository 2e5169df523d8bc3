// File: completion.h
//
// Motion completion from sparse, noisy point-cloud sequences (METHOD.md,
// "Completion"; the paper's Table 1). Given unordered point clouds P_i at
// timestamps tau_i, find latent primitives {z_j} and a body shape beta whose
// decoded, skinned motion fits the clouds:
//
//   L = Chamfer(M(D({z_j}, beta, tau_i)), P_i)  +  lambda_prior |z - z_init|^2,
//
// starting from z_init given by the initialization encoder (a PointNet per
// frame feeding the motion encoder's transformer design). The result is a
// model::Latents, so it decodes at any timestamps (e.g. 30 fps) with
// MotionPriorRuntime::Decode.
//
// In the style of Ceres: Options in, Summary out.
//
//   MP_ASSIGN_OR_RETURN(auto completer, MotionCompleter::Load(runtime.get(), "models/completion_encoder.ckpt"));
//   CompletionOptions options;
//   options.progress = [](const CompletionProgress& p) { ... };
//   MP_ASSIGN_OR_RETURN(CompletionResult result, completer->Complete(clouds, options));
//   MP_ASSIGN_OR_RETURN(auto motion, runtime->Decode(result.latents, timestamps_30fps));
//
// Thread safety: Complete may be called concurrently; each call owns its
// optimization state. It runs on the calling thread (plus libtorch's intra-op
// threads); the caller decides where (the service runs it as a job).
// This header is torch-free beyond <ATen/core/Tensor.h>.
#ifndef MOTIONPRIOR_CORE_COMPLETION_COMPLETION_H_
#define MOTIONPRIOR_CORE_COMPLETION_COMPLETION_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/completion/heading_candidates.h"
#include "core/completion/per_frame_fit.h"
#include "core/completion/point_cloud_sequence.h"
#include "core/model/prior_runtime.h"

namespace motionprior::completion {

struct CompletionProgress {
  int64_t iteration = 0;       // 1-based, after the step
  int64_t max_iterations = 0;
  double loss = 0.0;           // L above (Chamfer in metres + prior term)
  double chamfer_mm = 0.0;     // mean over frames, millimetres
  double elapsed_seconds = 0.0;
  double eta_seconds = 0.0;    // at the current rate, to max_iterations
};

// The defaults below were chosen by measurement; the figures are in
// docs/completion.md ("Why these defaults").
struct CompletionOptions {
  int64_t max_iterations = 200;
  // Adam, on z, beta, heading and origin.
  double learning_rate = 0.1;
  // lambda_prior on |z - z_init|^2 (the method's 0.01).
  double prior_weight = 0.01;
  // A plateau: `patience` iterations in which the lowest loss so far did not
  // drop by `function_tolerance` of itself. At a plateau the learning rate is
  // multiplied by `learning_rate_decay`, at most `learning_rate_decays` times;
  // the plateau after that ends the fit (converged). Adam at a fixed rate
  // large enough to move the body in the first iterations keeps jumping around
  // the minimum (the loss swings by 20-50 % from one iteration to the next),
  // and a rule on the last iterate alone then stops at a bad one.
  double function_tolerance = 1e-3;
  int64_t patience = 10;
  double learning_rate_decay = 0.3;
  int64_t learning_rate_decays = 2;
  // The Chamfer sees this many of the body mesh's vertices, spread evenly
  // over it (farthest-point subset of the template); 0: all of them. The
  // matching is most of an iteration's cost and grows with the vertices.
  int64_t chamfer_vertices = 2000;
  // Multi-start: the `starts` best initial candidates of distinct facings
  // each get `start_iterations` steps, and the fit goes on from the best of
  // them (1: the candidate with the lowest Chamfer, no extra steps).
  // The candidates are scored and the starts fitted on `start_frames` frames
  // spread over the sequence and `start_vertices` vertices (0: all of them).
  int64_t starts = 4;
  int64_t start_iterations = 10;
  int64_t start_frames = 12;
  int64_t start_vertices = 500;
  // The full fit runs from the `finalists` starts that ended their short fits
  // lowest, and the lowest full fit is the result (1: the best start only).
  // A start can lose after 10 steps and win after the full fit; each
  // finalist costs one more fit.
  int64_t finalists = 1;
  bool optimize_betas = true;
  // Warm start: the fit begins at these latents' z, betas, heading and origin
  // (and the prior term pulls towards this z) instead of the initialization
  // encoder's candidates, with no multi-start. E.g. an earlier completion of
  // the same clouds, to refine it, or Encode of a motion known to be close.
  // Checked as Decode checks latents (MotionPriorRuntime::ValidateLatents).
  std::optional<model::Latents> initial;
  // A start from the observed poses: when set, the `start_frames` clouds
  // the starts are scored on are each fitted by a body pose (FitPerFrame with
  // these options), the prior's motion encoder encodes the fitted poses, and
  // that encoding joins the multi-start as one more start. It sees what the
  // initialization encoder misses in motions unlike its training data, at
  // the cost of the per-frame fit (docs/completion.md). Unset: off;
  // PerFrameStartOptions() are the measured settings. Ignored with `initial`.
  std::optional<PerFrameFitOptions> per_frame_start;
  // With per_frame_start: the per-frame fit sees every cloud, not only the
  // start frames, and its encoding gets a full fit of its own beside the
  // finalists instead of competing in the short fits; the best fit to the
  // clouds wins. After 10 steps the per-frame start mostly loses, after a full
  // fit it mostly wins where the motion turns (docs/completion.md).
  bool per_frame_finalist = false;
  // How the full fits are compared: by their Chamfer to the clouds (mm) plus
  // `plausibility_weight` mm per nat of the learned sequence prior's
  // -log p(z | T, beta) per latent dimension
  // (MotionPriorRuntime::LatentNegativeLogLikelihood). Facing front or back,
  // a dancer fits sparse clouds within 0.01 mm as well, but the fit facing
  // the wrong way bends its codes far from the motions the prior knows
  // (1.7 against 0.5 nats per dimension; docs/completion.md). 0: by the
  // Chamfer alone; otherwise the runtime needs a sequence prior.
  double plausibility_weight = 0.0;
  // Segment repair, up to `repair_passes` times after the fit: the stretch of
  // at most `repair_window_seconds` whose clouds the result fits worst is
  // completed on its own (its clouds and `repair_margin_seconds` either side,
  // these options without `initial`), spliced into the result's motion, the
  // spliced motion encoded, and the whole sequence fitted again from there;
  // the better fit to the clouds (scored as the finalists are) is kept, and
  // the first pass that does not gain ends the repairs. A fit in a wrong
  // minimum is mostly wrong in one stretch of about a second, where a dancer
  // turns (docs/completion.md, "Segment repair"). Each pass costs a completion
  // of the stretch and one more full fit; none runs where the stretch with
  // its margins would span the whole sequence (CanRepair) or hold fewer than
  // two clouds.
  int64_t repair_passes = 0;
  double repair_window_seconds = 1.0;
  double repair_margin_seconds = 0.3;
  // Called after every iteration on the calling thread.
  std::function<void(const CompletionProgress&)> progress;
  // Polled every iteration; returning true ends Complete with CANCELLED.
  std::function<bool()> cancelled;

  // OK when every field is in range; otherwise INVALID_ARGUMENT naming the
  // field (`initial` is checked against the prior by Complete).
  absl::Status Validate() const;

  // The progress bar's length when every full fit runs to max_iterations:
  // one full fit per finalist (at most `starts`; one with `initial`), one
  // more for the per-frame finalist, and, for clouds spanning
  // `duration_seconds` (default: long enough), per repair pass the
  // stretch's completion (the same fits) and one more full fit.
  int64_t PlannedIterations(double duration_seconds = std::numeric_limits<double>::infinity()) const;

  // Whether clouds spanning `duration_seconds` leave room for a segment
  // repair: longer than the stretch and its two margins.
  bool CanRepair(double duration_seconds) const;
};

// The per-frame fit for CompletionOptions::per_frame_start: a rough pose per
// start frame is all a start needs (30 iterations after 15 heading-search
// steps, no pose prior; measured in docs/completion.md).
PerFrameFitOptions PerFrameStartOptions();

// The per-frame start as the service and motionprior-complete run it:
// PerFrameStartOptions() on every cloud, with a full fit of its own.
void UsePerFrameStart(CompletionOptions* options);

enum class TerminationType { kConverged, kMaxIterations };

struct CompletionSummary {
  TerminationType termination = TerminationType::kMaxIterations;
  int64_t iterations = 0;
  double initial_chamfer_mm = 0.0;  // at z_init, before any step
  double final_chamfer_mm = 0.0;    // of the result: the iterate with the lowest loss
  // The result's Chamfer to each cloud (mm, in the clouds' order; final_chamfer_mm is their mean):
  // where a fit is worst (the segment repair's stretch).
  std::vector<double> per_cloud_chamfer_mm;
  int64_t best_iteration = 0;       // which iterate that was (0: the start)
  int64_t starts_tried = 0;         // starts given start_iterations steps: facings + per-frame start (1: none)
  // The result's -log p(z | T, beta) per latent dimension under the sequence
  // prior, when plausibility_weight > 0 compared the fits with it (else 0).
  double latent_nll = 0.0;
  int64_t repairs_tried = 0;        // segment repair passes run (CompletionOptions::repair_passes)
  int64_t repairs_kept = 0;         // of those, the ones whose fit won
  double init_seconds = 0.0;        // initialization encoder and multi-start (of the first fit)
  double total_seconds = 0.0;
  std::string BriefReport() const;  // one line for logs
};

struct CompletionResult {
  model::Latents latents;  // start_time = timestamps.front(), duration = back - front
  CompletionSummary summary;
};

// The mesh vertices a fit's Chamfer sees (CompletionOptions::chamfer_vertices):
// a farthest-point subset of `count` template vertices, or an undefined tensor
// (every vertex) when count is 0 or not below the vertex count.
absl::StatusOr<at::Tensor> ChamferVertexSubset(const body::BodyModel& body, int64_t count);

class MotionCompleter {
 public:
  // `runtime` must outlive the completer. `init_encoder_path`: the
  // initialization encoder checkpoint trained for this prior (its prior
  // version and body fingerprint are checked); empty means no encoder:
  // z_init = 0 and the pose is found by optimization alone (slower, worse).
  static absl::StatusOr<std::unique_ptr<MotionCompleter>> Load(const model::MotionPriorRuntime* runtime,
                                                               const std::string& init_encoder_path);
  ~MotionCompleter();

  bool has_init_encoder() const;

  // Validates `clouds` against `limits` and `options` first. Returns
  // CANCELLED when options.cancelled() returned true.
  absl::StatusOr<CompletionResult> Complete(const PointCloudSequence& clouds, const CompletionOptions& options,
                                            const CompletionLimits& limits = {}) const;

 private:
  struct State;
  explicit MotionCompleter(std::unique_ptr<State> state);
  // One fit from the starts (or `initial`), without segment repair; `clouds`
  // and `options` already validated.
  absl::StatusOr<CompletionResult> FitOnce(const PointCloudSequence& clouds, const CompletionOptions& options,
                                           const CompletionLimits& limits) const;
  // One repair pass on `fitted` (see CompletionOptions::repair_passes): the
  // refitted result, or nullopt where no stretch can be repaired.
  absl::StatusOr<std::optional<CompletionResult>> RepairWorstStretch(const PointCloudSequence& clouds,
                                                                     const CompletionOptions& options,
                                                                     const CompletionLimits& limits,
                                                                     const CompletionResult& fitted) const;
  std::unique_ptr<State> state_;
};

}  // namespace motionprior::completion

#endif  // MOTIONPRIOR_CORE_COMPLETION_COMPLETION_H_
