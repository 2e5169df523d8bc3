// File: motion_prior.h
//
// MotionPrior: the encoder and decoder together with the normalization the
// checkpoint carries (root displacement range per axis, mapped to [-1, 1]).
//
//   MotionPrior model(options);
//   auto enc = model->Encode(batch);                          // mu, log sigma
//   auto dec = model->Decode(enc.mu, batch.betas, log T, tau); // poses at tau
#ifndef MOTIONPRIOR_CORE_MODEL_MOTION_PRIOR_H_
#define MOTIONPRIOR_CORE_MODEL_MOTION_PRIOR_H_

#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>

#include "core/model/decoder.h"
#include "core/model/encoder.h"
#include "core/model/motion_batch.h"
#include "core/model/options.h"

namespace motionprior::model {

class MotionPriorImpl : public torch::nn::Module {
 public:
  explicit MotionPriorImpl(const MotionPriorOptions& options);

  // Sets the root displacement values (metres, per axis) that map to -1 and +1
  // in the encoder's input and the decoder's output (training sets them to
  // mean -/+ one standard deviation).
  void SetTranslationRange(const torch::Tensor& low, const torch::Tensor& high);
  // [..., 3] metres -> [..., 3] normalized.
  torch::Tensor NormalizeTranslation(const torch::Tensor& metres) const;
  // Per-axis factor d(normalized)/d(metres), [3].
  torch::Tensor TranslationScale() const;

  EncoderOutput Encode(const MotionBatch& batch);
  // `negligible_weight`: MotionDecoderImpl::forward's sparse pairs (0 = all).
  DecoderOutput Decode(const torch::Tensor& z, const torch::Tensor& betas, const torch::Tensor& duration,
                       const torch::Tensor& tau, double negligible_weight = 0.0);
  // Inference: one motion (z [m, D], betas [S], duration [] seconds, tau [n])
  // through MotionDecoderImpl::DecodeSparse with this model's normalization.
  SparseDecoderOutput DecodeSparse(const torch::Tensor& z, const torch::Tensor& betas, const torch::Tensor& duration,
                                   const torch::Tensor& tau, double negligible_weight);

  MotionPriorOptions options;
  MotionEncoder encoder = nullptr;
  MotionDecoder decoder = nullptr;
  torch::Tensor translation_low;   // buffer [3]
  torch::Tensor translation_high;  // buffer [3]
};
TORCH_MODULE(MotionPrior);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_MOTION_PRIOR_H_
