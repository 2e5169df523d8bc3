#include "core/model/sequence_prior.h"

#include <torch/torch.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"

namespace motionprior::model {

namespace {

// Keeps the components' spreads in a range where the likelihood and its
// gradient stay finite (normalized units: e^-6 to e^2).
constexpr double kMinLogStd = -6.0, kMaxLogStd = 2.0;

}  // namespace

absl::Status SequencePriorOptions::Validate() const {
  for (const auto& [value, name] :
       {std::pair{num_primitives, "num_primitives"}, std::pair{latent_dim, "latent_dim"},
        std::pair{model_dim, "model_dim"}, std::pair{num_layers, "num_layers"}, std::pair{num_heads, "num_heads"},
        std::pair{feedforward_dim, "feedforward_dim"}, std::pair{num_components, "num_components"}}) {
    if (value <= 0) return absl::InvalidArgumentError(absl::StrCat(name, " must be positive, got ", value));
  }
  if (num_primitives < 2) {
    return absl::InvalidArgumentError(absl::StrCat("num_primitives must be >= 2, got ", num_primitives));
  }
  if (model_dim % num_heads != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("model_dim (", model_dim, ") must be divisible by num_heads (", num_heads, ")"));
  }
  if (num_betas < 0 || num_betas > 300) {
    return absl::InvalidArgumentError(absl::StrCat("num_betas must be in [0, 300], got ", num_betas));
  }
  if (!(dropout >= 0.0 && dropout < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("dropout must be in [0, 1), got ", dropout));
  }
  return absl::OkStatus();
}

std::string SequencePriorOptions::ToJson() const {
  const nlohmann::json j = {{"num_primitives", num_primitives}, {"latent_dim", latent_dim},
                            {"num_betas", num_betas},           {"model_dim", model_dim},
                            {"num_layers", num_layers},         {"num_heads", num_heads},
                            {"feedforward_dim", feedforward_dim}, {"dropout", dropout},
                            {"num_components", num_components}};
  return j.dump();
}

absl::StatusOr<SequencePriorOptions> SequencePriorOptions::FromJson(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::InvalidArgumentError("sequence prior options: not a JSON object");
  }
  SequencePriorOptions o;
  try {
    o.num_primitives = j.at("num_primitives").get<int64_t>();
    o.latent_dim = j.at("latent_dim").get<int64_t>();
    o.num_betas = j.at("num_betas").get<int64_t>();
    o.model_dim = j.at("model_dim").get<int64_t>();
    o.num_layers = j.at("num_layers").get<int64_t>();
    o.num_heads = j.at("num_heads").get<int64_t>();
    o.feedforward_dim = j.at("feedforward_dim").get<int64_t>();
    o.dropout = j.at("dropout").get<double>();
    o.num_components = j.at("num_components").get<int64_t>();
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("sequence prior options: ", e.what()));
  }
  if (absl::Status s = o.Validate(); !s.ok()) return s;
  return o;
}

SequencePriorImpl::SequencePriorImpl(const SequencePriorOptions& opts) : options(opts) {
  const int64_t d = options.model_dim, m = options.num_primitives, D = options.latent_dim;
  condition_ = register_module("condition", torch::nn::Linear(options.num_betas + 1, d));
  latent_in_ = register_module("latent_in", torch::nn::Linear(D, d));
  start_ = register_parameter("start", torch::randn({d}) * 0.02);
  positions_ = register_parameter("positions", torch::randn({m, d}) * 0.02);
  auto layer = torch::nn::TransformerEncoderLayer(torch::nn::TransformerEncoderLayerOptions(d, options.num_heads)
                                                      .dim_feedforward(options.feedforward_dim)
                                                      .dropout(options.dropout)
                                                      .activation(torch::kGELU));
  transformer_ = register_module(
      "transformer", torch::nn::TransformerEncoder(torch::nn::TransformerEncoderOptions(layer, options.num_layers)));
  const int64_t k = options.num_components;
  head_ = register_module("head", torch::nn::Linear(d, k * (1 + 2 * D)));
  {
    // Start every component near N(0, I) in the normalized space, with means
    // spread a little so that they do not stay identical.
    torch::NoGradGuard no_grad;
    head_->weight.mul_(0.1);
    head_->bias.zero_();
    head_->bias.narrow(0, k, k * D).normal_(0.0, 0.5);
  }
  latent_mean_ = register_buffer("latent_mean", torch::zeros({m, D}));
  latent_std_ = register_buffer("latent_std", torch::ones({m, D}));
}

void SequencePriorImpl::SetLatentStatistics(const torch::Tensor& mean, const torch::Tensor& std) {
  torch::NoGradGuard no_grad;
  latent_mean_.copy_(mean);
  latent_std_.copy_(std.clamp_min(1e-6));
}

SequencePriorImpl::Mixture SequencePriorImpl::Predict(const torch::Tensor& x_prefix, const torch::Tensor& betas,
                                                      const torch::Tensor& log_duration) {
  const int64_t batch = betas.size(0), d = options.model_dim, D = options.latent_dim, k = options.num_components;
  const int64_t length = x_prefix.defined() ? x_prefix.size(1) : 0;
  const torch::Tensor condition = condition_(torch::cat({betas, log_duration.unsqueeze(-1)}, -1)).unsqueeze(1);
  torch::Tensor inputs = start_.view({1, 1, d}).expand({batch, 1, d});
  if (length > 0) inputs = torch::cat({inputs, latent_in_(x_prefix)}, 1);
  const torch::Tensor tokens = (inputs + condition + positions_.narrow(0, 0, length + 1).unsqueeze(0)).transpose(0, 1);
  // Causal: token i attends to tokens 0 .. i.
  const torch::Tensor mask =
      torch::full({length + 1, length + 1}, -std::numeric_limits<float>::infinity(), tokens.options()).triu(1);
  const torch::Tensor hidden = transformer_->forward(tokens, mask).transpose(0, 1);  // [B, L+1, d]
  const torch::Tensor out = head_(hidden);
  Mixture mixture;
  mixture.log_weights = torch::log_softmax(out.narrow(-1, 0, k), -1);
  mixture.means = out.narrow(-1, k, k * D).view({batch, length + 1, k, D});
  mixture.log_std = out.narrow(-1, k + k * D, k * D).view({batch, length + 1, k, D}).clamp(kMinLogStd, kMaxLogStd);
  return mixture;
}

torch::Tensor SequencePriorImpl::NegativeLogLikelihood(const torch::Tensor& z, const torch::Tensor& betas,
                                                       const torch::Tensor& log_duration) {
  const int64_t m = options.num_primitives, D = options.latent_dim;
  const torch::Tensor x = (z - latent_mean_) / latent_std_;  // [B, m, D]
  const Mixture mix = Predict(x.narrow(1, 0, m - 1), betas, log_duration);
  const torch::Tensor centred = (x.unsqueeze(2) - mix.means) * torch::exp(-mix.log_std);  // [B, m, K, D]
  const torch::Tensor component =
      -0.5 * centred.square().sum(-1) - mix.log_std.sum(-1) - 0.5 * D * std::log(2.0 * M_PI);  // [B, m, K]
  // The normalization's log-determinant makes this the density of the raw
  // latents, comparable with N(0, I)'s.
  return -torch::logsumexp(mix.log_weights + component, -1).sum(-1) + latent_std_.log().sum();
}

torch::Tensor SequencePriorImpl::Sample(const torch::Tensor& betas, const torch::Tensor& log_duration,
                                        const torch::Tensor& given, double temperature, at::Generator generator) {
  const int64_t batch = betas.size(0), m = options.num_primitives, D = options.latent_dim;
  torch::Tensor x = given.defined() && given.size(1) > 0 ? (given - latent_mean_.narrow(0, 0, given.size(1))) /
                                                                latent_std_.narrow(0, 0, given.size(1))
                                                          : torch::Tensor();
  const torch::Tensor rows = torch::arange(batch, torch::kLong);
  for (int64_t i = x.defined() ? x.size(1) : 0; i < m; ++i) {
    const Mixture mix = Predict(x, betas, log_duration);
    const torch::Tensor log_weights = mix.log_weights.select(1, i);  // [B, K]
    const torch::Tensor component = temperature > 0 ? at::multinomial(log_weights.exp(), 1, false, generator).squeeze(1)
                                                    : log_weights.argmax(-1);
    const torch::Tensor mean = mix.means.select(1, i).index({rows, component});  // [B, D]
    const torch::Tensor std = mix.log_std.select(1, i).index({rows, component}).exp();
    torch::Tensor next = mean;
    if (temperature > 0) next = mean + temperature * std * at::normal(0.0, 1.0, {batch, D}, generator);
    x = x.defined() ? torch::cat({x, next.unsqueeze(1)}, 1) : next.unsqueeze(1);
  }
  torch::Tensor z = x * latent_std_ + latent_mean_;
  // Given primitives come back bit for bit, not through the normalization's round-off.
  if (given.defined() && given.size(1) > 0) z.narrow(1, 0, given.size(1)).copy_(given);
  return z;
}

}  // namespace motionprior::model
