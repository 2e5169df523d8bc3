#include "core/model/module_archive.h"

#include <filesystem>

#include "absl/strings/str_cat.h"
#include "core/util/torch_boundary.h"

namespace motionprior::model {
namespace {

c10::Device ModuleDevice(const torch::nn::Module& module) {
  for (const torch::Tensor& p : module.parameters()) return p.device();
  for (const torch::Tensor& b : module.buffers()) return b.device();
  return c10::Device(c10::kCPU);
}

// Adam's moment estimates on `device` (the only optimizer whose state the
// project's trainers keep).
void MoveOptimizerState(torch::optim::Optimizer& optimizer, const c10::Device& device) {
  for (auto& entry : optimizer.state()) {
    auto* adam = dynamic_cast<torch::optim::AdamParamState*>(entry.second.get());
    if (adam == nullptr) continue;
    adam->exp_avg(adam->exp_avg().to(device));
    adam->exp_avg_sq(adam->exp_avg_sq().to(device));
    if (adam->max_exp_avg_sq().defined()) adam->max_exp_avg_sq(adam->max_exp_avg_sq().to(device));
  }
}

}  // namespace

absl::Status SaveModuleArchive(const std::string& path, const char* format_tag, int64_t format_version,
                               const std::string& metadata_json, torch::nn::Module& module,
                               torch::optim::Optimizer* optimizer, const char* what) {
  return CatchTorchErrors(absl::StrCat("saving ", what, " ", path), [&]() -> absl::Status {
    torch::serialize::OutputArchive archive;
    archive.write("format", c10::IValue(std::string(format_tag)));
    archive.write("format_version", c10::IValue(format_version));
    archive.write("metadata", c10::IValue(metadata_json));
    // Files hold CPU tensors whatever device trained them, so a checkpoint
    // written on a GPU loads on any machine; the module (and the optimizer's
    // state) go back where they were right after.
    const c10::Device device = ModuleDevice(module);
    const bool moved = !device.is_cpu();
    if (moved) {
      module.to(torch::kCPU);
      if (optimizer != nullptr) MoveOptimizerState(*optimizer, torch::kCPU);
    }
    torch::serialize::OutputArchive weights;
    module.save(weights);
    archive.write("model", weights);
    if (optimizer != nullptr) {
      torch::serialize::OutputArchive state;
      optimizer->save(state);
      archive.write("optimizer", state);
    }
    if (moved) {
      module.to(device);
      if (optimizer != nullptr) MoveOptimizerState(*optimizer, device);
    }
    const std::string temp = path + ".tmp";
    archive.save_to(temp);
    std::error_code error;
    std::filesystem::rename(temp, path, error);
    if (error) {
      return absl::PermissionDeniedError(absl::StrCat(path, ": cannot move ", what, " into place: ", error.message()));
    }
    return absl::OkStatus();
  });
}

absl::StatusOr<std::string> OpenModuleArchive(const std::string& path, const char* format_tag,
                                              int64_t format_version, const char* what,
                                              torch::serialize::InputArchive* archive) {
  if (!std::filesystem::exists(path)) return absl::NotFoundError(absl::StrCat(path, ": no such ", what, " file"));
  try {
    archive->load_from(path, torch::kCPU);
  } catch (...) {
    return absl::DataLossError(absl::StrCat(path, ": not a readable ", what, " (corrupt or truncated)"));
  }
  return CatchTorchErrors(path, [&]() -> absl::StatusOr<std::string> {
    c10::IValue value;
    if (!archive->try_read("format", value) || !value.isString() || value.toStringRef() != format_tag) {
      return absl::DataLossError(absl::StrCat(path, ": not a motionprior ", what));
    }
    if (!archive->try_read("format_version", value) || !value.isInt() || value.toInt() != format_version) {
      return absl::FailedPreconditionError(absl::StrCat(path, ": unsupported ", what, " format version"));
    }
    if (!archive->try_read("metadata", value) || !value.isString()) {
      return absl::DataLossError(absl::StrCat(path, ": no metadata"));
    }
    return value.toStringRef();
  });
}

}  // namespace motionprior::model
