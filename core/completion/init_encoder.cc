#include "core/completion/init_encoder.h"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "absl/strings/str_cat.h"
#include "core/model/module_archive.h"
#include "core/model/time_features.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::completion {
namespace {

constexpr const char* kFormatTag = "motionprior-init-encoder";
constexpr int64_t kFormatVersion = 1;

}  // namespace

absl::Status InitEncoderOptions::Validate() const {
  for (const auto& [value, name] :
       {std::pair{num_primitives, "num_primitives"}, std::pair{latent_dim, "latent_dim"},
        std::pair{model_dim, "model_dim"}, std::pair{num_layers, "num_layers"}, std::pair{num_heads, "num_heads"},
        std::pair{feedforward_dim, "feedforward_dim"}, std::pair{point_width, "point_width"},
        std::pair{points_per_frame, "points_per_frame"}}) {
    if (value <= 0) return absl::InvalidArgumentError(absl::StrCat(name, " must be positive, got ", value));
  }
  if (num_betas < 0) return absl::InvalidArgumentError(absl::StrCat("num_betas must be >= 0, got ", num_betas));
  if (model_dim % num_heads != 0 || model_dim % 2 != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("model_dim (", model_dim, ") must be even and divisible by num_heads (", num_heads, ")"));
  }
  if (!(dropout >= 0.0 && dropout < 1.0)) {
    return absl::InvalidArgumentError(absl::StrCat("dropout must be in [0, 1), got ", dropout));
  }
  return absl::OkStatus();
}

std::string InitEncoderOptions::ToJson() const {
  return nlohmann::json{{"num_primitives", num_primitives}, {"latent_dim", latent_dim},
                        {"num_betas", num_betas},           {"model_dim", model_dim},
                        {"num_layers", num_layers},         {"num_heads", num_heads},
                        {"feedforward_dim", feedforward_dim}, {"point_width", point_width},
                        {"points_per_frame", points_per_frame}, {"dropout", dropout}}
      .dump();
}

absl::StatusOr<InitEncoderOptions> InitEncoderOptions::FromJson(const std::string& json) {
  const nlohmann::json j = nlohmann::json::parse(json, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return absl::InvalidArgumentError("init encoder options: not a JSON object");
  InitEncoderOptions o;
  try {
    o.num_primitives = j.at("num_primitives").get<int64_t>();
    o.latent_dim = j.at("latent_dim").get<int64_t>();
    o.num_betas = j.at("num_betas").get<int64_t>();
    o.model_dim = j.at("model_dim").get<int64_t>();
    o.num_layers = j.at("num_layers").get<int64_t>();
    o.num_heads = j.at("num_heads").get<int64_t>();
    o.feedforward_dim = j.at("feedforward_dim").get<int64_t>();
    o.point_width = j.at("point_width").get<int64_t>();
    o.points_per_frame = j.at("points_per_frame").get<int64_t>();
    o.dropout = j.value("dropout", 0.0);
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("init encoder options: ", e.what()));
  }
  MP_RETURN_IF_ERROR(o.Validate());
  return o;
}

namespace {

// R_y(angle) applied to points [..., 3]: takes +Z to (sin a, 0, cos a), the
// direction a body with heading a faces. `angle` broadcasts against [...].
torch::Tensor TurnAboutVertical(const torch::Tensor& points, const torch::Tensor& angle) {
  const torch::Tensor c = angle.cos(), s = angle.sin();
  const torch::Tensor x = points.select(-1, 0), y = points.select(-1, 1), z = points.select(-1, 2);
  return torch::stack({c * x + s * z, y, -s * x + c * z}, -1);
}

}  // namespace

InitEncoderInput WithFacing(const InitEncoderInput& input, double facing) {
  InitEncoderInput out = input;
  const torch::Tensor delta = (torch::full_like(input.facing, facing) - input.facing).view({-1, 1, 1});
  out.points = TurnAboutVertical(input.points, -delta);
  out.facing = torch::full_like(input.facing, facing);
  return out;
}

InitEncoderInput MakeInitEncoderInput(const std::vector<torch::Tensor>& clouds, const std::vector<double>& timestamps,
                                      int64_t points_per_frame, uint64_t seed, double facing) {
  const int64_t n = static_cast<int64_t>(clouds.size());
  TORCH_CHECK(n >= 2 && static_cast<int64_t>(timestamps.size()) == n, "need >= 2 clouds with one timestamp each");
  const double t0 = timestamps.front(), duration = timestamps.back() - timestamps.front();
  TORCH_CHECK(duration > 0, "timestamps must span a positive duration");
  std::mt19937_64 rng(seed);
  InitEncoderInput input;
  input.points = torch::empty({1, n, points_per_frame, 3}, torch::kFloat);
  input.tau = torch::empty({1, n}, torch::kFloat);
  for (int64_t f = 0; f < n; ++f) {
    const torch::Tensor cloud = clouds[f].to(torch::kFloat);
    const int64_t p = cloud.size(0);
    std::vector<int64_t> pick(static_cast<size_t>(points_per_frame));
    if (p >= points_per_frame) {
      // A uniform random subset: partial Fisher-Yates over the indices.
      std::vector<int64_t> all(static_cast<size_t>(p));
      for (int64_t i = 0; i < p; ++i) all[i] = i;
      for (int64_t i = 0; i < points_per_frame; ++i) {
        std::uniform_int_distribution<int64_t> d(i, p - 1);
        std::swap(all[i], all[d(rng)]);
        pick[i] = all[i];
      }
    } else {
      // Every point at least once, then repeats: max-pooling is unchanged by repeats.
      for (int64_t i = 0; i < points_per_frame; ++i) pick[i] = i % p;
    }
    input.points[0][f].copy_(cloud.index_select(0, torch::tensor(pick, torch::kLong)));
    input.tau[0][f] = static_cast<float>((timestamps[f] - t0) / duration);
  }
  torch::Tensor centroid = clouds[0].to(torch::kFloat).mean(0);
  centroid[1] = 0.0f;
  input.points = TurnAboutVertical(input.points - centroid, torch::full({}, -facing, torch::kFloat));
  input.centroid = centroid.unsqueeze(0);
  input.facing = torch::full({1}, facing, torch::kFloat);
  input.padding = torch::zeros({1, n}, torch::kBool);
  input.log_duration = torch::full({1}, std::log(duration), torch::kFloat);
  return input;
}

InitEncoderInput StackInitEncoderInputs(const std::vector<InitEncoderInput>& inputs) {
  TORCH_CHECK(!inputs.empty(), "no inputs to stack");
  int64_t n = 0;
  for (const auto& in : inputs) n = std::max(n, in.tau.size(1));
  const int64_t b = static_cast<int64_t>(inputs.size()), p = inputs[0].points.size(2);
  InitEncoderInput out;
  out.points = torch::zeros({b, n, p, 3}, torch::kFloat);
  out.tau = torch::ones({b, n}, torch::kFloat);
  out.padding = torch::ones({b, n}, torch::kBool);
  std::vector<torch::Tensor> log_duration, centroid, facing;
  for (int64_t i = 0; i < b; ++i) {
    const InitEncoderInput& in = inputs[i];
    const int64_t k = in.tau.size(1);
    out.points[i].narrow(0, 0, k).copy_(in.points[0]);
    out.tau[i].narrow(0, 0, k).copy_(in.tau[0]);
    out.padding[i].narrow(0, 0, k).copy_(in.padding[0]);
    log_duration.push_back(in.log_duration);
    centroid.push_back(in.centroid);
    facing.push_back(in.facing);
  }
  out.log_duration = torch::cat(log_duration);
  out.centroid = torch::cat(centroid);
  out.facing = torch::cat(facing);
  return out;
}

InitEncoderImpl::InitEncoderImpl(const InitEncoderOptions& opts) : options(opts) {
  const int64_t d = options.model_dim, w = options.point_width;
  point_in_ = register_module("point_in", torch::nn::Linear(3, w));
  point_hidden_ = register_module("point_hidden", torch::nn::Linear(w, 2 * w));
  point_out_ = register_module("point_out", torch::nn::Linear(2 * w, d));
  time_embedding_ = register_module("time_embedding", torch::nn::Linear(d, d));
  duration_embedding_ = register_module("duration_embedding", torch::nn::Linear(1, d));
  queries_ = register_parameter("queries", torch::randn({options.num_primitives, d}) * 0.02);
  global_query_ = register_parameter("global_query", torch::randn({d}) * 0.02);
  auto layer = torch::nn::TransformerEncoderLayer(torch::nn::TransformerEncoderLayerOptions(d, options.num_heads)
                                                      .dim_feedforward(options.feedforward_dim)
                                                      .dropout(options.dropout)
                                                      .activation(torch::kGELU));
  transformer_ = register_module(
      "transformer", torch::nn::TransformerEncoder(torch::nn::TransformerEncoderOptions(layer, options.num_layers)));
  latent_head_ = register_module("latent_head", torch::nn::Linear(d, options.latent_dim));
  // betas, (cos, sin) of the residual heading, origin offset (x, z) from the
  // centroid in the turned frame.
  global_head_ = register_module("global_head", torch::nn::Linear(d, options.num_betas + 4));
}

InitEncoderOutput InitEncoderImpl::forward(const InitEncoderInput& input) {
  const int64_t b = input.points.size(0), m = options.num_primitives, d = options.model_dim;
  // PointNet: the same MLP on every point, then a max over the frame's points
  // (order-invariant, any count).
  torch::Tensor h = torch::gelu(point_in_(input.points));
  h = torch::gelu(point_hidden_(h));
  const torch::Tensor frame_tokens =
      std::get<0>(point_out_(h).max(2)) + time_embedding_(model::SinusoidalEncoding(input.tau, d));  // [B, n, d]
  const torch::Tensor global_token =
      (global_query_ + duration_embedding_(input.log_duration.unsqueeze(-1))).unsqueeze(1);  // [B, 1, d]
  const torch::Tensor query_tokens = queries_.unsqueeze(0).expand({b, m, d});
  const torch::Tensor tokens = torch::cat({query_tokens, global_token, frame_tokens}, 1).transpose(0, 1);
  const torch::Tensor key_padding =
      torch::cat({torch::zeros({b, m + 1}, input.padding.options()), input.padding}, 1);
  const torch::Tensor encoded = transformer_->forward(tokens, torch::Tensor(), key_padding).transpose(0, 1);
  InitEncoderOutput out;
  out.mu = latent_head_(encoded.narrow(1, 0, m));
  const torch::Tensor global = global_head_(encoded.select(1, m));  // [B, S + 4]
  const int64_t s = options.num_betas;
  out.betas = global.narrow(-1, 0, s);
  // Bias the untrained residual towards (1, 0): no correction of the facing.
  out.residual_vector = global.narrow(-1, s, 2) + torch::tensor({1.0f, 0.0f});
  out.heading = input.facing + torch::atan2(out.residual_vector.select(-1, 1), out.residual_vector.select(-1, 0));
  const torch::Tensor offset = global.narrow(-1, s + 2, 2);
  const torch::Tensor turned = torch::stack({offset.select(-1, 0), torch::zeros({b}), offset.select(-1, 1)}, -1);
  out.origin = input.centroid + TurnAboutVertical(turned, input.facing);
  return out;
}

absl::Status SaveInitEncoder(const std::string& path, InitEncoder& encoder, const InitEncoderMetadata& m) {
  const nlohmann::json meta = {{"options", nlohmann::json::parse(m.options.ToJson())},
                               {"prior_model_version", m.prior_model_version},
                               {"prior_step", m.prior_step},
                               {"body_model_fingerprint", m.body_model_fingerprint},
                               {"step", m.step},
                               {"training_seconds", m.training_seconds},
                               {"validation_latent_mse", m.validation_latent_mse},
                               {"validation_mpjpe_mm", m.validation_mpjpe_mm},
                               {"notes", m.notes}};
  return model::SaveModuleArchive(path, kFormatTag, kFormatVersion, meta.dump(), *encoder, nullptr, "init encoder");
}

absl::StatusOr<LoadedInitEncoder> LoadInitEncoder(const std::string& path, const model::CheckpointMetadata* prior) {
  torch::serialize::InputArchive archive;
  MP_ASSIGN_OR_RETURN(const std::string metadata_json,
                      model::OpenModuleArchive(path, kFormatTag, kFormatVersion, "init encoder", &archive));
  return CatchTorchErrors(path, [&]() -> absl::StatusOr<LoadedInitEncoder> {
    const nlohmann::json j = nlohmann::json::parse(metadata_json, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return absl::DataLossError(absl::StrCat(path, ": corrupt metadata"));
    LoadedInitEncoder loaded;
    InitEncoderMetadata& m = loaded.metadata;
    try {
      MP_ASSIGN_OR_RETURN(m.options, InitEncoderOptions::FromJson(j.at("options").dump()));
      m.prior_model_version = j.at("prior_model_version").get<std::string>();
      m.body_model_fingerprint = j.at("body_model_fingerprint").get<std::string>();
      m.prior_step = j.value("prior_step", int64_t{0});
      m.step = j.value("step", int64_t{0});
      m.training_seconds = j.value("training_seconds", 0.0);
      m.validation_latent_mse = j.value("validation_latent_mse", 0.0);
      m.validation_mpjpe_mm = j.value("validation_mpjpe_mm", 0.0);
      m.notes = j.value("notes", "");
    } catch (const nlohmann::json::exception& e) {
      return absl::DataLossError(absl::StrCat(path, ": metadata: ", e.what()));
    }
    if (prior != nullptr) {
      if (m.prior_model_version != prior->model_version || m.prior_step != prior->step) {
        return absl::FailedPreconditionError(absl::StrCat(
            path, ": trained for prior '", m.prior_model_version, "' at step ", m.prior_step, ", but the loaded prior is '",
            prior->model_version, "' at step ", prior->step, " (retrain it with motionprior-train-init-encoder)"));
      }
      if (m.body_model_fingerprint != prior->body_model_fingerprint) {
        return absl::FailedPreconditionError(absl::StrCat(path, ": trained with body model fingerprint ",
                                                          m.body_model_fingerprint, ", the prior's is ",
                                                          prior->body_model_fingerprint));
      }
      const InitEncoderOptions& o = m.options;
      if (o.num_primitives != prior->options.num_primitives || o.latent_dim != prior->options.latent_dim ||
          o.num_betas != prior->options.num_betas) {
        return absl::FailedPreconditionError(absl::StrCat(path, ": made for m = ", o.num_primitives, ", D = ",
                                                          o.latent_dim, ", S = ", o.num_betas, "; the prior has m = ",
                                                          prior->options.num_primitives, ", D = ",
                                                          prior->options.latent_dim, ", S = ", prior->options.num_betas));
      }
    }
    loaded.encoder = InitEncoder(m.options);
    torch::serialize::InputArchive weights;
    if (!archive.try_read("model", weights)) return absl::DataLossError(absl::StrCat(path, ": no weights"));
    try {
      loaded.encoder->load(weights);
    } catch (const c10::Error& e) {
      return absl::DataLossError(absl::StrCat(path, ": weights do not match the stored architecture: ",
                                              std::string(e.what_without_backtrace()).substr(0, 200)));
    }
    for (const auto& p : loaded.encoder->parameters()) {
      if (!torch::isfinite(p).all().item<bool>()) {
        return absl::DataLossError(absl::StrCat(path, ": weights contain NaN or infinite values"));
      }
    }
    loaded.encoder->eval();
    return loaded;
  });
}

}  // namespace motionprior::completion
