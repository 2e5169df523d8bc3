// File: module_archive.h
//
// The file layout every set of motionprior weights shares (the motion prior's
// checkpoint, the completion's initialization encoder, the sequence prior): a
// libtorch archive with a format tag, a format version, a JSON metadata
// string, the module's weights under "model" and optionally the optimizer
// state under "optimizer". Heavy header (torch/serialize): include it from the
// .cc files that read and write such files only.
#ifndef MOTIONPRIOR_CORE_MODEL_MODULE_ARCHIVE_H_
#define MOTIONPRIOR_CORE_MODEL_MODULE_ARCHIVE_H_

#include <torch/torch.h>

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace motionprior::model {

// Writes the archive to `path` atomically (a temporary file moved into place).
// `what` names the file in errors, e.g. "checkpoint".
absl::Status SaveModuleArchive(const std::string& path, const char* format_tag, int64_t format_version,
                               const std::string& metadata_json, torch::nn::Module& module,
                               torch::optim::Optimizer* optimizer, const char* what);

// Opens `path` into `archive`, checks that its tag is `format_tag` and its
// version exactly `format_version`, and returns its metadata string. `what`
// names the file kind in errors, e.g. "sequence prior".
absl::StatusOr<std::string> OpenModuleArchive(const std::string& path, const char* format_tag,
                                              int64_t format_version, const char* what,
                                              torch::serialize::InputArchive* archive);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_MODULE_ARCHIVE_H_
