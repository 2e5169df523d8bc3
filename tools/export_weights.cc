// motionprior-export-weights: a checkpoint without its optimizer state.
//
//   motionprior-export-weights runs/v9/last.ckpt models/prior.ckpt
//
// A trainer's last.ckpt carries Adam's moments (twice the weights again) so
// that a run can resume; a shipped prior needs only the weights, the
// architecture and the metadata. Everything but the optimizer state is kept
// (model version, step, validation figure, body-model fingerprint) unless an
// option replaces it; the output is loaded back and checked before the tool
// says it is done.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/model/checkpoint.h"
#include "tools/support/program.h"

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-export-weights";

int main(int argc, char** argv) {
  namespace model = motionprior::model;
  CLI::App app{"Writes a checkpoint's weights, architecture and metadata without its optimizer state."};
  std::string input, output, version, notes;
  double validation_mm = -1;
  app.add_option("input", input, "checkpoint to read (e.g. runs/v9/last.ckpt)")->required();
  app.add_option("output", output, "checkpoint to write (e.g. models/prior.ckpt)")->required();
  app.add_option("--model-version", version, "replace the model version string");
  app.add_option("--notes", notes, "replace the notes");
  app.add_option("--validation-mpjpe-mm", validation_mm,
                 "replace the validation MPJPE (a trainer's last.ckpt has none unless its last step was evaluated)")
      ->check(CLI::Range(0.0, 1e4));
  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
  if (std::filesystem::exists(output) && std::filesystem::equivalent(input, output)) {
    return program::Fail(kProgram, absl::InvalidArgumentError("input and output are the same file"));
  }

  absl::StatusOr<model::LoadedCheckpoint> loaded = model::LoadCheckpoint(input);
  if (!loaded.ok()) return program::Fail(kProgram, loaded.status());
  model::CheckpointMetadata metadata = loaded->metadata;
  if (!version.empty()) metadata.model_version = version;
  if (!notes.empty()) metadata.notes = notes;
  if (validation_mm >= 0) metadata.validation_mpjpe_mm = validation_mm;
  if (absl::Status saved = model::SaveCheckpoint(output, loaded->model, metadata); !saved.ok()) {
    return program::Fail(kProgram, saved);
  }
  absl::StatusOr<model::LoadedCheckpoint> check = model::LoadCheckpoint(output, metadata.body_model_fingerprint);
  if (!check.ok()) {
    return program::Fail(
        kProgram, absl::InternalError(absl::StrCat("the written file does not load: ", check.status().message())));
  }
  std::printf("%s: %s, step %lld, validation %.1f mm; %.1f MB -> %.1f MB\n", output.c_str(),
              metadata.model_version.c_str(), static_cast<long long>(metadata.step), metadata.validation_mpjpe_mm,
              std::filesystem::file_size(input) / 1e6, std::filesystem::file_size(output) / 1e6);
  return 0;
}
