#include "core/model/prior_runtime.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/model/joint_rig.h"
#include "core/model/latent_refinement.h"
#include "core/model/losses.h"
#include "core/model/motion_prior.h"
#include "core/model/motion_batch.h"
#include "core/model/vertical_turn.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::model {

namespace {

// A loop for float and double (what the service passes), tensor operations
// for other types: at these sizes the three operations of
// isfinite().all().item() cost more than the check.
template <typename T>
bool AllFiniteIn(const at::Tensor& contiguous) {
  const T* data = contiguous.data_ptr<T>();
  return std::all_of(data, data + contiguous.numel(), [](T v) { return std::isfinite(v); });
}

bool AllFinite(const at::Tensor& t) {
  if (t.scalar_type() == at::kFloat) return AllFiniteIn<float>(t.contiguous());
  if (t.scalar_type() == at::kDouble) return AllFiniteIn<double>(t.contiguous());
  return at::isfinite(t).all().item<bool>();
}

}  // namespace

struct MotionPriorRuntime::State {
  LoadedCheckpoint checkpoint;
  body::BodyModel body;
  JointRig joints;  // The body's joints folded for posing decoded motions.
};

MotionPriorRuntime::MotionPriorRuntime(std::unique_ptr<State> state) : state_(std::move(state)) {}
MotionPriorRuntime::~MotionPriorRuntime() = default;

absl::StatusOr<std::unique_ptr<MotionPriorRuntime>> MotionPriorRuntime::Load(const RuntimeOptions& options) {
  MP_ASSIGN_OR_RETURN(body::BodyModel body, body::BodyModel::Load(options.body_model));
  MP_ASSIGN_OR_RETURN(LoadedCheckpoint checkpoint,
                      LoadCheckpoint(options.checkpoint,
                                     options.require_matching_body_model ? body.fingerprint() : std::string()));
  return Create(std::move(checkpoint), std::move(body));
}

absl::StatusOr<std::unique_ptr<MotionPriorRuntime>> MotionPriorRuntime::Create(LoadedCheckpoint checkpoint,
                                                                               body::BodyModel body) {
  if (checkpoint.model.is_empty()) return absl::InvalidArgumentError("MotionPriorRuntime: no network");
  if (body.num_joints() < 22) {
    return absl::InvalidArgumentError(absl::StrCat(body.name(), ": needs the SMPL body joints (22), has ",
                                                   body.num_joints()));
  }
  checkpoint.model->eval();
  JointRig joints = JointRig::FromBodyModel(body);
  auto state = std::make_unique<State>(State{std::move(checkpoint), std::move(body), std::move(joints)});
  return std::unique_ptr<MotionPriorRuntime>(new MotionPriorRuntime(std::move(state)));
}

const CheckpointMetadata& MotionPriorRuntime::metadata() const { return state_->checkpoint.metadata; }
const body::BodyModel& MotionPriorRuntime::body_model() const { return state_->body; }
const LoadedCheckpoint& MotionPriorRuntime::checkpoint() const { return state_->checkpoint; }
int64_t MotionPriorRuntime::num_primitives() const { return metadata().options.num_primitives; }
int64_t MotionPriorRuntime::latent_dim() const { return metadata().options.latent_dim; }

absl::StatusOr<Latents> MotionPriorRuntime::Encode(const motion::BodyMotion& motion) const {
  MP_ASSIGN_OR_RETURN(std::vector<Latents> latents, EncodeBatch({&motion}));
  return std::move(latents[0]);
}

absl::StatusOr<Latents> MotionPriorRuntime::Encode(const motion::BodyMotion& motion, const EncodeOptions& options,
                                                   EncodeReport* report) const {
  MP_ASSIGN_OR_RETURN(Latents latents, Encode(motion));
  EncodeReport local;
  EncodeReport& r = report != nullptr ? *report : local;
  r = EncodeReport();
  RefinementOptions refinement;
  refinement.max_iterations = options.refine_iterations;
  refinement.max_milliseconds = options.refine_milliseconds;
  refinement.learning_rate = options.refine_learning_rate;
  MP_RETURN_IF_ERROR(refinement.Validate());
  if (options.refine_iterations == 0) {
    r.stop_reason = "no budget";
    return latents;
  }
  // Long motions refine on kRefineFrames evenly spaced frames (first and
  // last kept, so the clip's time span, and so tau, is unchanged): the cost
  // of a step is then bounded whatever the input's length.
  motion::BodyMotion subset = motion;
  if (motion.num_frames() > kRefineFrames) {
    const at::Tensor index = at::linspace(0, motion.num_frames() - 1, kRefineFrames).round().to(at::kLong);
    subset.rotations = motion.rotations.index_select(0, index);
    subset.translation = motion.translation.index_select(0, index);
    subset.timestamps = motion.timestamps.index_select(0, index);
  }
  MP_ASSIGN_OR_RETURN(MotionBatch batch, MakeMotionBatch({&subset}, metadata().options.num_betas));
  MotionPriorImpl& prior = *state_->checkpoint.model;
  RefinementSummary summary;
  MP_ASSIGN_OR_RETURN(const at::Tensor z, RefineLatents(prior, batch, latents.mu.unsqueeze(0), refinement,
                                                        &state_->body, &summary));
  return CatchTorchErrors("Encode", [&]() -> absl::StatusOr<Latents> {
    torch::NoGradGuard no_grad;
    const torch::Tensor truth = BodyJoints(state_->body, batch.betas, batch.rotations, batch.translation);
    auto mpjpe_mm = [&](const torch::Tensor& codes) {
      const DecoderOutput d = prior.Decode(codes, batch.betas, batch.duration, batch.tau);
      return 1000.0 *
             (BodyJoints(state_->body, batch.betas, d.rotations, d.translation) - truth).norm(2, -1).mean().item<double>();
    };
    r.refine_iterations = summary.iterations;
    r.stop_reason = summary.stop_reason;
    r.loss_before = summary.initial_loss;
    r.loss_after = summary.final_loss;
    r.milliseconds = summary.milliseconds;
    r.mpjpe_before_mm = mpjpe_mm(latents.mu.unsqueeze(0));
    r.mpjpe_after_mm = mpjpe_mm(z);
    latents.z = z[0].contiguous();
    return latents;
  });
}

absl::StatusOr<std::vector<Latents>> MotionPriorRuntime::EncodeBatch(
    const std::vector<const motion::BodyMotion*>& motions) const {
  MP_ASSIGN_OR_RETURN(MotionBatch batch, MakeMotionBatch(motions, metadata().options.num_betas));
  return CatchTorchErrors("Encode", [&]() -> absl::StatusOr<std::vector<Latents>> {
    torch::NoGradGuard no_grad;
    const EncoderOutput encoded = state_->checkpoint.model->Encode(batch);
    std::vector<Latents> out;
    for (int64_t i = 0; i < batch.size(); ++i) {
      Latents l;
      l.mu = encoded.mu[i].contiguous();
      l.z = l.mu;
      l.sigma = encoded.log_sigma[i].exp().contiguous();
      l.betas = batch.betas[i].contiguous();
      l.duration = batch.duration[i].item<double>();
      l.start_time = batch.start_time[i].item<double>();
      l.origin = batch.origin[i].contiguous();
      l.heading = batch.heading[i].item<double>();
      out.push_back(std::move(l));
    }
    return out;
  });
}

absl::Status MotionPriorRuntime::ValidateLatents(const Latents& l) const {
  const int64_t m = num_primitives(), d = latent_dim(), s = metadata().options.num_betas;
  auto check = [](const at::Tensor& t, std::vector<int64_t> shape, const char* field) -> absl::Status {
    if (!t.defined() || t.sizes() != at::IntArrayRef(shape)) {
      return absl::InvalidArgumentError(absl::StrCat(field, ": expected shape ", c10::str(at::IntArrayRef(shape)),
                                                     ", got ", t.defined() ? c10::str(t.sizes()) : "nothing"));
    }
    if (!AllFinite(t)) {
      return absl::InvalidArgumentError(absl::StrCat(field, ": contains NaN or infinite values"));
    }
    return absl::OkStatus();
  };
  MP_RETURN_IF_ERROR(check(l.z, {m, d}, "z"));
  MP_RETURN_IF_ERROR(check(l.betas, {s}, "betas"));
  MP_RETURN_IF_ERROR(check(l.origin, {3}, "origin"));
  if (!(std::isfinite(l.duration) && l.duration > 0)) {
    return absl::InvalidArgumentError(absl::StrCat("duration: must be a positive number of seconds, got ", l.duration));
  }
  if (!std::isfinite(l.start_time)) return absl::InvalidArgumentError("start_time: must be finite");
  if (!std::isfinite(l.heading)) return absl::InvalidArgumentError("heading: must be finite");
  return absl::OkStatus();
}

absl::StatusOr<DecodedMotion> MotionPriorRuntime::Decode(const Latents& latents, const at::Tensor& timestamps,
                                                         const DecodeOptions& options) const {
  MP_RETURN_IF_ERROR(ValidateLatents(latents));
  return CatchTorchErrors("Decode", [&]() -> absl::StatusOr<DecodedMotion> {
    if (!timestamps.defined() || timestamps.dim() != 1 || timestamps.size(0) == 0) {
      return absl::InvalidArgumentError("timestamps: expected a non-empty [T] array of seconds");
    }
    const at::Tensor t = timestamps.to(at::kDouble).contiguous();
    const double* seconds = t.data_ptr<double>();
    const int64_t n = t.size(0);
    // Per element, in loops: a Decode of 31 timestamps does ~0.5 ms of
    // arithmetic, and each tensor operation here would add ~5 us.
    at::Tensor tau = at::empty({n}, at::kFloat);
    for (int64_t i = 0; i < n; ++i) {
      if (!std::isfinite(seconds[i])) return absl::InvalidArgumentError("timestamps: contain NaN or infinite values");
      if (i > 0 && seconds[i] < seconds[i - 1]) {
        return absl::InvalidArgumentError("timestamps: must be sorted in non-decreasing order");
      }
      tau.data_ptr<float>()[i] = static_cast<float>((seconds[i] - latents.start_time) / latents.duration);
    }
    torch::NoGradGuard no_grad;
    const at::Tensor betas = latents.betas.to(at::kFloat);
    const SparseDecoderOutput decoded = state_->checkpoint.model->DecodeSparse(
        latents.z.to(at::kFloat), betas, at::full({}, latents.duration, at::kFloat), tau, kNegligibleBlendWeight);
    // Undo the batch's canonicalization (MakeMotionBatch): heading first,
    // then the start position.
    DecodedMotion out;
    out.motion.rotations = decoded.rotations;      // [n, 20, 6], contiguous
    out.motion.translation = decoded.translation;  // [n, 3], contiguous
    const at::Tensor origin = latents.origin.to(at::kFloat).contiguous();
    const float cos_heading = std::cos(static_cast<float>(latents.heading));
    const float sin_heading = std::sin(static_cast<float>(latents.heading));
    float* rotations = out.motion.rotations.data_ptr<float>();
    float* translation = out.motion.translation.data_ptr<float>();
    for (int64_t i = 0; i < n; ++i) {
      float* root = rotations + i * body::kNumModelledJoints * 6;
      TurnAboutVertical(cos_heading, sin_heading, root, root);
      TurnAboutVertical(cos_heading, sin_heading, root + 3, root + 3);
      TurnAboutVertical(cos_heading, sin_heading, translation + i * 3, translation + i * 3);
      for (int a = 0; a < 3; ++a) translation[i * 3 + a] += origin.data_ptr<float>()[a];
    }
    out.motion.timestamps = t.to(at::kFloat);
    out.motion.betas = betas;
    if (options.joints) out.joints = state_->joints.PosedJoints(betas, out.motion.rotations, out.motion.translation);
    if (options.vertices) {
      const at::Tensor full = motion::ModelledToSmplRotations(out.motion.rotations.unsqueeze(0));
      const int64_t s = std::min<int64_t>(betas.size(0), state_->body.num_betas());
      const int64_t joints = std::min<int64_t>(full.size(2), state_->body.num_joints());
      out.vertices = state_->body
                         .Forward(betas.narrow(0, 0, s).unsqueeze(0), full.narrow(2, 0, joints),
                                  out.motion.translation.unsqueeze(0))
                         .vertices[0]
                         .contiguous();
    }
    return out;
  });
}

absl::StatusOr<std::vector<Latents>> MotionPriorRuntime::Sample(const SampleOptions& options) const {
  if (options.count < 1) return absl::InvalidArgumentError("count: must be >= 1");
  if (!(std::isfinite(options.duration) && options.duration > 0)) {
    return absl::InvalidArgumentError("duration: must be a positive number of seconds");
  }
  if (!(options.temperature >= 0 && std::isfinite(options.temperature))) {
    return absl::InvalidArgumentError("temperature: must be >= 0");
  }
  return CatchTorchErrors("Sample", [&]() -> absl::StatusOr<std::vector<Latents>> {
    // A private generator: concurrent calls with the same seed give the same
    // latents and do not disturb the global one.
    auto generator = at::make_generator<at::CPUGeneratorImpl>(options.seed);
    std::vector<Latents> out;
    for (int64_t i = 0; i < options.count; ++i) {
      Latents l;
      l.z = at::normal(0.0, options.temperature, {num_primitives(), latent_dim()}, generator);
      l.mu = at::zeros_like(l.z);
      l.sigma = at::ones_like(l.z);
      l.betas = at::zeros({metadata().options.num_betas}, at::kFloat);
      l.duration = options.duration;
      l.start_time = 0.0;
      l.origin = at::zeros({3}, at::kFloat);
      out.push_back(std::move(l));
    }
    return out;
  });
}

}  // namespace motionprior::model
