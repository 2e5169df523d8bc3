// File: per_frame_fit.h
//
// Baseline (a) of the paper's Table 1 ("VPoser+SLERP") without VPoser: each
// observed cloud is fitted on its own by a body pose, and the poses are
// interpolated in time (SLERP for rotations, linear for the root
// displacement; motion::ResampleAt) to the output timestamps. No motion prior
// is involved; a simple per-frame pose regularizer replaces VPoser's latent
// prior (VPoser cannot be used here).
//
// Unknowns: per frame f the 20 modelled joints' rotations theta_f [20, 6] (6D,
// joint 0 is the root orientation) and the root displacement gamma_f [3];
// one body shape beta [S] shared by all frames. Objective (metres):
//
//   L = mean_f [ Chamfer(M(theta_f, gamma_f, beta), P_f)
//                + w_prior * E_prior(theta_f)                          (learned pose prior, pose_prior.h)
//                + w_pose  * sum_{j >= 1} |theta_fj - I_6D|^2          (deviation from the rest pose)
//                + w_smooth * sum_j |theta_fj - theta_(f-1)j|^2 ]      (f >= 1; deviation from the previous frame)
//       + w_beta * |beta|^2
//
// Chamfer as in METHOD.md (geometry::PointCloudChamfer, exact, symmetric).
//
// Initialization: per frame the root is put at the cloud's centroid. The
// heading is the classic failure of per-frame fitting (Chamfer from a body
// turned by 180 degrees has a deep local minimum: front and back are nearly
// symmetric), so `heading_candidates` yaw angles are tried per frame: each is
// optimized for `search_iterations` on a subset of the mesh vertices. Chosen
// frame by frame, the best candidates often flip between facing forward and
// backward (both fit the cloud about as well), and SLERP between a flipped
// and an unflipped frame spins the body round; so one candidate per frame is
// chosen by dynamic programming over the sequence, minimizing the candidates'
// objectives plus heading_continuity_weight * (1 - cos(heading change)) per
// frame step. The full fit then runs from those starts over all frames at
// once (batched LBS and Chamfer).
//
//   PerFrameFitOptions options;
//   MP_ASSIGN_OR_RETURN(PerFrameFitResult fit, FitPerFrame(body, clouds, options));
//   MP_ASSIGN_OR_RETURN(motion::BodyMotion at_30fps, motion::ResampleAt(fit.motion, timestamps));
#ifndef MOTIONPRIOR_CORE_COMPLETION_PER_FRAME_FIT_H_
#define MOTIONPRIOR_CORE_COMPLETION_PER_FRAME_FIT_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/completion/point_cloud_sequence.h"
#include "core/completion/pose_prior.h"
#include "core/motion/body_motion.h"

namespace motionprior::completion {

struct PerFrameFitProgress {
  enum class Stage { kHeadingSearch, kFit };
  Stage stage = Stage::kFit;
  int64_t iteration = 0;  // 1-based within the stage, after the step
  int64_t max_iterations = 0;
  double loss = 0.0;        // objective L above (search: summed over candidates / frames)
  double chamfer_mm = 0.0;  // mean over frames (search: over all candidates, on the vertex subset)
  double elapsed_seconds = 0.0;  // since FitPerFrame started
  double eta_seconds = 0.0;      // to the end of both stages, at the current rate
};

struct PerFrameFitOptions {
  enum class Solver { kAdam, kLbfgs };
  // Adam with the learning rate decayed linearly to 10% over the run, or
  // L-BFGS (strong-Wolfe line search, history 10; an iteration is one L-BFGS
  // step). Measured on validation windows (1,000 points at 10 fps, error at
  // 30 fps): Adam 150 iterations 26.1 / 30.7 mm, L-BFGS 40 iterations
  // 28.7 / 33.8 mm in half the fit time; Adam 300 iterations gains under
  // 1.5 mm for 75% more time (docs/completion.md).
  Solver solver = Solver::kAdam;
  // Full-fit iterations over all frames (Adam steps or L-BFGS outer steps).
  int64_t iterations = 150;
  // Adam learning rate, on 6D rotation entries (unitless) and the root
  // displacement (metres); L-BFGS uses 1.
  double learning_rate = 0.02;
  // Yaw angles tried per frame (evenly spaced over 360 degrees); 1 = only
  // facing +Z.
  int64_t heading_candidates = 8;
  // Adam steps per candidate in the heading search (0: pick by the initial
  // objective only).
  int64_t search_iterations = 60;
  // The search poses only every n-th mesh vertex (the candidates' order does
  // not need the full mesh, and the search has heading_candidates times more
  // bodies than the fit).
  int64_t search_vertex_stride = 8;
  // ... and at most this many points of each cloud (an even subset).
  int64_t search_max_points = 1000;
  // Cost of turning between consecutive frames in the choice of candidates,
  // in metres of Chamfer per unit of (1 - cos(heading change)): a 180-degree
  // flip costs 2 w, a 30-degree turn 0.13 w. 0 chooses every frame alone.
  double heading_continuity_weight = 0.01;
  // The learned per-frame pose prior (FitGaussianPosePrior on the training
  // split) and w_prior, per unit of squared Mahalanobis distance; without a
  // prior only the rest-pose term regularizes the pose. Measured on two
  // validation windows (100 / 1,000 points at 5 and 10 fps): no prior
  // 34.6 / 20.8 mm at 10 fps; w_prior 1e-6, 1e-5, 1e-4, 3e-4, 1e-3:
  // 33.1 / 20.5, 32.4 / 19.6, 28.0 / 18.6, 26.9 / 19.1, 29.7 / 21.7 mm.
  GaussianPosePrior pose_prior;
  double pose_prior_weight = 1e-4;
  // w_pose, w_smooth, w_beta above (per squared 6D unit / per squared shape unit).
  double pose_weight = 1e-4;
  double smoothness_weight = 0.0;
  double betas_weight = 1e-4;
  // Fit beta (shared by all frames); false keeps beta = 0 (the mean body).
  bool optimize_betas = true;
  // Shape components fitted (at most the body model's); the rest stay 0.
  int64_t num_betas = 10;
  // Called after every step of either stage, on the calling thread.
  std::function<void(const PerFrameFitProgress&)> progress;
  // Polled every step; true ends FitPerFrame with CANCELLED.
  std::function<bool()> cancelled;

  absl::Status Validate() const;
};

struct PerFrameFitSummary {
  int64_t search_iterations = 0;
  int64_t iterations = 0;
  double search_chamfer_mm = 0.0;  // full mesh, at the chosen candidates, before the fit
  double final_chamfer_mm = 0.0;   // full mesh, mean over frames
  std::vector<double> per_frame_chamfer_mm;
  std::vector<double> chosen_heading_rad;  // per frame, the heading of the candidate the fit starts from
  double search_seconds = 0.0;
  double fit_seconds = 0.0;
  double total_seconds = 0.0;
  std::string BriefReport() const;
};

struct PerFrameFitResult {
  // The fitted poses at the clouds' timestamps (fps 0, betas [S] of the body
  // model with the unfitted components 0).
  motion::BodyMotion motion;
  PerFrameFitSummary summary;
};

// Validates `clouds` (ValidatePointClouds with `limits`) and `options`.
absl::StatusOr<PerFrameFitResult> FitPerFrame(const body::BodyModel& body, const PointCloudSequence& clouds,
                                              const PerFrameFitOptions& options, const CompletionLimits& limits = {});

// Baseline (a) end to end: FitPerFrame, then SLERP / linear interpolation to
// `timestamps` ([T] seconds, increasing; outside the observed span the first
// or last fitted pose is held). The result's motion is at `timestamps`; its
// summary is the fit's.
absl::StatusOr<PerFrameFitResult> CompletePerFrame(const body::BodyModel& body, const PointCloudSequence& clouds,
                                                   const at::Tensor& timestamps, const PerFrameFitOptions& options,
                                                   const CompletionLimits& limits = {});

}  // namespace motionprior::completion

#endif  // MOTIONPRIOR_CORE_COMPLETION_PER_FRAME_FIT_H_
