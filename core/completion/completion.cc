#include "core/completion/completion.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/completion/init_encoder.h"
#include "core/completion/segment_repair.h"
#include "core/geometry/chamfer.h"
#include "core/geometry/farthest_point_sampling.h"
#include "core/model/motion_batch.h"
#include "core/motion/body_motion.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::completion {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Starts whose headings are closer than this are one facing.
constexpr double kDistinctFacing = M_PI / 3;

// A segment repair splices and encodes the fit's motion at this rate.
constexpr double kRepairFps = 30.0;

// The free variables of the fit.
struct FitVariables {
  torch::Tensor z;        // [m, D]
  torch::Tensor betas;    // [S]
  torch::Tensor heading;  // [] radians
  torch::Tensor origin;   // [2] (x, z) metres
};

// A start at given latents: their z, betas, heading and origin (x, z).
FitVariables StartAt(const model::Latents& latents) {
  torch::NoGradGuard no_grad;
  return {latents.z.to(torch::kFloat).clone(), latents.betas.to(torch::kFloat).clone(),
          torch::full({}, latents.heading, torch::kFloat),
          torch::stack({latents.origin[0], latents.origin[2]}).to(torch::kFloat)};
}

FitVariables Snapshot(const FitVariables& x) {
  return FitVariables{x.z.detach().clone(), x.betas.detach().clone(), x.heading.detach().clone(),
                      x.origin.detach().clone()};
}

// What a fit is scored against: the observed frames it sees (their
// normalized times and clouds) and the mesh vertices it compares.
struct FitTarget {
  const geometry::PointCloudChamfer* chamfer = nullptr;
  torch::Tensor tau;            // [1, frames seen]
  torch::Tensor vertex_subset;  // undefined: every vertex
};

// The full target (every frame, options.chamfer_vertices) and the coarse one
// the start is chosen on: `start_frames` frames spread over the sequence and
// `start_vertices` vertices (choosing a start needs the overall fit only).
struct FitTargets {
  FitTarget full;
  FitTarget coarse;
  PointCloudSequence coarse_clouds;                    // the frames `coarse` sees
  std::optional<geometry::PointCloudChamfer> coarse_chamfer;  // when those are a subset
};

// One Adam run's outcome: the iterate with the lowest loss and how it ended.
struct FitRun {
  FitVariables best;
  double best_loss = std::numeric_limits<double>::infinity();
  double best_chamfer = 0.0;
  torch::Tensor best_per_cloud;  // [frames seen] mm, at `best`
  int64_t best_iteration = 0;
  int64_t iterations = 0;
  bool converged = false;
};

// The fixed parts of one completion: the network, the body, the clouds'
// timing and the options; it scores latents against a target and fits them.
class CompletionFit {
 public:
  CompletionFit(model::MotionPrior network, const body::BodyModel& body, const PointCloudSequence& clouds,
                const CompletionOptions& options, Clock::time_point start)
      : network_(network),
        body_(body),
        options_(options),
        start_(start),
        t0_(clouds.timestamps.front()),
        duration_(clouds.timestamps.back() - t0_),
        duration_tensor_(torch::full({1}, duration_, torch::kFloat)),
        shape_count_(std::min<int64_t>(network->options.num_betas, body.num_betas())) {
    const int64_t frames = static_cast<int64_t>(clouds.points.size());
    tau_ = torch::empty({1, frames}, torch::kFloat);
    for (int64_t f = 0; f < frames; ++f) tau_[0][f] = static_cast<float>((clouds.timestamps[f] - t0_) / duration_);
  }

  double t0() const { return t0_; }
  double duration() const { return duration_; }

  // Where the next main fit lies in the progress the caller sees: after
  // `done` iterations of `total` (several finalists are one progress bar).
  void SetProgressSpan(int64_t done, int64_t total) {
    progress_done_ = done;
    progress_total_ = total;
  }

  absl::StatusOr<std::unique_ptr<FitTargets>> MakeTargets(const PointCloudSequence& clouds,
                                                          const geometry::PointCloudChamfer& chamfer) {
    auto targets = std::make_unique<FitTargets>();
    targets->full = {&chamfer, tau_, {}};
    MP_ASSIGN_OR_RETURN(targets->full.vertex_subset, ChamferVertexSubset(body_, options_.chamfer_vertices));
    targets->coarse = targets->full;
    targets->coarse_clouds = clouds;
    const int64_t frames = static_cast<int64_t>(clouds.points.size());
    if (options_.start_frames > 0 && options_.start_frames < frames) {
      targets->coarse_clouds = {};
      const torch::Tensor seen =
          torch::linspace(0, frames - 1, options_.start_frames, torch::kDouble).round().to(torch::kLong);
      for (int64_t k = 0; k < seen.size(0); ++k) {
        targets->coarse_clouds.points.push_back(clouds.points[seen[k].item<int64_t>()]);
        targets->coarse_clouds.timestamps.push_back(clouds.timestamps[seen[k].item<int64_t>()]);
      }
      MP_ASSIGN_OR_RETURN(geometry::PointCloudChamfer created,
                          geometry::PointCloudChamfer::Create(targets->coarse_clouds.points));
      targets->coarse_chamfer.emplace(std::move(created));
      targets->coarse.chamfer = &*targets->coarse_chamfer;
      targets->coarse.tau = tau_.index_select(1, seen);
    }
    MP_ASSIGN_OR_RETURN(targets->coarse.vertex_subset, ChamferVertexSubset(body_, options_.start_vertices));
    return targets;
  }

  // Decoded, posed and skinned motion at the target's timestamps -> Chamfer
  // (mm) per frame.
  torch::Tensor ChamferMm(const FitVariables& v, const FitTarget& target) {
    const model::DecoderOutput decoded =
        network_->Decode(v.z.unsqueeze(0), v.betas.unsqueeze(0), duration_tensor_, target.tau);
    auto [rotations, translation] =
        model::RotateRootAboutVertical(decoded.rotations[0], decoded.translation[0], v.heading);
    const torch::Tensor origin = torch::stack({v.origin[0], torch::zeros({}), v.origin[1]});
    const torch::Tensor smpl = motion::ModelledToSmplRotations(rotations.unsqueeze(0));
    const torch::Tensor vertices =
        body_.Forward(v.betas.narrow(0, 0, shape_count_).unsqueeze(0),
                      smpl.narrow(2, 0, std::min<int64_t>(smpl.size(2), body_.num_joints())),
                      (translation + origin).unsqueeze(0))
            .vertices[0];
    const torch::Tensor& subset = target.vertex_subset;
    return 1000.0 * target.chamfer->Distance(subset.defined() ? vertices.index_select(1, subset) : vertices);
  }

  // One Adam run from `from`, keeping the iterate with the lowest loss. The
  // loss is evaluated at the iterate before each step, so iterate k (0 = the
  // start) is the one whose loss is reported at iteration k + 1; the last
  // step's iterate is evaluated after the loop. `main`: the fit the caller
  // sees (progress, plateau schedule); otherwise a fixed number of steps.
  absl::StatusOr<FitRun> RunAdam(const FitVariables& from, const torch::Tensor& z_anchor, int64_t max_iterations,
                                 bool main, const FitTarget& target) {
    FitVariables v{from.z.clone().requires_grad_(true), from.betas.clone().requires_grad_(options_.optimize_betas),
                   from.heading.clone().requires_grad_(true), from.origin.clone().requires_grad_(true)};
    std::vector<torch::Tensor> parameters = {v.z, v.heading, v.origin};
    if (options_.optimize_betas) parameters.push_back(v.betas);
    torch::optim::Adam optimizer(parameters, torch::optim::AdamOptions(options_.learning_rate));
    torch::Tensor per_cloud;  // of the iterate loss_of saw last
    auto loss_of = [&](const FitVariables& x, torch::Tensor* chamfer_mean) {
      per_cloud = ChamferMm(x, target);
      *chamfer_mean = per_cloud.mean();
      return *chamfer_mean + options_.prior_weight * (x.z - z_anchor).square().sum();
    };

    FitRun run;
    run.best = Snapshot(v);
    PlateauSchedule schedule(options_);
    const Clock::time_point loop_start = Clock::now();
    for (int64_t it = 1; it <= max_iterations; ++it) {
      if (options_.cancelled && options_.cancelled()) {
        return absl::CancelledError(main ? absl::StrCat("completion cancelled at iteration ", progress_done_ + it)
                                         : std::string("completion cancelled while choosing its start"));
      }
      optimizer.zero_grad();
      torch::Tensor chamfer_mean;
      const torch::Tensor loss = loss_of(v, &chamfer_mean);
      const double loss_value = loss.item<double>(), chamfer_value = chamfer_mean.item<double>();
      if (loss_value < run.best_loss) {
        run.best_loss = loss_value;
        run.best_chamfer = chamfer_value;
        run.best_per_cloud = per_cloud.detach();
        run.best = Snapshot(v);
        run.best_iteration = it - 1;
      }
      loss.backward();
      optimizer.step();
      run.iterations = it;
      if (!main) continue;
      if (options_.progress) {
        CompletionProgress p;
        p.iteration = progress_done_ + it;
        p.max_iterations = std::max(progress_total_, p.iteration);
        p.loss = loss_value;
        p.chamfer_mm = chamfer_value;
        p.elapsed_seconds = SecondsSince(start_);
        p.eta_seconds = SecondsSince(loop_start) / it * (p.max_iterations - p.iteration);
        options_.progress(p);
      }
      switch (schedule.After(run.best_loss)) {
        case PlateauSchedule::kGoOn:
          break;
        case PlateauSchedule::kDecay:
          for (torch::optim::OptimizerParamGroup& group : optimizer.param_groups()) {
            static_cast<torch::optim::AdamOptions&>(group.options()).lr(schedule.learning_rate());
          }
          break;
        case PlateauSchedule::kConverged:
          run.converged = true;
          break;
      }
      if (run.converged) break;
    }
    torch::NoGradGuard no_grad;
    torch::Tensor chamfer_mean;
    const double last_loss = loss_of(v, &chamfer_mean).item<double>();
    if (last_loss < run.best_loss) {
      run.best_loss = last_loss;
      run.best_chamfer = chamfer_mean.item<double>();
      run.best_per_cloud = per_cloud.detach();
      run.best = Snapshot(v);
      run.best_iteration = run.iterations;
    }
    return run;
  }

 private:
  // The main fit's learning-rate schedule (CompletionOptions: function_tolerance,
  // patience, learning_rate_decay, learning_rate_decays).
  class PlateauSchedule {
   public:
    enum Step { kGoOn, kDecay, kConverged };
    explicit PlateauSchedule(const CompletionOptions& options)
        : options_(options), learning_rate_(options.learning_rate) {}
    double learning_rate() const { return learning_rate_; }

    // After an iteration whose lowest loss so far is `best_loss`.
    Step After(double best_loss) {
      if (!std::isfinite(reference_) || best_loss < reference_ - options_.function_tolerance * std::abs(reference_)) {
        reference_ = best_loss;
        since_gain_ = 0;
        return kGoOn;
      }
      if (++since_gain_ < options_.patience) return kGoOn;
      if (decays_ == options_.learning_rate_decays) return kConverged;
      ++decays_;
      learning_rate_ *= options_.learning_rate_decay;
      since_gain_ = 0;
      reference_ = best_loss;
      return kDecay;
    }

   private:
    const CompletionOptions& options_;
    double learning_rate_;
    double reference_ = std::numeric_limits<double>::infinity();  // best loss at the last real gain
    int64_t since_gain_ = 0;
    int64_t decays_ = 0;
  };

  model::MotionPrior network_;
  const body::BodyModel& body_;
  const CompletionOptions& options_;
  const Clock::time_point start_;
  int64_t progress_done_ = 0;
  int64_t progress_total_ = 0;
  const double t0_, duration_;
  const torch::Tensor duration_tensor_;
  const int64_t shape_count_;
  torch::Tensor tau_;  // [1, frames] the clouds' normalized times
};

// The starts among `candidates`: the `count` with the lowest Chamfer whose
// facings are distinct (kDistinctFacing apart), best first.
std::vector<int64_t> DistinctFacingStarts(const std::vector<FitVariables>& candidates,
                                          const std::vector<double>& candidate_chamfer, int64_t count) {
  std::vector<int64_t> order(candidates.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int64_t a, int64_t b) { return candidate_chamfer[a] < candidate_chamfer[b]; });
  std::vector<int64_t> starts;
  for (int64_t k : order) {
    if (static_cast<int64_t>(starts.size()) == count) break;
    const double heading = candidates[k].heading.item<double>();
    bool distinct = true;
    for (int64_t s : starts) {
      const double apart = std::remainder(heading - candidates[s].heading.item<double>(), 2 * M_PI);
      if (std::abs(apart) < kDistinctFacing) distinct = false;
    }
    if (distinct) starts.push_back(k);
  }
  return starts;
}

model::Latents LatentsOf(const FitVariables& v, double t0, double duration) {
  model::Latents l;
  l.z = v.z.contiguous();
  l.mu = l.z;
  // Completion finds a point estimate; it has no posterior spread to report.
  l.sigma = torch::ones_like(l.z);
  l.betas = v.betas.contiguous();
  l.duration = duration;
  l.start_time = t0;
  l.origin = torch::stack({v.origin[0], torch::zeros({}), v.origin[1]}).contiguous();
  l.heading = v.heading.item<double>();
  return l;
}

// Candidate starts, one per facing kHeadingCandidates apart. With the
// initialization encoder: its guess for each facing (it refines the facing it
// is given, init_encoder.h). Without: the prior's mean motion at the first
// cloud's centroid, turned to each facing. With options.initial: that alone.
std::vector<FitVariables> CandidateStarts(const PointCloudSequence& clouds, const CompletionOptions& options,
                                          LoadedInitEncoder* init, const model::MotionPriorOptions& prior) {
  torch::NoGradGuard no_grad;
  std::vector<FitVariables> candidates;
  if (options.initial) {
    candidates.push_back(StartAt(*options.initial));
  } else if (init != nullptr) {
    const InitEncoderInput input =
        MakeInitEncoderInput(clouds.points, clouds.timestamps, init->metadata.options.points_per_frame, 0);
    std::vector<InitEncoderInput> turned;
    for (int k = 0; k < kHeadingCandidates; ++k) turned.push_back(WithFacing(input, 2 * M_PI * k / kHeadingCandidates));
    const InitEncoderOutput out = init->encoder->forward(StackInitEncoderInputs(turned));
    for (int k = 0; k < kHeadingCandidates; ++k) {
      candidates.push_back({out.mu[k].clone(), out.betas[k].clone(), out.heading[k].clone(),
                            torch::stack({out.origin[k][0], out.origin[k][2]})});
    }
  } else {
    const torch::Tensor centroid = clouds.points[0].to(torch::kFloat).mean(0);
    for (int k = 0; k < kHeadingCandidates; ++k) {
      candidates.push_back({torch::zeros({prior.num_primitives, prior.latent_dim}), torch::zeros({prior.num_betas}),
                            torch::full({}, 2 * M_PI * k / kHeadingCandidates, torch::kFloat),
                            torch::stack({centroid[0], centroid[2]})});
    }
  }
  return candidates;
}

}  // namespace

absl::Status CompletionOptions::Validate() const {
  if (max_iterations < 0) return absl::InvalidArgumentError("max_iterations: must be >= 0");
  if (!(learning_rate > 0) || !std::isfinite(learning_rate)) {
    return absl::InvalidArgumentError("learning_rate: must be positive");
  }
  if (!(prior_weight >= 0) || !std::isfinite(prior_weight)) {
    return absl::InvalidArgumentError("prior_weight: must be >= 0");
  }
  if (patience < 1) return absl::InvalidArgumentError("patience: must be >= 1");
  if (!(function_tolerance >= 0) || !std::isfinite(function_tolerance)) {
    return absl::InvalidArgumentError("function_tolerance: must be >= 0");
  }
  if (!(learning_rate_decay > 0 && learning_rate_decay <= 1)) {
    return absl::InvalidArgumentError("learning_rate_decay: must be in (0, 1]");
  }
  if (learning_rate_decays < 0) return absl::InvalidArgumentError("learning_rate_decays: must be >= 0");
  if (chamfer_vertices < 0) return absl::InvalidArgumentError("chamfer_vertices: must be >= 0");
  if (start_frames < 0) return absl::InvalidArgumentError("start_frames: must be >= 0");
  if (start_vertices < 0) return absl::InvalidArgumentError("start_vertices: must be >= 0");
  if (starts < 1) return absl::InvalidArgumentError("starts: must be >= 1");
  if (start_iterations < 0) return absl::InvalidArgumentError("start_iterations: must be >= 0");
  if (finalists < 1) return absl::InvalidArgumentError("finalists: must be >= 1");
  if (!(plausibility_weight >= 0) || !std::isfinite(plausibility_weight)) {
    return absl::InvalidArgumentError("plausibility_weight: must be >= 0");
  }
  if (repair_passes < 0) return absl::InvalidArgumentError("repair_passes: must be >= 0");
  if (!(repair_window_seconds > 0) || !std::isfinite(repair_window_seconds)) {
    return absl::InvalidArgumentError("repair_window_seconds: must be positive");
  }
  if (!(repair_margin_seconds >= 0) || !std::isfinite(repair_margin_seconds)) {
    return absl::InvalidArgumentError("repair_margin_seconds: must be >= 0");
  }
  if (per_frame_finalist && !per_frame_start) {
    return absl::InvalidArgumentError("per_frame_finalist: needs per_frame_start");
  }
  if (per_frame_start) {
    if (absl::Status s = per_frame_start->Validate(); !s.ok()) {
      return absl::Status(s.code(), absl::StrCat("per_frame_start: ", s.message()));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<at::Tensor> ChamferVertexSubset(const body::BodyModel& body, int64_t count) {
  if (count <= 0 || count >= body.num_vertices()) return at::Tensor();
  return geometry::FarthestPointSubset(body.data().v_template, count);
}

PerFrameFitOptions PerFrameStartOptions() {
  PerFrameFitOptions options;
  options.iterations = 30;
  options.search_iterations = 15;
  return options;
}

void UsePerFrameStart(CompletionOptions* options) {
  options->per_frame_start = PerFrameStartOptions();
  options->per_frame_finalist = true;
}

int64_t CompletionOptions::PlannedIterations(double duration_seconds) const {
  const int64_t from_starts =
      max_iterations * (std::min(finalists, starts) + (per_frame_start && per_frame_finalist ? 1 : 0));
  const int64_t repairs = CanRepair(duration_seconds) ? repair_passes : 0;
  return (initial ? max_iterations : from_starts) + repairs * (from_starts + max_iterations);
}

bool CompletionOptions::CanRepair(double duration_seconds) const {
  return duration_seconds > repair_window_seconds + 2 * repair_margin_seconds;
}

std::string CompletionSummary::BriefReport() const {
  std::string report = absl::StrFormat(
      "completion: %s after %d iterations, Chamfer %.2f mm -> %.2f mm (iterate %d), %.2f s (init %.2f s)",
      termination == TerminationType::kConverged ? "converged" : "max iterations", iterations, initial_chamfer_mm,
      final_chamfer_mm, best_iteration, total_seconds, init_seconds);
  if (repairs_tried > 0) absl::StrAppendFormat(&report, ", %d of %d repairs kept", repairs_kept, repairs_tried);
  return report;
}

struct MotionCompleter::State {
  const model::MotionPriorRuntime* runtime = nullptr;
  model::MotionPrior network = nullptr;
  std::optional<LoadedInitEncoder> init;
};

MotionCompleter::MotionCompleter(std::unique_ptr<State> state) : state_(std::move(state)) {}
MotionCompleter::~MotionCompleter() = default;

bool MotionCompleter::has_init_encoder() const { return state_->init.has_value(); }

absl::StatusOr<std::unique_ptr<MotionCompleter>> MotionCompleter::Load(const model::MotionPriorRuntime* runtime,
                                                                      const std::string& init_encoder_path) {
  if (runtime == nullptr) return absl::InvalidArgumentError("MotionCompleter: no prior");
  auto state = std::make_unique<State>();
  state->runtime = runtime;
  state->network = runtime->checkpoint().model;
  if (!init_encoder_path.empty()) {
    MP_ASSIGN_OR_RETURN(LoadedInitEncoder init, LoadInitEncoder(init_encoder_path, &runtime->metadata()));
    state->init = std::move(init);
  }
  return std::unique_ptr<MotionCompleter>(new MotionCompleter(std::move(state)));
}

absl::StatusOr<CompletionResult> MotionCompleter::Complete(const PointCloudSequence& clouds,
                                                           const CompletionOptions& options,
                                                           const CompletionLimits& limits) const {
  MP_RETURN_IF_ERROR(ValidatePointClouds(clouds, limits));
  MP_RETURN_IF_ERROR(options.Validate());
  if (options.initial) {
    if (absl::Status s = state_->runtime->ValidateLatents(*options.initial); !s.ok()) {
      return absl::Status(s.code(), absl::StrCat("initial.", s.message()));
    }
  }
  if (options.plausibility_weight > 0 && !state_->runtime->has_sequence_prior()) {
    return absl::FailedPreconditionError(
        "plausibility_weight: comparing the fits by their likelihood needs the learned sequence prior; none is loaded");
  }
  const double duration = clouds.timestamps.back() - clouds.timestamps.front();
  if (options.repair_passes == 0 || !options.CanRepair(duration)) return FitOnce(clouds, options, limits);

  // The fit and its repairs are one progress bar. Each fit counts its own
  // iterations from 1; a count that starts again is the next stage (the
  // first fit, then per pass the stretch's completion and the refit), whose
  // iterations continue the bar, which ends where the stages still planned do.
  const Clock::time_point start = Clock::now();
  CompletionOptions stage = options;
  stage.repair_passes = 0;
  CompletionOptions stretch_plan = stage;
  stretch_plan.initial.reset();
  const int64_t per_pass = stretch_plan.PlannedIterations(duration) + options.max_iterations;
  int64_t done = 0, stage_done = 0, stage_index = 0;
  int64_t bar = 0;  // the bar's last iteration: where a cancelled repair says it stopped
  stage.progress = [&](const CompletionProgress& p) {
    if (p.iteration <= stage_done) done += std::exchange(stage_done, 0), ++stage_index;
    stage_done = p.iteration;
    bar = done + p.iteration;
    if (options.progress) {
      // Stage 0: the first fit; 2k + 1 and 2k + 2: pass k's stretch and refit.
      const int64_t pass = (stage_index - 1) / 2, passes_after = options.repair_passes - pass - 1;
      const int64_t planned_after = stage_index == 0       ? options.repair_passes * per_pass
                                    : stage_index % 2 == 1 ? options.max_iterations + passes_after * per_pass
                                                           : passes_after * per_pass;
      CompletionProgress q = p;
      q.iteration = bar;
      q.max_iterations = done + p.max_iterations + planned_after;
      q.elapsed_seconds = SecondsSince(start);
      q.eta_seconds = q.elapsed_seconds / q.iteration * (q.max_iterations - q.iteration);
      options.progress(q);
    }
  };
  MP_ASSIGN_OR_RETURN(CompletionResult result, FitOnce(clouds, stage, limits));
  const auto score = [&](const CompletionSummary& s) {
    return s.final_chamfer_mm + options.plausibility_weight * s.latent_nll;
  };
  for (int64_t pass = 0; pass < options.repair_passes; ++pass) {
    absl::StatusOr<std::optional<CompletionResult>> attempt = RepairWorstStretch(clouds, stage, limits, result);
    if (absl::IsCancelled(attempt.status())) {  // its stages count from 1: say where on the bar it stopped
      return absl::CancelledError(absl::StrCat("completion cancelled at iteration ", bar + 1, " (segment repair ",
                                               pass + 1, " of ", options.repair_passes, ")"));
    }
    MP_RETURN_IF_ERROR(attempt.status());
    std::optional<CompletionResult>& repaired = *attempt;
    if (!repaired) break;
    ++result.summary.repairs_tried;
    if (!(score(repaired->summary) < score(result.summary))) break;
    // The repaired fit, reported from the first fit's start.
    repaired->summary.initial_chamfer_mm = result.summary.initial_chamfer_mm;
    repaired->summary.starts_tried = result.summary.starts_tried;
    repaired->summary.init_seconds = result.summary.init_seconds;
    repaired->summary.repairs_tried = result.summary.repairs_tried;
    repaired->summary.repairs_kept = result.summary.repairs_kept + 1;
    result = *std::move(repaired);
  }
  result.summary.total_seconds = SecondsSince(start);
  return result;
}

absl::StatusOr<std::optional<CompletionResult>> MotionCompleter::RepairWorstStretch(
    const PointCloudSequence& clouds, const CompletionOptions& options, const CompletionLimits& limits,
    const CompletionResult& fitted) const {
  return CatchTorchErrors("Complete (segment repair)", [&]() -> absl::StatusOr<std::optional<CompletionResult>> {
    const model::MotionPriorRuntime& runtime = *state_->runtime;
    // Where the fit is worst: its Chamfer to each cloud.
    const std::vector<double>& per_cloud = fitted.summary.per_cloud_chamfer_mm;
    if (per_cloud.size() != clouds.timestamps.size()) {
      return absl::InternalError(absl::StrCat("segment repair: ", per_cloud.size(), " per-cloud Chamfer values for ",
                                              clouds.timestamps.size(), " clouds"));
    }
    MP_ASSIGN_OR_RETURN(const TimeSpan worst, WorstWindow(clouds.timestamps, torch::tensor(per_cloud, torch::kDouble),
                                                          options.repair_window_seconds));

    // That stretch's clouds with their margins, completed on their own.
    PointCloudSequence stretch;
    for (size_t f = 0; f < clouds.timestamps.size(); ++f) {
      const double t = clouds.timestamps[f];
      if (t >= worst.begin - options.repair_margin_seconds && t <= worst.end + options.repair_margin_seconds) {
        stretch.points.push_back(clouds.points[f]);
        stretch.timestamps.push_back(t);
      }
    }
    if (stretch.timestamps.size() < 2 || stretch.timestamps.size() == clouds.timestamps.size()) {
      return std::optional<CompletionResult>();
    }
    CompletionOptions stretch_options = options;
    stretch_options.initial.reset();
    MP_ASSIGN_OR_RETURN(const CompletionResult local, FitOnce(stretch, stretch_options, limits));

    // The fit's motion with the stretch replaced, encoded: the next start.
    const at::Tensor dense = DenseTimestamps(clouds.timestamps.front(), clouds.timestamps.back(), kRepairFps);
    const at::Tensor inside = IndicesInside(dense, worst);
    if (inside.numel() == 0) return std::optional<CompletionResult>();  // a stretch between two dense frames
    const int64_t first = inside[0].item<int64_t>();
    MP_ASSIGN_OR_RETURN(const model::DecodedMotion base, runtime.Decode(fitted.latents, dense));
    MP_ASSIGN_OR_RETURN(const model::DecodedMotion patch,
                        runtime.Decode(local.latents, dense.narrow(0, first, inside.numel())));
    MP_ASSIGN_OR_RETURN(const motion::BodyMotion spliced, SpliceFrames(base.motion, patch.motion, first));
    CompletionOptions refit = options;
    MP_ASSIGN_OR_RETURN(refit.initial, runtime.Encode(spliced));
    MP_ASSIGN_OR_RETURN(CompletionResult repaired, FitOnce(clouds, refit, limits));
    return std::optional<CompletionResult>(std::move(repaired));
  });
}

absl::StatusOr<CompletionResult> MotionCompleter::FitOnce(const PointCloudSequence& clouds,
                                                          const CompletionOptions& options,
                                                          const CompletionLimits& limits) const {
  MP_ASSIGN_OR_RETURN(geometry::PointCloudChamfer chamfer, geometry::PointCloudChamfer::Create(clouds.points));

  return CatchTorchErrors("Complete", [&]() -> absl::StatusOr<CompletionResult> {
    const Clock::time_point start = Clock::now();
    const body::BodyModel& body = state_->runtime->body_model();
    CompletionFit fit(state_->network, body, clouds, options, start);
    MP_ASSIGN_OR_RETURN(std::unique_ptr<FitTargets> targets, fit.MakeTargets(clouds, chamfer));

    LoadedInitEncoder* init = state_->init ? &*state_->init : nullptr;
    std::vector<FitVariables> candidates = CandidateStarts(clouds, options, init, state_->network->options);
    std::vector<double> candidate_chamfer;
    {
      torch::NoGradGuard no_grad;
      for (const FitVariables& candidate : candidates) {
        candidate_chamfer.push_back(fit.ChamferMm(candidate, targets->coarse).mean().item<double>());
      }
    }

    // The start: the candidate with the lowest Chamfer, or, with `starts` > 1,
    // the best after `start_iterations` steps from each of the `starts` best
    // candidates of distinct facings. Front and back fit sparse clouds almost
    // equally well before any fitting (43 % of the output frames faced the
    // wrong way when the start was chosen by its Chamfer alone); a few steps
    // separate them.
    std::vector<int64_t> starts = DistinctFacingStarts(candidates, candidate_chamfer, options.starts);
    std::optional<int64_t> per_frame_finalist;
    if (options.per_frame_start && !options.initial) {
      // The fitted poses' encoding: one more start, whatever its facing.
      PerFrameFitOptions fit_options = *options.per_frame_start;
      fit_options.cancelled = options.cancelled;
      MP_ASSIGN_OR_RETURN(PerFrameFitResult fitted,
                          FitPerFrame(body, options.per_frame_finalist ? clouds : targets->coarse_clouds,
                                      fit_options, limits));
      MP_ASSIGN_OR_RETURN(const model::Latents encoded, state_->runtime->Encode(fitted.motion));
      candidates.push_back(StartAt(encoded));
      const int64_t k = static_cast<int64_t>(candidates.size()) - 1;
      if (options.per_frame_finalist) {
        per_frame_finalist = k;
      } else {
        starts.push_back(k);
      }
    }
    // Each start's short fit, ranked by its loss; with one start or no
    // steps, the candidates' own ranking.
    struct Finalist {
      double loss;
      int64_t candidate;
      FitVariables from;
    };
    std::vector<Finalist> ranked;
    if (starts.size() > 1 && options.start_iterations > 0) {
      for (int64_t k : starts) {
        MP_ASSIGN_OR_RETURN(FitRun run,
                            fit.RunAdam(candidates[k], candidates[k].z, options.start_iterations, false,
                                        targets->coarse));
        ranked.push_back({run.best_loss, k, run.best});
      }
      std::stable_sort(ranked.begin(), ranked.end(),
                       [](const Finalist& a, const Finalist& b) { return a.loss < b.loss; });
    } else {
      for (int64_t k : starts) ranked.push_back({0.0, k, candidates[k]});
    }
    ranked.resize(std::min<size_t>(ranked.size(), static_cast<size_t>(options.finalists)));
    if (per_frame_finalist) ranked.push_back({0.0, *per_frame_finalist, candidates[*per_frame_finalist]});
    CompletionResult result;
    result.summary.starts_tried = static_cast<int64_t>(starts.size()) + (per_frame_finalist ? 1 : 0);
    result.summary.init_seconds = SecondsSince(start);

    std::optional<FitRun> best_run;
    double best_score = 0.0, best_nll = 0.0;
    int64_t chosen = ranked.front().candidate;
    int64_t iterations_done = 0;
    for (size_t i = 0; i < ranked.size(); ++i) {
      const Finalist& finalist = ranked[i];
      // Finalists converge early or not: the bar's end moves to what is left.
      fit.SetProgressSpan(iterations_done,
                          iterations_done + options.max_iterations * static_cast<int64_t>(ranked.size() - i));
      MP_ASSIGN_OR_RETURN(FitRun run, fit.RunAdam(finalist.from, candidates[finalist.candidate].z,
                                                  options.max_iterations, true, targets->full));
      iterations_done += run.iterations;
      // By the fit to the clouds (each finalist's prior term pulls towards its
      // own start, so the losses do not compare), and by how plausible the
      // fitted codes are when asked.
      double nll = 0.0;
      if (options.plausibility_weight > 0) {
        MP_ASSIGN_OR_RETURN(nll, state_->runtime->LatentNegativeLogLikelihood(
                                     LatentsOf(run.best, fit.t0(), fit.duration())));
      }
      const double score = run.best_chamfer + options.plausibility_weight * nll;
      if (!best_run || score < best_score) {
        best_run = std::move(run);
        best_score = score;
        best_nll = nll;
        chosen = finalist.candidate;
      }
    }
    const FitRun& run = *best_run;
    result.summary.iterations = run.iterations;
    result.summary.best_iteration = run.best_iteration;
    result.summary.termination = run.converged ? TerminationType::kConverged : TerminationType::kMaxIterations;
    {
      torch::NoGradGuard no_grad;
      result.summary.initial_chamfer_mm = fit.ChamferMm(candidates[chosen], targets->full).mean().item<double>();
    }
    result.summary.final_chamfer_mm = run.best_chamfer;
    const torch::Tensor per_cloud = run.best_per_cloud.to(torch::kDouble).contiguous();
    result.summary.per_cloud_chamfer_mm.assign(per_cloud.data_ptr<double>(),
                                               per_cloud.data_ptr<double>() + per_cloud.numel());
    result.summary.latent_nll = best_nll;
    result.latents = LatentsOf(run.best, fit.t0(), fit.duration());
    result.summary.total_seconds = SecondsSince(start);
    return result;
  });
}

}  // namespace motionprior::completion
