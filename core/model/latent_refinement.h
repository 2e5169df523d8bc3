// File: latent_refinement.h
//
// Semi-amortized encoding (issue 13; beyond the paper): the encoder's latents
// are a guess, and a few steps of the reconstruction loss through the decoder
// make them better. RefineLatents runs Adam on z alone (the network stays
// fixed) for a budget of iterations and/or milliseconds, minimizing the
// training objective restricted to z:
//   L(z) = L_rot + w_gamma L_gamma [+ lambda_3D L_joints] + lambda_z |z|^2 / 2
// (the last term is the KL's pull toward the prior, with sigma fixed). The
// result is the best iterate by that loss.
//
//   RefinementOptions options;  options.max_iterations = 20;
//   RefinementSummary summary;
//   MP_ASSIGN_OR_RETURN(at::Tensor z, RefineLatents(*prior, batch, encoded.mu, options, &body, &summary));
//
// Used by Encode (a budget in the request), and by motionprior-evaluate for
// the encoder / refined / decoder-bound diagnostic.
#ifndef MOTIONPRIOR_CORE_MODEL_LATENT_REFINEMENT_H_
#define MOTIONPRIOR_CORE_MODEL_LATENT_REFINEMENT_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/model/motion_batch.h"

namespace motionprior::model {

class MotionPriorImpl;

struct RefinementOptions {
  // Budget: stop after this many Adam steps (0 = refine nothing) ...
  int64_t max_iterations = 0;
  // ... or before a step that would end past this much wall time, judged by
  // the longest step so far (0 = no time limit); the last step's scoring
  // (one forward pass) comes after.
  double max_milliseconds = 0.0;
  // ... or when `patience` steps in a row lowered the loss by less than
  // `tolerance` (relative) — the decoder's bound is reached (0 = never).
  int64_t patience = 0;
  double tolerance = 1e-3;
  // Adam's step on z. Measured on 128 held-out 3-5 s windows of
  // mp-prior-2.1 (docs/training.md 2b), MPJPE after 10 / 25 / 50 steps:
  // 1e-2 (the first default) 75 / 65 / 57 mm, 3e-2 66 / 56 / 48, 0.1
  // 63 / 51 / 42, 0.2 75 / 54 / 42 (the pelvis overshoots in the first
  // steps), 0.4 98 / 65 / 49. A cosine decay to a tenth over the budget
  // was worse than the constant 0.1 (64 / 54 / 47).
  double learning_rate = 0.1;
  // w_gamma (per m^2) and lambda_3D, as in training (the joint term needs a
  // body model; without one it is left out).
  double translation_weight = 100.0;
  double joints_3d_weight = 10.0;
  // lambda_z: the pull of |z|^2 / 2 toward the prior's mean.
  double prior_weight = 1e-4;
  // The decoder evaluates only the primitive-timestamp pairs with at least
  // this blend weight (as training does; 0 = all pairs).
  double negligible_blend_weight = 1e-4;

  // OK when every field is in range; otherwise names the field.
  absl::Status Validate() const;
};

struct RefinementSummary {
  int64_t iterations = 0;     // Adam steps taken.
  int64_t best_iteration = 0; // The returned iterate (0 = the start).
  double initial_loss = 0.0;  // L(z) at the start.
  double final_loss = 0.0;    // L of the returned z.
  double milliseconds = 0.0;
  std::string stop_reason;    // "iterations", "time", "converged", "no budget".
};

// z0 [B, m, D] -> refined z [B, m, D] for `batch`. Gradients are taken with
// respect to z alone: `prior` is not written to (its parameters get no
// .grad), so concurrent calls on one shared model are safe. Evaluate mode (no
// dropout) is the caller's business.
absl::StatusOr<at::Tensor> RefineLatents(MotionPriorImpl& prior, const MotionBatch& batch, const at::Tensor& z0,
                                         const RefinementOptions& options, const body::BodyModel* body,
                                         RefinementSummary* summary);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_LATENT_REFINEMENT_H_
