#include "core/model/checkpoint.h"

#include <torch/torch.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/model/module_archive.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::model {
namespace {

constexpr const char* kFormatTag = "motionprior-checkpoint";

std::string MetadataJson(const CheckpointMetadata& m) {
  nlohmann::json j = {{"model_version", m.model_version},
                      {"options", nlohmann::json::parse(m.options.ToJson())},
                      {"body_model_name", m.body_model_name},
                      {"body_model_fingerprint", m.body_model_fingerprint},
                      {"step", m.step},
                      {"training_seconds", m.training_seconds},
                      {"validation_mpjpe_mm", m.validation_mpjpe_mm},
                      {"notes", m.notes}};
  return j.dump();
}

absl::StatusOr<CheckpointMetadata> ParseMetadata(const std::string& text, const std::string& path) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return absl::DataLossError(absl::StrCat(path, ": corrupt metadata"));
  CheckpointMetadata m;
  try {
    m.model_version = j.at("model_version").get<std::string>();
    m.body_model_name = j.at("body_model_name").get<std::string>();
    m.body_model_fingerprint = j.at("body_model_fingerprint").get<std::string>();
    m.step = j.at("step").get<int64_t>();
    m.training_seconds = j.at("training_seconds").get<double>();
    m.notes = j.value("notes", "");
    m.validation_mpjpe_mm = j.value("validation_mpjpe_mm", 0.0);
    auto options = MotionPriorOptions::FromJson(j.at("options").dump());
    if (!options.ok()) return absl::DataLossError(absl::StrCat(path, ": ", options.status().message()));
    m.options = *options;
  } catch (const nlohmann::json::exception& e) {
    return absl::DataLossError(absl::StrCat(path, ": metadata: ", e.what()));
  }
  return m;
}

}  // namespace

absl::Status SaveCheckpoint(const std::string& path, MotionPrior& model, const CheckpointMetadata& metadata,
                            torch::optim::Optimizer* optimizer) {
  return SaveModuleArchive(path, kFormatTag, kCheckpointFormatVersion, MetadataJson(metadata), *model, optimizer,
                           "checkpoint");
}

absl::StatusOr<LoadedCheckpoint> LoadCheckpoint(const std::string& path,
                                                const std::string& expected_body_fingerprint) {
  if (!std::filesystem::exists(path)) return absl::NotFoundError(absl::StrCat(path, ": no such checkpoint"));
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path, torch::kCPU);
  } catch (...) {
    return absl::DataLossError(absl::StrCat(path, ": not a readable checkpoint (corrupt or truncated)"));
  }
  return CatchTorchErrors(path, [&]() -> absl::StatusOr<LoadedCheckpoint> {
    c10::IValue value;
    if (!archive.try_read("format", value) || !value.isString() || value.toStringRef() != kFormatTag) {
      return absl::DataLossError(absl::StrCat(path, ": not a motionprior checkpoint"));
    }
    if (!archive.try_read("format_version", value) || !value.isInt() || value.toInt() > kCheckpointFormatVersion ||
        value.toInt() < 1) {
      return absl::FailedPreconditionError(absl::StrCat(path, ": unsupported checkpoint format version (this build reads ",
                                                        kCheckpointFormatVersion, ")"));
    }
    if (!archive.try_read("metadata", value) || !value.isString()) {
      return absl::DataLossError(absl::StrCat(path, ": checkpoint has no metadata"));
    }
    MP_ASSIGN_OR_RETURN(CheckpointMetadata metadata, ParseMetadata(value.toStringRef(), path));
    if (!expected_body_fingerprint.empty() && metadata.body_model_fingerprint != expected_body_fingerprint) {
      return absl::FailedPreconditionError(absl::StrCat(
          path, ": trained with body model '", metadata.body_model_name, "' (fingerprint ",
          metadata.body_model_fingerprint, "), but the loaded body model has fingerprint ", expected_body_fingerprint));
    }
    LoadedCheckpoint loaded;
    loaded.metadata = metadata;
    loaded.model = MotionPrior(metadata.options);
    torch::serialize::InputArchive weights;
    if (!archive.try_read("model", weights)) return absl::DataLossError(absl::StrCat(path, ": checkpoint has no weights"));
    try {
      loaded.model->load(weights);
    } catch (const c10::Error& e) {
      return absl::DataLossError(absl::StrCat(path, ": weights do not match the stored architecture: ",
                                              std::string(e.what_without_backtrace()).substr(0, 200)));
    }
    for (const auto& p : loaded.model->parameters()) {
      if (!torch::isfinite(p).all().item<bool>()) {
        return absl::DataLossError(absl::StrCat(path, ": weights contain NaN or infinite values"));
      }
    }
    const torch::Tensor span = loaded.model->translation_high - loaded.model->translation_low;
    if (!torch::isfinite(span).all().item<bool>() || (span <= 0).any().item<bool>()) {
      return absl::DataLossError(absl::StrCat(path, ": invalid displacement normalization"));
    }
    loaded.model->eval();
    return loaded;
  });
}

absl::Status LoadOptimizerState(const std::string& path, torch::optim::Optimizer* optimizer) {
  return CatchTorchErrors(path, [&]() -> absl::Status {
    // The moments go where the parameters are (a GPU run resumes on the GPU).
    c10::Device device(c10::kCPU);
    if (!optimizer->param_groups().empty() && !optimizer->param_groups()[0].params().empty()) {
      device = optimizer->param_groups()[0].params()[0].device();
    }
    torch::serialize::InputArchive archive;
    archive.load_from(path, device);
    torch::serialize::InputArchive state;
    if (!archive.try_read("optimizer", state)) {
      return absl::NotFoundError(absl::StrCat(path, ": checkpoint has no optimizer state"));
    }
    optimizer->load(state);
    return absl::OkStatus();
  });
}

}  // namespace motionprior::model
