#include "core/model/decoder.h"

#include <torch/torch.h>

#include <limits>

#include "core/geometry/rotations.h"
#include "core/model/motion_batch.h"
#include "core/model/time_features.h"

namespace motionprior::model {
namespace {

constexpr int64_t kJoints = 20;

torch::Tensor Orthonormalize6D(const torch::Tensor& six_d) {
  return geometry::MatrixToSixD(geometry::SixDToMatrix(six_d));
}

}  // namespace

MotionDecoderImpl::MotionDecoderImpl(const MotionPriorOptions& opts) : options(opts) {
  const int64_t cond = options.latent_dim + options.num_betas + 1;
  const int64_t w = options.decoder_width;
  const int64_t time_features = 2 * FourierFeatureSize(options.num_frequencies);
  seg_in_ = register_module("seg_in", torch::nn::Linear(cond, w / 2));
  seg_hidden_ = register_module("seg_hidden", torch::nn::Linear(w / 2, w / 2));
  seg_out_ = register_module("seg_out", torch::nn::Linear(w / 2, 5));
  motion_code_ = register_module("motion_code", torch::nn::Linear(cond, w));
  motion_time_ = register_module("motion_time", torch::nn::Linear(time_features, w));
  motion_hidden_ = register_module("motion_hidden", torch::nn::ModuleList());
  for (int64_t i = 1; i < options.decoder_layers; ++i) motion_hidden_->push_back(torch::nn::Linear(w, w));
  motion_out_ = register_module("motion_out", torch::nn::Linear(w, kFrameFeatures));
  // Start near "rest pose, no rigid offset": small output layers, so early
  // training is not fighting random rotations.
  torch::NoGradGuard no_grad;
  seg_out_->weight.mul_(0.01);
  seg_out_->bias.zero_();
  motion_out_->weight.mul_(0.1);
  motion_out_->bias.zero_();
}

std::pair<torch::Tensor, torch::Tensor> MotionDecoderImpl::Segment(const torch::Tensor& conditioning) {
  const torch::Tensor seg = seg_out_(torch::gelu(seg_hidden_(torch::gelu(seg_in_(conditioning)))));  // [B, m, 5]
  const int64_t m = options.num_primitives;
  torch::Tensor durations;
  if (options.fixed_segmentation) {
    durations = torch::full({conditioning.size(0), m}, 1.0 / m, conditioning.options());
  } else {
    durations = torch::softmax(seg.select(-1, 0), -1);
  }
  return {durations, seg.narrow(-1, 1, 4)};
}

DecoderOutput MotionDecoderImpl::forward(const torch::Tensor& z, const torch::Tensor& betas,
                                         const torch::Tensor& log_duration, const torch::Tensor& tau,
                                         const torch::Tensor& translation_centre,
                                         const torch::Tensor& translation_scale, double negligible_weight) {
  const int64_t batch = z.size(0), m = options.num_primitives, n = tau.size(1);
  const torch::Tensor conditioning =
      torch::cat({z, betas.unsqueeze(1).expand({batch, m, betas.size(-1)}),
                  log_duration.view({batch, 1, 1}).expand({batch, m, 1})},
                 -1);  // [B, m, D + S + 1]
  auto [durations, rigid] = Segment(conditioning);
  const torch::Tensor starts = torch::cumsum(durations, -1) - durations;
  const torch::Tensor centres = starts + durations / 2;

  const torch::Tensor t = tau.unsqueeze(1);  // [B, 1, n]
  const torch::Tensor half = (durations / 2).unsqueeze(-1).clamp_min(1e-4);  // [B, m, 1]
  const torch::Tensor log_gaussians = -((t - centres.unsqueeze(-1)) / half).square();  // [B, m, n]
  // Segment-local time, clamped: outside [-1, 2] the masks are ~0 anyway.
  const torch::Tensor local = ((t - starts.unsqueeze(-1)) / (2 * half)).clamp(-1.0, 2.0);

  const torch::Tensor time_features = torch::cat({FourierFeatures(t.expand({batch, m, n}), options.num_frequencies),
                                                  FourierFeatures(local, options.num_frequencies)},
                                                 -1);  // [B, m, n, F]
  auto motion_mlp = [&](torch::Tensor h) {
    h = torch::gelu(h);
    for (const auto& layer : *motion_hidden_) h = torch::gelu(layer->as<torch::nn::Linear>()->forward(h));
    return motion_out_(h);
  };
  torch::Tensor out;  // [B, m, n, 123]
  torch::Tensor log_weights = log_gaussians;
  if (negligible_weight > 0) {
    // Only the pairs whose blend weight matters go through the MLP; the
    // others give a zero output and take no part in the blend (their weights
    // are dropped and the rest renormalized), as in DecodeSparse.
    const torch::Tensor kept = torch::softmax(log_gaussians, 1).detach() >= negligible_weight;  // [B, m, n]
    const torch::Tensor pairs = kept.flatten().nonzero().squeeze(-1);                            // [P]
    const torch::Tensor code_rows = torch::div(pairs, n, "floor");                               // b * m + i
    const torch::Tensor h = motion_code_(conditioning).flatten(0, 1).index_select(0, code_rows) +
                            motion_time_(time_features.flatten(0, 2).index_select(0, pairs));
    out = torch::zeros({batch * m * n, kFrameFeatures}, z.options())
              .index_copy(0, pairs, motion_mlp(h))
              .view({batch, m, n, kFrameFeatures});
    log_weights = log_gaussians.masked_fill(kept.logical_not(), -std::numeric_limits<float>::infinity());
  } else {
    out = motion_mlp(motion_code_(conditioning).unsqueeze(2) + motion_time_(time_features));
  }

  const torch::Tensor identity = torch::tensor({1.0, 0.0, 0.0, 0.0, 1.0, 0.0}, out.options());
  // split: its backward is one cat, where two narrows would each zero-fill a gradient the size of `out`.
  const std::vector<torch::Tensor> parts = out.split_with_sizes({kJoints * 6, 3}, -1);
  const torch::Tensor raw_rotations = parts[0].unflatten(-1, {kJoints, 6}) + identity;
  const torch::Tensor raw_translation = translation_centre + translation_scale * parts[1];
  const torch::Tensor angle = rigid.select(-1, 0).unsqueeze(-1);   // [B, m, 1], broadcast over n.
  const torch::Tensor offset = translation_scale * rigid.narrow(-1, 1, 3).unsqueeze(2);  // [B, m, 1, 3]
  auto [rotations_i, turned_translation] = RotateRootAboutVertical(raw_rotations, raw_translation, angle);
  const torch::Tensor translation_i = turned_translation + offset;
  const torch::Tensor weights = torch::softmax(log_weights, 1);  // [B, m, n]

  DecoderOutput result;
  result.rotations = Orthonormalize6D((weights.unsqueeze(-1).unsqueeze(-1) * rotations_i).sum(1));
  result.translation = (weights.unsqueeze(-1) * translation_i).sum(1);
  result.primitive_rotations = Orthonormalize6D(rotations_i);
  result.primitive_translation = translation_i;
  // Pairs left out count nowhere, the segment loss included.
  result.gaussians = log_weights.exp();
  result.blend_weights = weights;
  result.durations = durations;
  result.starts = starts;
  return result;
}

}  // namespace motionprior::model
