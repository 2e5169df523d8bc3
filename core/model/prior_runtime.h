// File: prior_runtime.h
//
// MotionPriorRuntime: a trained prior ready to serve. It owns the network (in
// eval mode) and the body model it was trained with, and offers the
// operations the service exposes, on plain tensors and with every argument
// checked:
//
//   MP_ASSIGN_OR_RETURN(auto runtime, MotionPriorRuntime::Load({.checkpoint = "models/prior.ckpt",
//                                                              .body_model = "models/open_body.npz"}));
//   MP_ASSIGN_OR_RETURN(Latents latents, runtime->Encode(motion));
//   MP_ASSIGN_OR_RETURN(DecodedMotion out, runtime->Decode(latents, timestamps, {.joints = true}));
//
// Time: a motion's timestamps are seconds on any clock; Encode records the
// first one (start_time) and the duration T, and Decode takes timestamps on the
// same clock, so Decode(Encode(m), m.timestamps) reconstructs m. Timestamps
// outside [start_time, start_time + T] extrapolate (allowed, but the prior was
// trained inside the clip).
//
// Thread safety: Encode, Decode and Sample may be called concurrently; they
// run under NoGradGuard on a model that is never modified after Load.
// This header is torch-free beyond <ATen/core/Tensor.h>.
#ifndef MOTIONPRIOR_CORE_MODEL_PRIOR_RUNTIME_H_
#define MOTIONPRIOR_CORE_MODEL_PRIOR_RUNTIME_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/model/checkpoint.h"
#include "core/model/sequence_prior_metadata.h"
#include "core/motion/body_motion.h"

namespace motionprior::model {

// A motion's latent primitives and what travels with them.
struct Latents {
  at::Tensor z;          // [m, D]: the codes Decode uses (Encode sets z = mu).
  at::Tensor mu;         // [m, D]
  at::Tensor sigma;      // [m, D] (standard deviation, > 0)
  at::Tensor betas;      // [S] body shape (S = the model's num_betas)
  double duration = 0.0;    // T, seconds (> 0)
  double start_time = 0.0;  // t_0, seconds
  at::Tensor origin;     // [3] metres: (x_0, 0, z_0), the root's horizontal start
  double heading = 0.0;  // radians about +Y: the first frame's facing direction (0 = facing +Z)
};

// Decode skips primitive i at a timestamp where its blend weight is below
// this (MotionDecoderImpl::DecodeSparse): ~3 of the shipped prior's 8
// primitives are evaluated per timestamp, and the poses stay within float
// round-off of the full blend (tests/core/model/inference_path_test.cc).
inline constexpr double kNegligibleBlendWeight = 1e-7;

struct DecodeOptions {
  bool joints = false;    // Also compute the 22 body joint positions.
  bool vertices = false;  // Also compute mesh vertices (V x 3 per frame; large).
};

struct DecodedMotion {
  motion::BodyMotion motion;  // rotations [T, 20, 6], translation [T, 3] (absolute), timestamps, betas.
  at::Tensor joints;          // [T, 22, 3] metres, when requested.
  at::Tensor vertices;        // [T, V, 3] metres, when requested.
};

// Semi-amortized Encode (issue 13): the encoder's latents refined by steps of
// the reconstruction loss of the motion through the decoder (RefineLatents;
// latent_refinement.h). The zero budget is the plain encoder.
// Frames of a motion a refining Encode fits (evenly spaced, ends kept).
inline constexpr int64_t kRefineFrames = 256;

// Frames of a motion the encoder sees: at most this many, evenly spaced, the
// first and last kept (motion::EvenlySpacedFrames), so that Encode's time and
// memory stop growing with the input (attention over 10,000 frames took 3.6 GB
// and 14 s; issue 18). The encoder was trained on 100-frame windows, and
// fewer frames lose nothing: mp-prior-2.2 on held-out windows at 120 fps
// (docs/api.md, "Long motions") reconstructs 2 / 4 / 8 s from 128 frames at
// 80.5 / 120.0 / 121.8 mm, from all 241 / 481 / 961 frames at 83.5 / 124.3 /
// 122.1 mm (64 frames: 81.4 / 121.4 / 122.6; 32: 89.0 / 131.0 / 128.7).
inline constexpr int64_t kEncoderFrames = 128;

// The step size and loss weights are RefinementOptions' defaults (measured
// there); only the budget is the caller's.
struct EncodeOptions {
  int64_t refine_iterations = 0;       // Most refinement steps (0 = none).
  double refine_milliseconds = 0.0;    // Wall-time budget (0 = none).
};

// What a refining Encode did, and what it gained: the reconstruction of the
// input frames before (encoder alone) and after refinement.
struct EncodeReport {
  int64_t refine_iterations = 0;
  std::string stop_reason;  // "no budget", "iterations", "time"
  double loss_before = 0.0, loss_after = 0.0;
  double mpjpe_before_mm = 0.0, mpjpe_after_mm = 0.0;  // 22 body joints over the fitted frames
  double milliseconds = 0.0;                           // refinement wall time
};

struct RuntimeOptions {
  std::string checkpoint;  // motionprior checkpoint (.ckpt)
  std::string body_model;  // SMPL-layout .npz the checkpoint was trained with
  // Refuse a body model whose fingerprint differs from the checkpoint's.
  bool require_matching_body_model = true;
  // Learned sequence prior for Sample (.ckpt, trained for `checkpoint`);
  // "" = none (Sample then draws from N(0, I)).
  std::string sequence_prior{};
};

// The distribution Sample draws a motion's primitives from.
enum class SamplePrior {
  kDefault,   // the learned sequence prior when one is loaded, else kGaussian
  kLearned,   // p(z_1..z_m | T, beta): the sequence prior (sequence_prior.h)
  kGaussian,  // N(0, I) for every primitive independently (the paper's)
};
const char* SamplePriorName(SamplePrior prior);  // "learned", "gaussian", "default"

struct SampleOptions {
  int64_t count = 1;
  double duration = 4.0;  // seconds
  uint64_t seed = 0;
  double temperature = 1.0;  // Scales the prior's spread (standard deviations).
  SamplePrior prior = SamplePrior::kDefault;
  // [S] body shape the motions are sampled for; undefined = the mean body.
  // (The {} initializers let designated initializers leave these out without
  // -Wmissing-field-initializers.)
  at::Tensor betas{};
  // [k, D] with 1 <= k < m: the first k primitives are given and kept, the
  // rest are drawn after them (learned prior only).
  at::Tensor given{};
  // Stand each draw on the floor the training motions stood on: a vertical
  // shift of the whole motion (origin.y) that puts its median lowest-foot-
  // joint height at the sequence prior's foot_height (foot_height.h). Only
  // with a sequence prior that knows it (mp-seq-2.4 on); otherwise, or
  // false, origin.y stays 0 and the draw stands where it decodes.
  bool ground = true;

  // Checks every field against a model of `num_primitives` primitives of
  // `latent_dim` dimensions and `num_betas` shape coefficients; the error
  // names the field. Whether a learned prior is loaded is Sample's to check.
  absl::Status Validate(int64_t num_primitives, int64_t latent_dim, int64_t num_betas) const;
};

// What Sample drew from.
struct SampleReport {
  SamplePrior prior = SamplePrior::kGaussian;  // kLearned or kGaussian, never kDefault
  std::string sequence_prior_version;          // the learned prior's version ("" for kGaussian)
};

// Continue a motion (prediction): the result's primitives reproduce `motion`
// over its own time span and go on for `extra_duration` seconds more, drawn
// from the learned prior after the primitives that cover the given motion.
struct ContinueOptions {
  double extra_duration = 2.0;  // seconds (> 0)
  int64_t count = 1;
  uint64_t seed = 0;
  double temperature = 1.0;
  // Adam steps fitting the given motion's primitives (the fit is what makes
  // the given part of the continuation match the input).
  int64_t fit_iterations = 100;
  double fit_milliseconds = 0.0;  // wall-time budget of that fit (0 = none)
};

class MotionPriorRuntime {
 public:
  static absl::StatusOr<std::unique_ptr<MotionPriorRuntime>> Load(const RuntimeOptions& options);
  // Wraps an already-loaded network (tests, tools).
  static absl::StatusOr<std::unique_ptr<MotionPriorRuntime>> Create(LoadedCheckpoint checkpoint,
                                                                    body::BodyModel body);
  ~MotionPriorRuntime();

  const CheckpointMetadata& metadata() const;
  const body::BodyModel& body_model() const;
  // The network and its metadata, for callers that optimize through it (the
  // completion differentiates the decoder with respect to its inputs). The
  // module is in eval mode and must not be modified.
  const LoadedCheckpoint& checkpoint() const;
  int64_t num_primitives() const;
  int64_t latent_dim() const;

  // `motion` must pass ValidateBodyMotion and have >= 2 frames over a positive
  // duration. Its betas are cut or zero-padded to the model's num_betas.
  absl::StatusOr<Latents> Encode(const motion::BodyMotion& motion) const;
  // With refinement (options) and its report (optional). With a zero budget
  // it gives Encode(motion)'s latents.
  absl::StatusOr<Latents> Encode(const motion::BodyMotion& motion, const EncodeOptions& options,
                                 EncodeReport* report) const;
  // Several motions in one forward pass (padding handles unequal lengths).
  absl::StatusOr<std::vector<Latents>> EncodeBatch(const std::vector<const motion::BodyMotion*>& motions) const;

  // `timestamps` [T] seconds, finite, non-decreasing, T >= 1.
  absl::StatusOr<DecodedMotion> Decode(const Latents& latents, const at::Tensor& timestamps,
                                       const DecodeOptions& options = {}) const;

  // Latents drawn from the learned sequence prior or N(0, I) (options.prior),
  // with the options' betas (default the mean body), start_time 0, origin 0
  // and heading 0. The same options and seed give the same latents bit for bit.
  absl::StatusOr<std::vector<Latents>> Sample(const SampleOptions& options, SampleReport* report = nullptr) const;
  // `motion` as for Encode; needs the learned prior.
  absl::StatusOr<std::vector<Latents>> Continue(const motion::BodyMotion& motion, const ContinueOptions& options,
                                                SampleReport* report = nullptr) const;

  // Loads a sequence prior trained for this runtime's prior (version, step,
  // m, D and S must match). Call before sharing the runtime.
  absl::Status LoadSequencePrior(const std::string& path);
  bool has_sequence_prior() const;
  // Its metadata; only when has_sequence_prior().
  const SequencePriorMetadata& sequence_prior_metadata() const;
  // -log p(z | T, beta) of `latents` under the sequence prior, in nats per
  // latent dimension (m x D of them): how far the codes are from the motions
  // the prior was trained on (the validation windows average about -0.6).
  // Checked as Decode checks latents; FAILED_PRECONDITION without a
  // sequence prior.
  absl::StatusOr<double> LatentNegativeLogLikelihood(const Latents& latents) const;

  // Checks a Latents against this model (shapes, finiteness, duration > 0).
  absl::Status ValidateLatents(const Latents& latents) const;

 private:
  struct State;
  explicit MotionPriorRuntime(std::unique_ptr<State> state);
  // The median lowest-foot-joint height of `latents` decoded at 30 fps (at
  // most 301 times).
  absl::StatusOr<double> DecodedFootHeight(const Latents& latents) const;
  std::unique_ptr<State> state_;
};

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_PRIOR_RUNTIME_H_
