// File: encoder.h
//
// The motion encoder (METHOD.md, Fig. 2): a motion of n frames at arbitrary
// timestamps -> m Gaussian latent primitives.
//
//   frame token   = Linear(123 -> d)(frame) + Linear(sin/cos(tau))
//   shape token   = Linear(S + 1 -> d)([beta, log T])
//   query tokens  = m learned vectors (+ Linear(sin/cos((i + 1/2) / m)) with
//                   query_time: each query knows its segment's centre)
//   transformer encoder over [queries, shape token, frame tokens] (padding
//   masks for batches of unequal length); the m query outputs give
//   (mu_i, log sigma_i) in R^D.
#ifndef MOTIONPRIOR_CORE_MODEL_ENCODER_H_
#define MOTIONPRIOR_CORE_MODEL_ENCODER_H_

#include <torch/nn/module.h>
#include <torch/nn/modules/container/any.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/transformercoder.h>
#include <torch/nn/modules/transformerlayer.h>
#include <torch/nn/pimpl.h>

#include "core/model/options.h"

namespace motionprior::model {

struct EncoderOutput {
  torch::Tensor mu;         // [B, m, D]
  torch::Tensor log_sigma;  // [B, m, D]
};

class MotionEncoderImpl : public torch::nn::Module {
 public:
  explicit MotionEncoderImpl(const MotionPriorOptions& options);

  // frames [B, n, 123] (normalized), tau [B, n] in [0, 1], padding [B, n] bool
  // (true = padded frame, or undefined when none), betas [B, S], log_duration [B].
  EncoderOutput forward(const torch::Tensor& frames, const torch::Tensor& tau, const torch::Tensor& padding,
                        const torch::Tensor& betas, const torch::Tensor& log_duration);

  MotionPriorOptions options;

 private:
  torch::nn::Linear frame_embedding_ = nullptr;
  torch::nn::Linear time_embedding_ = nullptr;
  torch::nn::Linear shape_embedding_ = nullptr;
  torch::Tensor queries_;
  torch::nn::TransformerEncoder transformer_ = nullptr;
  torch::nn::Linear head_ = nullptr;
};
TORCH_MODULE(MotionEncoder);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_ENCODER_H_
