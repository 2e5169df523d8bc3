// File: decoder.h
//
// The temporally implicit decoder (METHOD.md, Fig. 3). For each primitive i
// (shared weights):
//   MLP_seg(z_i, beta, log T)            -> duration logit, rho_i = (angle about
//                                           Y, translation)
//   MLP_motion(z_i, beta, log T, F(tau), F(u_i)) -> theta_i(tau) (20 x 6D) and
//                                           gamma_i(tau) (metres), u_i the
//                                           segment-local time (tau - Delta_i)/delta_i
// delta = softmax(logits) (or 1/m with fixed segmentation), Delta_i = sum_{j<i}
// delta_j, centre c_i = Delta_i + delta_i / 2, Gaussian masks
// G_i(tau) = exp(-((tau - c_i) / (delta_i / 2))^2), and the blend
//   theta(tau) = GS(sum_i G_i (rho_i * theta_i) / sum_i G_i),  gamma likewise.
// The blend weights are computed as a softmax of log G_i, which is the same
// ratio without underflow far from every centre.
#ifndef MOTIONPRIOR_CORE_MODEL_DECODER_H_
#define MOTIONPRIOR_CORE_MODEL_DECODER_H_

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include "core/model/options.h"

namespace motionprior::model {

struct DecoderOutput {
  torch::Tensor rotations;              // [B, n, 20, 6], orthonormalized.
  torch::Tensor translation;            // [B, n, 3], metres.
  torch::Tensor primitive_rotations;    // [B, m, n, 20, 6], rho_i * theta_i, orthonormalized.
  torch::Tensor primitive_translation;  // [B, m, n, 3], rho_i * gamma_i.
  torch::Tensor gaussians;              // [B, m, n], G_i(tau) (0 for pairs a sparse forward left out).
  torch::Tensor blend_weights;          // [B, m, n], G_i / sum_j G_j (sums to 1 over m).
  torch::Tensor durations;              // [B, m], delta_i (sums to 1).
  torch::Tensor starts;                 // [B, m], Delta_i.
};

// One motion decoded by DecodeSparse (inference).
struct SparseDecoderOutput {
  torch::Tensor rotations;    // [n, 20, 6], orthonormalized.
  torch::Tensor translation;  // [n, 3], metres.
  // (primitive, timestamp) pairs the motion MLP evaluated, of m * n.
  int64_t evaluated_pairs = 0;
};

class MotionDecoderImpl : public torch::nn::Module {
 public:
  explicit MotionDecoderImpl(const MotionPriorOptions& options);

  // z [B, m, D], betas [B, S], log_duration [B], tau [B, n] (any values; the
  // clip spans [0, 1]). The network's displacement outputs are in normalized
  // units; `translation_centre` and `translation_scale` [3] (metres, metres per
  // unit) map them to metres, so several metres of travel need no large
  // weights.
  //
  // `negligible_weight` > 0 (training's sparse pairs): the motion MLP runs only
  // for the (primitive, timestamp) pairs whose blend weight is at least that
  // (about 3 of 8 at 1e-4); the others output zero, drop out of the blend
  // (the kept weights renormalized) and out of `gaussians`. 0: every pair.
  DecoderOutput forward(const torch::Tensor& z, const torch::Tensor& betas, const torch::Tensor& log_duration,
                        const torch::Tensor& tau, const torch::Tensor& translation_centre,
                        const torch::Tensor& translation_scale, double negligible_weight = 0.0);

  // Inference only (decoder_inference.cc; call under NoGradGuard): the
  // blended poses of forward() for one motion, z [m, D], betas [S],
  // log_duration [] and tau [n] (float), evaluating the motion MLP only for
  // the (primitive, timestamp) pairs whose blend weight G_i / sum_j G_j is at
  // least `negligible_weight`, the kept weights renormalized. Far from its
  // centre a mask falls off like exp(-(distance / half width)^2), so a few
  // primitives remain around a timestamp instead of m (about 3 of the shipped
  // prior's 8 at 1e-7); the poses move by less than (m - 1) x
  // negligible_weight x the spread of the primitives' poses.
  // 0 keeps every pair (forward() to round-off). Everything but the matrix
  // products is plain loops (per-op dispatch cost more than the arithmetic at
  // these sizes), and the result depends on this motion alone.
  SparseDecoderOutput DecodeSparse(const torch::Tensor& z, const torch::Tensor& betas,
                                   const torch::Tensor& log_duration, const torch::Tensor& tau,
                                   const torch::Tensor& translation_centre, const torch::Tensor& translation_scale,
                                   double negligible_weight);

  // Only the segmentation: durations delta [B, m] and rho parameters [B, m, 4]
  // (angle, translation).
  std::pair<torch::Tensor, torch::Tensor> Segment(const torch::Tensor& conditioning);

  MotionPriorOptions options;

 private:
  torch::nn::Linear seg_in_ = nullptr;
  torch::nn::Linear seg_hidden_ = nullptr;
  torch::nn::Linear seg_out_ = nullptr;
  torch::nn::Linear motion_code_ = nullptr;  // Per-primitive part of the first layer.
  torch::nn::Linear motion_time_ = nullptr;  // Per-timestamp part of the first layer.
  torch::nn::ModuleList motion_hidden_ = nullptr;
  torch::nn::Linear motion_out_ = nullptr;
};
TORCH_MODULE(MotionDecoder);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_DECODER_H_
