#include "core/model/prior_runtime.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/model/foot_height.h"
#include "core/model/joint_rig.h"
#include "core/model/latent_refinement.h"
#include "core/model/value_ranges.h"
#include "core/model/losses.h"
#include "core/model/motion_prior.h"
#include "core/model/motion_batch.h"
#include "core/model/sequence_prior.h"
#include "core/model/vertical_turn.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::model {

namespace {

// The runtime only runs its networks: the fits that differentiate through
// them (refinement, completion) want gradients of their own variables, and
// leaving the weights' requires_grad on made every such backward also
// compute, and accumulate into shared .grad tensors, gradients nobody reads.
void FreezeWeights(torch::nn::Module& module) {
  for (at::Tensor& parameter : module.parameters()) parameter.requires_grad_(false);
}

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


absl::Status CheckRange(const at::Tensor& t, double limit, const char* field) {
  if (!AllFinite(t)) return absl::InvalidArgumentError(absl::StrCat(field, ": contains NaN or infinite values"));
  if (t.numel() > 0 && t.abs().max().item<double>() > limit) {
    return absl::InvalidArgumentError(absl::StrCat(field, ": values must be within +-", limit));
  }
  return absl::OkStatus();
}

absl::Status CheckTemperature(double temperature) {
  if (!(temperature >= 0 && temperature <= kMaxTemperature)) {
    return absl::InvalidArgumentError(absl::StrCat("temperature: must be in [0, ", kMaxTemperature, "], got ",
                                                   temperature));
  }
  return absl::OkStatus();
}

// The last guard before an answer leaves: inputs are range-checked where
// they arrive, and should the network still produce NaN or infinity the
// caller gets an error, never numbers it cannot use (issue 18).
absl::Status CheckOutputFinite(const at::Tensor& t, const char* call, const char* what) {
  if (!t.defined() || AllFinite(t)) return absl::OkStatus();
  return absl::InternalError(absl::StrCat(call, " produced non-finite ", what,
                                          " for this input (outside what the model handles; please report it)"));
}

}  // namespace

struct MotionPriorRuntime::State {
  LoadedCheckpoint checkpoint;
  body::BodyModel body;
  JointRig joints;  // The body's joints folded for posing decoded motions.
  LoadedSequencePrior sequence;  // .prior is empty when none is loaded.
};

MotionPriorRuntime::MotionPriorRuntime(std::unique_ptr<State> state) : state_(std::move(state)) {}
MotionPriorRuntime::~MotionPriorRuntime() = default;

absl::StatusOr<std::unique_ptr<MotionPriorRuntime>> MotionPriorRuntime::Load(const RuntimeOptions& options) {
  MP_ASSIGN_OR_RETURN(body::BodyModel body, body::BodyModel::Load(options.body_model));
  MP_ASSIGN_OR_RETURN(LoadedCheckpoint checkpoint,
                      LoadCheckpoint(options.checkpoint,
                                     options.require_matching_body_model ? body.fingerprint() : std::string()));
  MP_ASSIGN_OR_RETURN(std::unique_ptr<MotionPriorRuntime> runtime, Create(std::move(checkpoint), std::move(body)));
  if (!options.sequence_prior.empty()) MP_RETURN_IF_ERROR(runtime->LoadSequencePrior(options.sequence_prior));
  return runtime;
}

absl::Status MotionPriorRuntime::LoadSequencePrior(const std::string& path) {
  MP_ASSIGN_OR_RETURN(LoadedSequencePrior loaded, model::LoadSequencePrior(path, &metadata()));
  FreezeWeights(*loaded.prior);
  state_->sequence = std::move(loaded);
  return absl::OkStatus();
}

bool MotionPriorRuntime::has_sequence_prior() const { return !state_->sequence.prior.is_empty(); }
const SequencePriorMetadata& MotionPriorRuntime::sequence_prior_metadata() const { return state_->sequence.metadata; }

absl::StatusOr<double> MotionPriorRuntime::LatentNegativeLogLikelihood(const Latents& latents) const {
  if (!has_sequence_prior()) {
    return absl::FailedPreconditionError("the latents' likelihood needs the learned sequence prior; none is loaded");
  }
  MP_RETURN_IF_ERROR(ValidateLatents(latents));
  return CatchTorchErrors("LatentNegativeLogLikelihood", [&]() -> absl::StatusOr<double> {
    torch::NoGradGuard no_grad;
    const at::Tensor z = latents.z.to(torch::kFloat).unsqueeze(0);
    const at::Tensor nll = state_->sequence.prior->NegativeLogLikelihood(
        z, latents.betas.to(torch::kFloat).unsqueeze(0),
        torch::full({1}, std::log(latents.duration), torch::kFloat));
    return nll.item<double>() / static_cast<double>(latents.z.numel());
  });
}

absl::StatusOr<std::unique_ptr<MotionPriorRuntime>> MotionPriorRuntime::Create(LoadedCheckpoint checkpoint,
                                                                               body::BodyModel body) {
  if (checkpoint.model.is_empty()) return absl::InvalidArgumentError("MotionPriorRuntime: no network");
  if (body.num_joints() < 22) {
    return absl::InvalidArgumentError(absl::StrCat(body.name(), ": needs the SMPL body joints (22), has ",
                                                   body.num_joints()));
  }
  checkpoint.model->eval();
  FreezeWeights(*checkpoint.model);
  JointRig joints = JointRig::FromBodyModel(body);
  auto state = std::make_unique<State>(State{std::move(checkpoint), std::move(body), std::move(joints), {}});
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
  MP_RETURN_IF_ERROR(refinement.Validate());
  if (options.refine_iterations == 0) {
    r.stop_reason = "no budget";
    return latents;
  }
  // What an optimization through the decoder fits, at a cost bounded
  // whatever the input's length.
  const motion::BodyMotion subset = motion::EvenlySpacedFrames(motion, kRefineFrames);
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
  std::vector<motion::BodyMotion> seen;  // What the encoder sees of each (kEncoderFrames).
  seen.reserve(motions.size());
  std::vector<const motion::BodyMotion*> pointers;
  for (const motion::BodyMotion* m : motions) {
    if (m == nullptr) return absl::InvalidArgumentError("Encode: a null motion");
    MP_RETURN_IF_ERROR(motion::ValidateBodyMotion(*m));  // Whole, before a subset is cut.
    seen.push_back(motion::EvenlySpacedFrames(*m, kEncoderFrames));
  }
  for (const motion::BodyMotion& m : seen) pointers.push_back(&m);
  MP_ASSIGN_OR_RETURN(MotionBatch batch, MakeMotionBatch(pointers, metadata().options.num_betas));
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
    MP_RETURN_IF_ERROR(CheckOutputFinite(encoded.mu, "Encode", "latents"));
    MP_RETURN_IF_ERROR(CheckOutputFinite(encoded.log_sigma, "Encode", "latent spreads"));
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
    MP_RETURN_IF_ERROR(CheckOutputFinite(out.motion.rotations, "Decode", "rotations"));
    MP_RETURN_IF_ERROR(CheckOutputFinite(out.motion.translation, "Decode", "translations"));
    MP_RETURN_IF_ERROR(CheckOutputFinite(out.joints, "Decode", "joint positions"));
    MP_RETURN_IF_ERROR(CheckOutputFinite(out.vertices, "Decode", "vertices"));
    return out;
  });
}

const char* SamplePriorName(SamplePrior prior) {
  switch (prior) {
    case SamplePrior::kLearned:
      return "learned";
    case SamplePrior::kGaussian:
      return "gaussian";
    case SamplePrior::kDefault:
      break;
  }
  return "default";
}

absl::Status SampleOptions::Validate(int64_t num_primitives, int64_t latent_dim, int64_t num_betas) const {
  if (count < 1) return absl::InvalidArgumentError("count: must be >= 1");
  if (!(std::isfinite(duration) && duration > 0 && duration <= kMaxSampleSeconds)) {
    return absl::InvalidArgumentError(
        absl::StrCat("duration: must be a positive number of seconds up to ", kMaxSampleSeconds));
  }
  MP_RETURN_IF_ERROR(CheckTemperature(temperature));
  if (betas.defined()) {
    if (betas.dim() != 1 || betas.size(0) > num_betas) {
      return absl::InvalidArgumentError(absl::StrCat("betas: expected at most ", num_betas,
                                                     " shape coefficients, got shape ", c10::str(betas.sizes())));
    }
    MP_RETURN_IF_ERROR(CheckRange(betas, kMaxAbsBeta, "betas"));
  }
  if (given.defined()) {
    if (given.dim() != 2 || given.size(0) < 1 || given.size(0) >= num_primitives || given.size(1) != latent_dim) {
      return absl::InvalidArgumentError(absl::StrCat("given: expected [k, ", latent_dim, "] primitives with 1 <= k < ",
                                                     num_primitives, ", got shape ", c10::str(given.sizes())));
    }
    MP_RETURN_IF_ERROR(CheckRange(given, kMaxAbsLatent, "given"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::vector<Latents>> MotionPriorRuntime::Sample(const SampleOptions& options,
                                                                SampleReport* report) const {
  const int64_t m = num_primitives(), d = latent_dim(), s = metadata().options.num_betas;
  MP_RETURN_IF_ERROR(options.Validate(m, d, s));
  SamplePrior prior = options.prior;
  if (prior == SamplePrior::kDefault) prior = has_sequence_prior() ? SamplePrior::kLearned : SamplePrior::kGaussian;
  if (prior == SamplePrior::kLearned && !has_sequence_prior()) {
    return absl::FailedPreconditionError(
        "prior: the learned sequence prior was asked for, but none is loaded (server: --sequence-prior)");
  }
  return CatchTorchErrors("Sample", [&]() -> absl::StatusOr<std::vector<Latents>> {
    torch::NoGradGuard no_grad;
    // A private generator: concurrent calls with the same seed give the same
    // latents and do not disturb the global one.
    auto generator = at::make_generator<at::CPUGeneratorImpl>(options.seed);
    at::Tensor betas = at::zeros({s}, at::kFloat);
    if (options.betas.defined()) betas.narrow(0, 0, options.betas.size(0)).copy_(options.betas);
    const at::Tensor given = options.given.defined() ? options.given.to(at::kFloat) : at::Tensor();
    at::Tensor z;  // [count, m, D]
    if (prior == SamplePrior::kLearned) {
      z = state_->sequence.prior->Sample(
          betas.unsqueeze(0).expand({options.count, s}).contiguous(),
          at::full({options.count}, std::log(options.duration), at::kFloat),
          given.defined() ? given.unsqueeze(0).expand({options.count, given.size(0), d}).contiguous() : at::Tensor(),
          options.temperature, generator);
    } else {
      z = at::normal(0.0, options.temperature, {options.count, m, d}, generator);
      if (given.defined()) z.narrow(1, 0, given.size(0)).copy_(given.unsqueeze(0).expand({options.count, -1, -1}));
    }
    MP_RETURN_IF_ERROR(CheckOutputFinite(z, "Sample", "latents"));
    if (report != nullptr) {
      report->prior = prior;
      report->sequence_prior_version = prior == SamplePrior::kLearned ? sequence_prior_metadata().version : "";
    }
    std::vector<Latents> out;
    for (int64_t i = 0; i < options.count; ++i) {
      Latents l;
      l.z = z[i].contiguous();
      // N(0, I)'s samples keep the prior's own mean and spread; a learned
      // sample is its own best guess.
      l.mu = prior == SamplePrior::kLearned ? l.z : at::zeros_like(l.z);
      l.sigma = at::ones_like(l.z);
      l.betas = betas;
      l.duration = options.duration;
      l.start_time = 0.0;
      l.origin = at::zeros({3}, at::kFloat);
      if (options.ground && has_sequence_prior() && sequence_prior_metadata().foot_height != 0.0) {
        MP_ASSIGN_OR_RETURN(const double feet, DecodedFootHeight(l));
        l.origin[1] = sequence_prior_metadata().foot_height - feet;
      }
      out.push_back(std::move(l));
    }
    return out;
  });
}

absl::StatusOr<double> MotionPriorRuntime::DecodedFootHeight(const Latents& latents) const {
  // The median needs the whole motion, not its ends: the corpus's 30 fps, but
  // at most 301 evenly spaced times, so a 600 s draw costs what a 10 s one does.
  const int64_t frames =
      std::clamp<int64_t>(static_cast<int64_t>(std::lround(latents.duration * 30.0)) + 1, 2, 301);
  const at::Tensor timestamps =
      at::linspace(latents.start_time, latents.start_time + latents.duration, frames, at::kDouble);
  MP_ASSIGN_OR_RETURN(const DecodedMotion decoded, Decode(latents, timestamps, {.joints = true}));
  return MedianFootHeight(decoded.joints);
}

absl::StatusOr<std::vector<Latents>> MotionPriorRuntime::Continue(const motion::BodyMotion& motion,
                                                                  const ContinueOptions& options,
                                                                  SampleReport* report) const {
  const int64_t m = num_primitives();
  if (!(std::isfinite(options.extra_duration) && options.extra_duration > 0 &&
        options.extra_duration <= kMaxSampleSeconds)) {
    return absl::InvalidArgumentError(
        absl::StrCat("extra_duration: must be a positive number of seconds up to ", kMaxSampleSeconds));
  }
  if (options.count < 1) return absl::InvalidArgumentError("count: must be >= 1");
  MP_RETURN_IF_ERROR(CheckTemperature(options.temperature));
  if (options.fit_iterations < 0 || options.fit_iterations > 10000) {
    return absl::InvalidArgumentError("fit_iterations: must be in [0, 10000]");
  }
  if (!(options.fit_milliseconds >= 0 && std::isfinite(options.fit_milliseconds))) {
    return absl::InvalidArgumentError("fit_milliseconds: must be >= 0");
  }
  if (!has_sequence_prior()) {
    return absl::FailedPreconditionError("continuing a motion needs the learned sequence prior; none is loaded");
  }
  const motion::BodyMotion subset = motion::EvenlySpacedFrames(motion, kRefineFrames);
  MP_ASSIGN_OR_RETURN(MotionBatch batch, MakeMotionBatch({&subset}, metadata().options.num_betas));
  MotionPriorImpl& prior = *state_->checkpoint.model;
  at::Tensor given;
  MP_RETURN_IF_ERROR(CatchTorchErrors("Continue", [&]() -> absl::Status {
    // The given motion is the first part of a motion of the total duration:
    // its frames' tau shrink to [0, T_given / T].
    const double given_duration = batch.duration[0].item<double>();
    const double total = given_duration + options.extra_duration;
    batch.tau = batch.tau * (given_duration / total);
    batch.duration = at::full_like(batch.duration, total);
    // The primitives whose segments the given motion covers: k of m, in
    // proportion to its share of the total (at least 1, at most m - 1).
    const int64_t k =
        std::clamp<int64_t>(static_cast<int64_t>(std::llround(m * given_duration / total)), 1, m - 1);
    at::Tensor start;
    {
      torch::NoGradGuard no_grad;
      start = prior.Encode(batch).mu;
    }
    RefinementOptions fit;
    fit.max_iterations = options.fit_iterations;
    fit.max_milliseconds = options.fit_milliseconds;
    MP_ASSIGN_OR_RETURN(const at::Tensor z, RefineLatents(prior, batch, start, fit, &state_->body, nullptr));
    given = z[0].narrow(0, 0, k).contiguous();
    return absl::OkStatus();
  }));
  SampleOptions sample;
  sample.count = options.count;
  sample.duration = batch.duration[0].item<double>();
  sample.seed = options.seed;
  sample.temperature = options.temperature;
  sample.prior = SamplePrior::kLearned;
  sample.betas = batch.betas[0];
  sample.given = given;
  MP_ASSIGN_OR_RETURN(std::vector<Latents> out, Sample(sample, report));
  for (Latents& l : out) {
    l.start_time = batch.start_time[0].item<double>();
    l.origin = batch.origin[0].contiguous();
    l.heading = batch.heading[0].item<double>();
  }
  return out;
}

}  // namespace motionprior::model
