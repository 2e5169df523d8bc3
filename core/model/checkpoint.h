// File: checkpoint.h
//
// A checkpoint holds everything needed to use a trained prior: weights, the
// architecture (MotionPriorOptions), the displacement normalization (as module
// buffers), the identity of the body model it was trained with (fingerprint),
// a model version string, and optionally the optimizer state for resuming.
// Loading validates all of it and fails with a clear error otherwise.
#ifndef MOTIONPRIOR_CORE_MODEL_CHECKPOINT_H_
#define MOTIONPRIOR_CORE_MODEL_CHECKPOINT_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/model/motion_prior.h"

namespace torch::optim {
class Optimizer;
}

namespace motionprior::model {

inline constexpr int64_t kCheckpointFormatVersion = 1;

struct CheckpointMetadata {
  std::string model_version;        // e.g. "mp-prior-1.0", shown by GetModelInfo.
  MotionPriorOptions options;
  std::string body_model_name;
  std::string body_model_fingerprint;
  int64_t step = 0;                 // Training steps done.
  double training_seconds = 0.0;
  // Validation MPJPE (mm) of these weights when they were saved (0 = unknown).
  double validation_mpjpe_mm = 0.0;
  std::string notes;                // Free text (data, split), for humans.
};

struct LoadedCheckpoint {
  MotionPrior model = nullptr;
  CheckpointMetadata metadata;
};

// Writes `model` (and `optimizer`, when given) to `path` atomically.
absl::Status SaveCheckpoint(const std::string& path, MotionPrior& model, const CheckpointMetadata& metadata,
                            torch::optim::Optimizer* optimizer = nullptr);

// Loads and validates a checkpoint. When `expected_body_fingerprint` is not
// empty it must match the checkpoint's body model.
absl::StatusOr<LoadedCheckpoint> LoadCheckpoint(const std::string& path,
                                                const std::string& expected_body_fingerprint = "");

// Restores the optimizer state saved with SaveCheckpoint; NotFound when the
// checkpoint has none.
absl::Status LoadOptimizerState(const std::string& path, torch::optim::Optimizer* optimizer);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_CHECKPOINT_H_
