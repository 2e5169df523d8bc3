// File: sequence_prior_metadata.h
//
// What a sequence-prior checkpoint says about itself (sequence_prior.h), in a
// torch-free header so that MotionPriorRuntime's header can report it.
#ifndef MOTIONPRIOR_CORE_MODEL_SEQUENCE_PRIOR_METADATA_H_
#define MOTIONPRIOR_CORE_MODEL_SEQUENCE_PRIOR_METADATA_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace motionprior::model {

// Architecture of the autoregressive sequence prior.
struct SequencePriorOptions {
  // Must match the motion prior it models: m, D and S.
  int64_t num_primitives = 8;
  int64_t latent_dim = 256;
  int64_t num_betas = 8;
  // Causal transformer over the m primitive tokens.
  int64_t model_dim = 128;
  int64_t num_layers = 3;
  int64_t num_heads = 4;
  int64_t feedforward_dim = 512;
  double dropout = 0.1;
  // Mixture components of each primitive's conditional density (diagonal
  // Gaussians in the normalized latent space).
  int64_t num_components = 8;

  absl::Status Validate() const;
  std::string ToJson() const;
  static absl::StatusOr<SequencePriorOptions> FromJson(const std::string& json);
};

struct SequencePriorMetadata {
  SequencePriorOptions options;
  std::string version;              // e.g. "mp-seq-1.0"
  std::string prior_model_version;  // the motion prior it was trained for:
  int64_t prior_step = 0;           //   its version and training step
  std::string body_model_fingerprint;
  int64_t step = 0;
  double training_seconds = 0.0;
  // Mean negative log-likelihood per latent dimension (nats, normalized
  // space) of held-out subjects' latents (0 = unknown).
  double validation_nll = 0.0;
  // Where the training motions' feet are: the median over the training
  // clips of each clip's median lowest-foot-joint height (metres,
  // foot_height.h). Sample shifts each draw vertically to it. 0 = unknown
  // (checkpoints before mp-seq-2.4): draws are left where they decode.
  double foot_height = 0.0;
  std::string notes;
};

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_SEQUENCE_PRIOR_METADATA_H_
