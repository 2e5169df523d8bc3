// File: options.h
//
// MotionPriorOptions: the architecture of the sequence-of-latent-primitives
// model (METHOD.md, "Encoder" and "Temporally implicit decoder"). A plain
// struct so that tools, checkpoints and the service can carry it without
// libtorch; stored in every checkpoint as JSON.
#ifndef MOTIONPRIOR_CORE_MODEL_OPTIONS_H_
#define MOTIONPRIOR_CORE_MODEL_OPTIONS_H_

#include <cstdint>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace motionprior::model {

// Numbers per frame: 20 joints x 6D + root displacement (3).
inline constexpr int64_t kFrameFeatures = 20 * 6 + 3;

struct MotionPriorOptions {
  // m: number of latent primitives per motion. Paper: 8.
  int64_t num_primitives = 8;
  // D: size of each primitive's latent code. Paper: 256.
  int64_t latent_dim = 256;
  // Transformer width d, layers, heads and feed-forward size of the encoder.
  int64_t model_dim = 256;
  int64_t num_layers = 4;
  int64_t num_heads = 4;
  int64_t feedforward_dim = 1024;
  // Dropout inside the transformer (training only).
  double dropout = 0.1;
  // Width and depth (hidden layers) of the decoder's per-primitive MLPs.
  int64_t decoder_width = 512;
  int64_t decoder_layers = 3;
  // Fourier features of time: frequencies 2^0 .. 2^(n-1) cycles per unit of
  // normalized (or segment-local) time.
  int64_t num_frequencies = 6;
  // Shape coefficients the model is conditioned on (first S of the body model).
  int64_t num_betas = 8;
  // Fixed segmentation (ablation): every primitive covers 1/m of the clip.
  bool fixed_segmentation = false;
  // Encoder time (issue 13). With `query_time` each query token i also carries
  // its segment centre (i + 1/2) / m through the frames' time embedding, so a
  // primitive need not discover which part of the clip it summarizes (learned
  // queries alone came out alike: cosine 0.70 between the primitives' means).
  // The frames' sinusoidal time encoding spans `time_min_cycles` ..
  // `time_max_cycles` cycles per clip: 100 frames resolve at most 50, and at
  // a whole number of cycles tau = 0 and tau = 1 coincide, hence 0.5 .. 50.
  // Checkpoints written before these fields existed load with the values they
  // were trained with (no query time, 1 .. 1000 cycles).
  bool query_time = true;
  double time_min_cycles = 0.5;
  double time_max_cycles = 50.0;

  // OK when every field is in range; otherwise names the field.
  absl::Status Validate() const;
  std::string ToJson() const;
  static absl::StatusOr<MotionPriorOptions> FromJson(const std::string& json);
};

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_OPTIONS_H_
