#include "core/model/encoder.h"

#include <torch/torch.h>

#include "core/model/time_features.h"

namespace motionprior::model {

MotionEncoderImpl::MotionEncoderImpl(const MotionPriorOptions& opts) : options(opts) {
  const int64_t d = options.model_dim;
  frame_embedding_ = register_module("frame_embedding", torch::nn::Linear(kFrameFeatures, d));
  time_embedding_ = register_module("time_embedding", torch::nn::Linear(d, d));
  shape_embedding_ = register_module("shape_embedding", torch::nn::Linear(options.num_betas + 1, d));
  queries_ = register_parameter("queries", torch::randn({options.num_primitives, d}) * 0.02);
  auto layer = torch::nn::TransformerEncoderLayer(torch::nn::TransformerEncoderLayerOptions(d, options.num_heads)
                                                      .dim_feedforward(options.feedforward_dim)
                                                      .dropout(options.dropout)
                                                      .activation(torch::kGELU));
  transformer_ = register_module(
      "transformer", torch::nn::TransformerEncoder(torch::nn::TransformerEncoderOptions(layer, options.num_layers)));
  head_ = register_module("head", torch::nn::Linear(d, 2 * options.latent_dim));
}

EncoderOutput MotionEncoderImpl::forward(const torch::Tensor& frames, const torch::Tensor& tau,
                                         const torch::Tensor& padding, const torch::Tensor& betas,
                                         const torch::Tensor& log_duration) {
  const int64_t batch = frames.size(0), m = options.num_primitives;
  auto time_tokens = [&](const torch::Tensor& t) {
    return time_embedding_(SinusoidalEncoding(t, options.model_dim, options.time_min_cycles, options.time_max_cycles));
  };
  const torch::Tensor frame_tokens = frame_embedding_(frames) + time_tokens(tau);  // [B, n, d]
  const torch::Tensor shape_token =
      shape_embedding_(torch::cat({betas, log_duration.unsqueeze(-1)}, -1)).unsqueeze(1);  // [B, 1, d]
  torch::Tensor queries = queries_;
  if (options.query_time) {
    // Segment centres (i + 1/2) / m in the frames' time encoding.
    queries = queries + time_tokens((torch::arange(m, frames.options()) + 0.5) / m);
  }
  const torch::Tensor query_tokens = queries.unsqueeze(0).expand({batch, m, options.model_dim});
  // libtorch 1.13's transformer is sequence-first: [S, B, d].
  const torch::Tensor tokens = torch::cat({query_tokens, shape_token, frame_tokens}, 1).transpose(0, 1);
  torch::Tensor key_padding;
  if (padding.defined()) {
    key_padding = torch::cat({torch::zeros({batch, m + 1}, padding.options()), padding}, 1);
  }
  const torch::Tensor encoded = transformer_->forward(tokens, /*src_mask=*/torch::Tensor(), key_padding).transpose(0, 1);
  const torch::Tensor out = head_(encoded.narrow(1, 0, m));  // [B, m, 2D]
  return {out.narrow(-1, 0, options.latent_dim), out.narrow(-1, options.latent_dim, options.latent_dim)};
}

}  // namespace motionprior::model
