// File: losses.h
//
// The training objective of METHOD.md, "Losses":
//   L = L_global + w_seg L_segment + lambda_KL L_KL + lambda_reg L_reg
//   L_global  = mean over frames of |theta - theta_GT|^2 + w_gamma |gamma - gamma_GT|^2
//               + lambda_3D |J - J_GT|^2   (22 body joints through the body model, metres,
//                                             summed over joints)
//   L_segment = mean over frames of sum_j G_j(tau) (|rho_j theta_j - theta_GT|^2
//               + w_gamma |rho_j gamma_j - gamma_GT|^2) / m
//   L_KL      = mean over primitives of KL(N(mu, sigma) || N(0, I)) (summed over D)
//   L_reg     = sum_j (delta_j - 1/m)^2
// The displacement term is in metres with its own weight w_gamma rather than in
// the [-1, 1] normalization the encoder's input uses (METHOD.md): normalized by
// the corpus range (~20 m over 5 s of running), a 1 m error cost less than a
// 10 degree joint error, and the first run learned the root path badly
// (validation MPJPE 840 mm after 250 steps). Padded frames count nowhere.
#ifndef MOTIONPRIOR_CORE_MODEL_LOSSES_H_
#define MOTIONPRIOR_CORE_MODEL_LOSSES_H_

#include <ATen/core/Tensor.h>

#include "core/body/body_model.h"
#include "core/model/decoder.h"
#include "core/model/encoder.h"
#include "core/model/motion_batch.h"

namespace motionprior::model {

class MotionPriorImpl;

struct LossWeights {
  double translation = 100.0;  // w_gamma, per m^2: a 10 cm error costs 1, like a ~25 degree joint error.
  double segment = 1.0;   // Weight of L_segment.
  double kl = 1e-4;       // lambda_KL (paper: 1e-4).
  double reg = 0.01;      // lambda_reg (paper: 0.01).
  double joints_3d = 0.0; // lambda_3D (paper: 0 for the first half of training, then 1).
};

struct LossTerms {
  at::Tensor total;
  at::Tensor rotation;     // Global 6D term.
  at::Tensor translation;  // Global displacement term, m^2 (unweighted).
  at::Tensor joints;       // Squared joint error summed over joints (m^2), when a body model is given.
  at::Tensor segment;
  at::Tensor kl;
  at::Tensor reg;
};

// `body` may be null when joints_3d is 0 (the joint term is then skipped).
LossTerms ComputeLosses(const MotionPriorImpl& model, const MotionBatch& target, const EncoderOutput& encoded,
                        const DecoderOutput& decoded, const LossWeights& weights, const body::BodyModel* body);

// Posed joint positions [B, n, 22, 3] (metres) of modelled-joint rotations
// [B, n, 20, 6] and displacement [B, n, 3] on `body` with betas [B, S].
at::Tensor BodyJoints(const body::BodyModel& body, const at::Tensor& betas, const at::Tensor& rotations,
                      const at::Tensor& translation);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_LOSSES_H_
