// File: sequence_prior.h
//
// The learned prior over primitive sequences behind Sample (issue 14; the
// paper's future work): p(z_1 .. z_m | T, beta), the joint distribution of a
// motion's m latent primitives given its duration and body shape.
//
// Form: autoregressive. A causal transformer reads
//   token_i = c(log T, beta) + p_i + (i == 0 ? s : W x_{i-1}),  i = 0 .. m-1
// (c a linear condition embedding, p_i a learned position, s a learned start
// token, x the latents normalized per primitive and dimension by the training
// set's statistics) and its output at position i parameterizes
// p(x_i | x_<i, T, beta) as a mixture of K diagonal Gaussians. The chain rule
// makes the likelihood exact, continuation ("the first k primitives are
// given") exact conditioning, and sampling m small forward passes. Temperature
// scales the components' standard deviations (0 = the most likely
// component's mean at every step).
//
// Why this form (docs/sampling.md has the measurements): with m = 8 tokens an
// autoregressive model is small and trains in minutes on two CPU cores, its
// likelihood is exact (a validation NLL to select on), and conditioning on a
// prefix needs no extra machinery. A flow or latent diffusion would add
// in-betweening but costs tens of network evaluations per sample.
//
// Heavy header (torch/nn): include it from model, train and runtime sources
// only; prior_runtime.h reports it through sequence_prior_metadata.h.
#ifndef MOTIONPRIOR_CORE_MODEL_SEQUENCE_PRIOR_H_
#define MOTIONPRIOR_CORE_MODEL_SEQUENCE_PRIOR_H_

#include <ATen/core/Generator.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/transformercoder.h>
#include <torch/nn/pimpl.h>

#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/model/checkpoint.h"
#include "core/model/sequence_prior_metadata.h"

namespace torch::optim {
class Optimizer;
}

namespace motionprior::model {

class SequencePriorImpl : public torch::nn::Module {
 public:
  explicit SequencePriorImpl(const SequencePriorOptions& options);

  // Per-primitive, per-dimension statistics of the training latents, used to
  // normalize: mean, std [m, D] (std > 0).
  void SetLatentStatistics(const torch::Tensor& mean, const torch::Tensor& std);

  // -log p(z | T, beta) per motion [B], nats, of raw latents z [B, m, D],
  // betas [B, S], log_duration [B] (log seconds).
  torch::Tensor NegativeLogLikelihood(const torch::Tensor& z, const torch::Tensor& betas,
                                      const torch::Tensor& log_duration);

  // Draws raw latents [B, m, D]. `given` [B, k, D] (0 <= k < m, or undefined)
  // are the first k primitives, copied unchanged into the result.
  torch::Tensor Sample(const torch::Tensor& betas, const torch::Tensor& log_duration, const torch::Tensor& given,
                       double temperature, at::Generator generator);

  SequencePriorOptions options;

 private:
  // Mixture parameters of x_i for i = 0 .. L, from the normalized prefix
  // x [B, L, D] (L <= m - 1): logits [B, L+1, K], means and log_std
  // [B, L+1, K, D].
  struct Mixture {
    torch::Tensor log_weights, means, log_std;
  };
  Mixture Predict(const torch::Tensor& x_prefix, const torch::Tensor& betas, const torch::Tensor& log_duration);

  torch::nn::Linear condition_ = nullptr, latent_in_ = nullptr, head_ = nullptr;
  torch::Tensor start_, positions_;
  torch::nn::TransformerEncoder transformer_ = nullptr;
  torch::Tensor latent_mean_, latent_std_;  // buffers [m, D]
};
TORCH_MODULE(SequencePrior);

// Writes the network, its metadata and (when given) the optimizer state to
// `path` atomically.
absl::Status SaveSequencePrior(const std::string& path, SequencePrior& prior, const SequencePriorMetadata& metadata,
                               torch::optim::Optimizer* optimizer = nullptr);

struct LoadedSequencePrior {
  SequencePrior prior = nullptr;
  SequencePriorMetadata metadata;
};
// Checks the file, its architecture and, when `motion_prior` is given, that it
// was trained for exactly that prior (version, training step, body
// fingerprint, m, D and S): another prior's latents mean nothing to it.
absl::StatusOr<LoadedSequencePrior> LoadSequencePrior(const std::string& path,
                                                      const CheckpointMetadata* motion_prior = nullptr);
// The optimizer state saved with SaveSequencePrior; NotFound when there is none.
absl::Status LoadSequencePriorOptimizer(const std::string& path, torch::optim::Optimizer* optimizer);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_SEQUENCE_PRIOR_H_
