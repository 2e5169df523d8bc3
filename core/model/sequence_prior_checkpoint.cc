// Saving and loading the sequence prior (sequence_prior.h): the same archive
// layout as the motion prior's checkpoints, with a format tag of its own and
// the identity of the motion prior it was trained for.
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/model/module_archive.h"
#include "core/model/sequence_prior.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::model {
namespace {

constexpr const char* kFormatTag = "motionprior-sequence-prior";
constexpr int64_t kFormatVersion = 1;

std::string MetadataJson(const SequencePriorMetadata& m) {
  const nlohmann::json j = {{"options", nlohmann::json::parse(m.options.ToJson())},
                            {"version", m.version},
                            {"prior_model_version", m.prior_model_version},
                            {"prior_step", m.prior_step},
                            {"body_model_fingerprint", m.body_model_fingerprint},
                            {"step", m.step},
                            {"training_seconds", m.training_seconds},
                            {"validation_nll", m.validation_nll},
                            {"foot_height", m.foot_height},
                            {"notes", m.notes}};
  return j.dump();
}

absl::StatusOr<SequencePriorMetadata> ParseMetadata(const std::string& text, const std::string& path) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return absl::DataLossError(absl::StrCat(path, ": corrupt metadata"));
  SequencePriorMetadata m;
  try {
    auto options = SequencePriorOptions::FromJson(j.at("options").dump());
    if (!options.ok()) return absl::DataLossError(absl::StrCat(path, ": ", options.status().message()));
    m.options = *options;
    m.version = j.at("version").get<std::string>();
    m.prior_model_version = j.at("prior_model_version").get<std::string>();
    m.prior_step = j.at("prior_step").get<int64_t>();
    m.body_model_fingerprint = j.at("body_model_fingerprint").get<std::string>();
    m.step = j.at("step").get<int64_t>();
    m.training_seconds = j.value("training_seconds", 0.0);
    m.validation_nll = j.value("validation_nll", 0.0);
    m.foot_height = j.value("foot_height", 0.0);
    if (!std::isfinite(m.foot_height)) return absl::DataLossError(absl::StrCat(path, ": foot_height is not finite"));
    m.notes = j.value("notes", "");
  } catch (const nlohmann::json::exception& e) {
    return absl::DataLossError(absl::StrCat(path, ": metadata: ", e.what()));
  }
  return m;
}

}  // namespace

absl::Status SaveSequencePrior(const std::string& path, SequencePrior& prior, const SequencePriorMetadata& metadata,
                               torch::optim::Optimizer* optimizer) {
  return SaveModuleArchive(path, kFormatTag, kFormatVersion, MetadataJson(metadata), *prior, optimizer,
                           "sequence prior");
}

absl::StatusOr<LoadedSequencePrior> LoadSequencePrior(const std::string& path,
                                                      const CheckpointMetadata* motion_prior) {
  torch::serialize::InputArchive archive;
  MP_ASSIGN_OR_RETURN(const std::string metadata_json,
                      OpenModuleArchive(path, kFormatTag, kFormatVersion, "sequence prior", &archive));
  return CatchTorchErrors(path, [&]() -> absl::StatusOr<LoadedSequencePrior> {
    LoadedSequencePrior loaded;
    MP_ASSIGN_OR_RETURN(loaded.metadata, ParseMetadata(metadata_json, path));
    const SequencePriorMetadata& m = loaded.metadata;
    if (motion_prior != nullptr) {
      if (m.prior_model_version != motion_prior->model_version || m.prior_step != motion_prior->step ||
          m.body_model_fingerprint != motion_prior->body_model_fingerprint) {
        return absl::FailedPreconditionError(absl::StrCat(
            path, ": trained for motion prior '", m.prior_model_version, "' at step ", m.prior_step,
            ", but the loaded prior is '", motion_prior->model_version, "' at step ", motion_prior->step,
            " (retrain it with motionprior-train-sequence-prior)"));
      }
      const MotionPriorOptions& o = motion_prior->options;
      if (m.options.num_primitives != o.num_primitives || m.options.latent_dim != o.latent_dim ||
          m.options.num_betas != o.num_betas) {
        return absl::FailedPreconditionError(absl::StrCat(path, ": models m, D, S = ", m.options.num_primitives, ", ",
                                                          m.options.latent_dim, ", ", m.options.num_betas,
                                                          "; the motion prior has ", o.num_primitives, ", ",
                                                          o.latent_dim, ", ", o.num_betas));
      }
    }
    loaded.prior = SequencePrior(m.options);
    torch::serialize::InputArchive weights;
    if (!archive.try_read("model", weights)) return absl::DataLossError(absl::StrCat(path, ": no weights"));
    try {
      loaded.prior->load(weights);
    } catch (const c10::Error& e) {
      return absl::DataLossError(absl::StrCat(path, ": weights do not match the stored architecture: ",
                                              std::string(e.what_without_backtrace()).substr(0, 200)));
    }
    for (const auto& p : loaded.prior->parameters()) {
      if (!torch::isfinite(p).all().item<bool>()) {
        return absl::DataLossError(absl::StrCat(path, ": weights contain NaN or infinite values"));
      }
    }
    for (const auto& b : loaded.prior->buffers()) {
      if (!torch::isfinite(b).all().item<bool>()) {
        return absl::DataLossError(absl::StrCat(path, ": latent statistics contain NaN or infinite values"));
      }
    }
    loaded.prior->eval();
    return loaded;
  });
}

absl::Status LoadSequencePriorOptimizer(const std::string& path, torch::optim::Optimizer* optimizer) {
  return CatchTorchErrors(path, [&]() -> absl::Status {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    torch::serialize::InputArchive state;
    if (!archive.try_read("optimizer", state)) return absl::NotFoundError(absl::StrCat(path, ": no optimizer state"));
    optimizer->load(state);
    return absl::OkStatus();
  });
}

}  // namespace motionprior::model
