#include "core/model/motion_prior.h"

#include <torch/torch.h>

namespace motionprior::model {

MotionPriorImpl::MotionPriorImpl(const MotionPriorOptions& opts) : options(opts) {
  encoder = register_module("encoder", MotionEncoder(options));
  decoder = register_module("decoder", MotionDecoder(options));
  translation_low = register_buffer("translation_low", torch::full({3}, -1.0));
  translation_high = register_buffer("translation_high", torch::full({3}, 1.0));
}

void MotionPriorImpl::SetTranslationRange(const torch::Tensor& low, const torch::Tensor& high) {
  torch::NoGradGuard no_grad;
  // Guard against a degenerate axis (e.g. a corpus that never moves in y).
  const torch::Tensor span = (high - low).clamp_min(1e-3);
  translation_low.copy_(low);
  translation_high.copy_(low + span);
}

torch::Tensor MotionPriorImpl::TranslationScale() const { return 2.0 / (translation_high - translation_low); }

torch::Tensor MotionPriorImpl::NormalizeTranslation(const torch::Tensor& metres) const {
  return (metres - translation_low) * TranslationScale() - 1.0;
}

EncoderOutput MotionPriorImpl::Encode(const MotionBatch& batch) {
  const torch::Tensor frames =
      torch::cat({batch.rotations.flatten(-2), NormalizeTranslation(batch.translation)}, -1);  // [B, n, 123]
  return encoder(frames, batch.tau, batch.padding, batch.betas, batch.duration.log());
}

DecoderOutput MotionPriorImpl::Decode(const torch::Tensor& z, const torch::Tensor& betas,
                                      const torch::Tensor& duration, const torch::Tensor& tau,
                                      double negligible_weight) {
  return decoder->forward(z, betas, duration.log(), tau, (translation_high + translation_low) / 2,
                          (translation_high - translation_low) / 2, negligible_weight);
}

SparseDecoderOutput MotionPriorImpl::DecodeSparse(const torch::Tensor& z, const torch::Tensor& betas,
                                                  const torch::Tensor& duration, const torch::Tensor& tau,
                                                  double negligible_weight) {
  return decoder->DecodeSparse(z, betas, duration.log(), tau, (translation_high + translation_low) / 2,
                               (translation_high - translation_low) / 2, negligible_weight);
}

}  // namespace motionprior::model
