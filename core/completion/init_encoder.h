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
// fewer), every point is taken relative to the first frame's horizontal
// centroid, and the clouds are turned about the vertical by -facing, a guess of
// the first frame's heading. The network predicts the residual heading (as
// (cos, sin)) and the offset of the root from the centroid in that turned frame.
// Measured: with the heading left in the input (random yaw augmentation), 600
// steps learned no heading at all (72 degrees mean error) and the latents
// stalled at MSE 0.44. Callers that do not know the heading try a few facings
// (MotionCompleter tries 8, 45 degrees apart; training jitters the true
// heading by up to half that, +-22.5 degrees) and keep the best fit.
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
  torch::Tensor facing;        // [B] radians: the heading the clouds were turned by (-facing)
};

// One sequence: clouds[f] [P_f, 3] (P_f >= 1), timestamps strictly increasing
// with a positive span. The subset of `points_per_frame` points per frame is
// drawn with `seed`; `facing` (radians about +Y, 0 = facing +Z) is the guessed
// first-frame heading.
InitEncoderInput MakeInitEncoderInput(const std::vector<torch::Tensor>& clouds, const std::vector<double>& timestamps,
                                      int64_t points_per_frame, uint64_t seed, double facing = 0.0);
// The same input turned to another facing guess (no resampling).
InitEncoderInput WithFacing(const InitEncoderInput& input, double facing);
// Stacks single-sequence inputs (padding the shorter ones).
InitEncoderInput StackInitEncoderInputs(const std::vector<InitEncoderInput>& inputs);

struct InitEncoderOutput {
  torch::Tensor mu;             // [B, m, D]
  torch::Tensor betas;          // [B, S]
  torch::Tensor heading;        // [B] radians, world: facing + the predicted residual
  torch::Tensor residual_vector;// [B, 2] (cos, sin) of the residual heading, unnormalized, for the loss
  torch::Tensor origin;         // [B, 3] (x, 0, z): the root's first-frame position, world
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
