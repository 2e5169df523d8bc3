// File: diagnostics.h
//
// Where the reconstruction error of a prior comes from (issue 13's standing
// diagnostic): on fixed windows, MPJPE of
//   - the encoder alone (z = mu),
//   - the encoder plus K steps of latent refinement (RefineLatents), for each
//     K asked for: what a semi-amortized Encode gives,
//   - the decoder's bound: z refined from the encoder's start until it stops
//     improving: the best this decoder can express for the window,
// with per-joint, pelvis-position and root-orientation errors. The gap
// between "encoder" and "bound" is what the encoder loses; "bound" itself is
// the decoder's limit.
//
//   DiagnosticOptions options;  options.refine_iterations = {10, 50};
//   MP_ASSIGN_OR_RETURN(auto windows, FixedWindows(clips, body, WindowOptions(), 256, 12345));
//   MP_ASSIGN_OR_RETURN(DiagnosticSummary d, DiagnoseReconstruction(*prior, body, windows, options));
//   std::cout << d.MarkdownRows("validation");
#ifndef MOTIONPRIOR_CORE_TRAIN_DIAGNOSTICS_H_
#define MOTIONPRIOR_CORE_TRAIN_DIAGNOSTICS_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/model/latent_refinement.h"
#include "core/model/motion_prior.h"
#include "core/motion/body_motion.h"
#include "core/train/window_sampler.h"

namespace motionprior::train {

struct DiagnosticOptions {
  // Refinement budgets (iterations) to report, each started from z = mu.
  std::vector<int64_t> refine_iterations = {10, 50};
  // The bound: refinement until `bound_patience` steps in a row gain less
  // than 0.1 %, at most `bound_max_iterations` (0 = no bound row).
  int64_t bound_max_iterations = 400;
  int64_t bound_patience = 20;
  // Step size and loss weights of every refinement.
  model::RefinementOptions refinement;
  // Windows per forward pass.
  int64_t batch_size = 32;
};

struct StageResult {
  std::string label;           // "encoder", "refined 10", "bound".
  double mean_iterations = 0;  // Refinement steps taken, mean over batches.
  double mpjpe_mm = 0;
  double root_relative_mpjpe_mm = 0;
  double pelvis_mm = 0;            // Pelvis position error.
  double root_orientation_deg = 0; // Geodesic angle of the root rotation.
  std::vector<double> per_joint_mm;  // 22 body joints.
  double milliseconds_per_window = 0;
};

struct DiagnosticSummary {
  int64_t windows = 0;
  std::vector<StageResult> stages;

  // "| split | stage | steps | MPJPE | root-relative | pelvis | root orientation | worst joints |" rows.
  std::string MarkdownRows(const std::string& split) const;
  static std::string MarkdownHeader();
  // "split,stage,steps,joint,mpjpe_mm" rows (joint "all" for the whole body).
  std::string CsvRows(const std::string& split) const;
};

// `count` windows of `clips` drawn as training draws them but without
// augmentation (no speed change, mirror or rotation), from a fixed seed: the
// same windows every call. `clip_weights` as in WindowSampler.
absl::StatusOr<std::vector<motion::BodyMotion>> FixedWindows(const std::vector<motion::BodyMotion>& clips,
                                                             const body::BodyModel& body, WindowOptions options,
                                                             int64_t count, uint64_t seed,
                                                             const std::vector<double>& clip_weights = {});

absl::StatusOr<DiagnosticSummary> DiagnoseReconstruction(model::MotionPriorImpl& prior, const body::BodyModel& body,
                                                         const std::vector<motion::BodyMotion>& windows,
                                                         const DiagnosticOptions& options);

}  // namespace motionprior::train

#endif  // MOTIONPRIOR_CORE_TRAIN_DIAGNOSTICS_H_
