// File: init_encoder.h
//
// The initialization encoder of the completion (METHOD.md, "Completion"): the
// motion encoder's transformer design with the per-frame linear embedding
// replaced by a PointNet (a shared per-point MLP followed by a max-pool over
// the frame's points). It maps a sequence of unordered point clouds to a first
// guess of what the latent optimization then refines: the primitives' codes
// (the motion encoder's mu), the body shape beta, and the nuisances the prior
// takes out of every motion (the first frame's heading and root position).
//
// Inputs are made canonical by MakeInitEncoderInput: each frame is reduced to
// a fixed number of points (random subset, seeded; repeats when a frame has
// fewer), and every point is taken relative to the first frame's horizontal
// centroid. The heading is not taken out (it cannot be read off a cloud without
// a model): the network predicts it, as (cos, sin).
//
// Heavy header (torch/nn): include it only from completion sources.
#ifndef MOTIONPRIOR_CORE_COMPLETION_INIT_ENCODER_H_
#define MOTIONPRIOR_CORE_COMPLETION_INIT_ENCODER_H_

#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/model/checkpoint.h"

namespace motionprior::completion {

struct InitEncoderOptions {
  // Must match the prior the encoder initializes.
  int64_t num_primitives = 8;
  int64_t latent_dim = 256;
  int64_t num_betas = 8;
  // Transformer width, layers, heads and feed-forward size.
  int64_t model_dim = 128;
  int64_t num_layers = 3;
  int64_t num_heads = 4;
  int64_t feedforward_dim = 512;
  // PointNet: per-point MLP 3 -> w -> 2w -> model_dim, max-pooled per frame.
  int64_t point_width = 64;
  // Points per frame the PointNet sees (a random subset of the frame's cloud).
  int64_t points_per_frame = 128;
  double dropout = 0.0;

  absl::Status Validate() const;
  std::string ToJson() const;
  static absl::StatusOr<InitEncoderOptions> FromJson(const std::string& json);
};

// A batch of point-cloud sequences as the network sees them.
struct InitEncoderInput {
  torch::Tensor points;        // [B, n, P, 3] metres, relative to `centroid`
  torch::Tensor tau;           // [B, n] in [0, 1]
  torch::Tensor padding;       // [B, n] bool, true where a shorter sequence was padded
  torch::Tensor log_duration;  // [B]
  torch::Tensor centroid;      // [B, 3] (x, 0, z) of each sequence's first cloud
};

// One sequence: clouds[f] [P_f, 3] (P_f >= 1), timestamps strictly increasing
// with a positive span. The subset of `points_per_frame` points per frame is
// drawn with `seed`.
InitEncoderInput MakeInitEncoderInput(const std::vector<torch::Tensor>& clouds, const std::vector<double>& timestamps,
                                      int64_t points_per_frame, uint64_t seed);
// Stacks single-sequence inputs (padding the shorter ones).
InitEncoderInput StackInitEncoderInputs(const std::vector<InitEncoderInput>& inputs);

struct InitEncoderOutput {
  torch::Tensor mu;             // [B, m, D]
  torch::Tensor betas;          // [B, S]
  torch::Tensor heading;        // [B] radians (atan2 of the predicted (sin, cos))
  torch::Tensor heading_vector; // [B, 2] (cos, sin), unnormalized, for the loss
  torch::Tensor origin;         // [B, 3] (x, 0, z): the root's first-frame position in the input's frame
};

class InitEncoderImpl : public torch::nn::Module {
 public:
  explicit InitEncoderImpl(const InitEncoderOptions& options);
  InitEncoderOutput forward(const InitEncoderInput& input);

  InitEncoderOptions options;

 private:
  torch::nn::Linear point_in_ = nullptr, point_hidden_ = nullptr, point_out_ = nullptr;
  torch::nn::Linear time_embedding_ = nullptr, duration_embedding_ = nullptr;
  torch::Tensor queries_;       // [m, d]
  torch::Tensor global_query_;  // [d]
  torch::nn::TransformerEncoder transformer_ = nullptr;
  torch::nn::Linear latent_head_ = nullptr, global_head_ = nullptr;
};
TORCH_MODULE(InitEncoder);

struct InitEncoderMetadata {
  InitEncoderOptions options;
  std::string prior_model_version;      // the prior it was trained for:
  int64_t prior_step = 0;               //   its version and training step
  std::string body_model_fingerprint;   // of that prior
  int64_t step = 0;
  double training_seconds = 0.0;
  // Validation: mean squared error of mu against the motion encoder's, and
  // MPJPE (mm) of the decoded initialization, on held-out subjects.
  double validation_latent_mse = 0.0;
  double validation_mpjpe_mm = 0.0;
  std::string notes;
};

absl::Status SaveInitEncoder(const std::string& path, InitEncoder& encoder, const InitEncoderMetadata& metadata);

struct LoadedInitEncoder {
  InitEncoder encoder = nullptr;
  InitEncoderMetadata metadata;
};
// Checks the file, its architecture and, when `prior` is given, that it was
// trained for exactly that prior (version, training step, body fingerprint,
// m, D and S): latents of another prior mean nothing to it.
absl::StatusOr<LoadedInitEncoder> LoadInitEncoder(const std::string& path,
                                                  const model::CheckpointMetadata* prior = nullptr);

}  // namespace motionprior::completion

#endif  // MOTIONPRIOR_CORE_COMPLETION_INIT_ENCODER_H_
