#include "core/model/options.h"

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"

namespace motionprior::model {

absl::Status MotionPriorOptions::Validate() const {
  auto positive = [](int64_t v, const char* name) -> absl::Status {
    if (v <= 0) return absl::InvalidArgumentError(absl::StrCat(name, " must be positive, got ", v));
    return absl::OkStatus();
  };
  for (const auto& [value, name] :
       {std::pair{num_primitives, "num_primitives"}, std::pair{latent_dim, "latent_dim"},
        std::pair{model_dim, "model_dim"}, std::pair{num_layers, "num_layers"}, std::pair{num_heads, "num_heads"},
        std::pair{feedforward_dim, "feedforward_dim"}, std::pair{decoder_width, "decoder_width"},
        std::pair{decoder_layers, "decoder_layers"}, std::pair{num_frequencies, "num_frequencies"}}) {
    if (absl::Status s = positive(value, name); !s.ok()) return s;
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
  if (!(time_min_cycles > 0 && time_max_cycles >= time_min_cycles && time_max_cycles <= 1e4)) {
    return absl::InvalidArgumentError(absl::StrCat("time_min_cycles and time_max_cycles must satisfy 0 < min <= max <= ",
                                                   "10000, got ", time_min_cycles, " and ", time_max_cycles));
  }
  if (num_frequencies > 16) {
    return absl::InvalidArgumentError(absl::StrCat("num_frequencies must be <= 16, got ", num_frequencies));
  }
  return absl::OkStatus();
}

std::string MotionPriorOptions::ToJson() const {
  nlohmann::json j = {{"num_primitives", num_primitives}, {"latent_dim", latent_dim},
                      {"model_dim", model_dim},           {"num_layers", num_layers},
                      {"num_heads", num_heads},           {"feedforward_dim", feedforward_dim},
                      {"dropout", dropout},               {"decoder_width", decoder_width},
                      {"decoder_layers", decoder_layers}, {"num_frequencies", num_frequencies},
                      {"num_betas", num_betas},           {"fixed_segmentation", fixed_segmentation},
                      {"query_time", query_time},         {"time_min_cycles", time_min_cycles},
                      {"time_max_cycles", time_max_cycles}};
  return j.dump();
}

absl::StatusOr<MotionPriorOptions> MotionPriorOptions::FromJson(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return absl::InvalidArgumentError("model options: not a JSON object");
  MotionPriorOptions o;
  try {
    o.num_primitives = j.at("num_primitives").get<int64_t>();
    o.latent_dim = j.at("latent_dim").get<int64_t>();
    o.model_dim = j.at("model_dim").get<int64_t>();
    o.num_layers = j.at("num_layers").get<int64_t>();
    o.num_heads = j.at("num_heads").get<int64_t>();
    o.feedforward_dim = j.at("feedforward_dim").get<int64_t>();
    o.dropout = j.at("dropout").get<double>();
    o.decoder_width = j.at("decoder_width").get<int64_t>();
    o.decoder_layers = j.at("decoder_layers").get<int64_t>();
    o.num_frequencies = j.at("num_frequencies").get<int64_t>();
    o.num_betas = j.at("num_betas").get<int64_t>();
    o.fixed_segmentation = j.at("fixed_segmentation").get<bool>();
    // Absent in checkpoints from before issue 13: what those models were trained with.
    o.query_time = j.value("query_time", false);
    o.time_min_cycles = j.value("time_min_cycles", 1.0);
    o.time_max_cycles = j.value("time_max_cycles", 1000.0);
  } catch (const nlohmann::json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("model options: ", e.what()));
  }
  if (absl::Status s = o.Validate(); !s.ok()) return s;
  return o;
}

}  // namespace motionprior::model
