#include "core/completion/per_frame_fit.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/chamfer.h"
#include "core/geometry/rotations.h"
#include "core/model/motion_batch.h"
#include "core/motion/resample.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::completion {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// The 6D value of the identity rotation: columns (1, 0, 0) and (0, 1, 0).
torch::Tensor RestSixD() { return torch::tensor({1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f}); }

// 6D of rotations by `yaw` [N] radians about +Y: R_y = [[c, 0, s], [0, 1, 0], [-s, 0, c]].
torch::Tensor YawSixD(const torch::Tensor& yaw) {
  const torch::Tensor c = torch::cos(yaw), s = torch::sin(yaw), zero = torch::zeros_like(yaw);
  return torch::stack({c, zero, -s, zero, zero + 1, zero}, -1);
}

// Mesh vertices [N, V, 3] of N bodies with rotations [N, 20, 6], displacement
// [N, 3] and one shape `betas` [S'] (S' may be 0).
torch::Tensor PoseVertices(const body::BodyModel& body, const torch::Tensor& rotations, const torch::Tensor& gamma,
                           const torch::Tensor& betas) {
  const torch::Tensor local = motion::ModelledToSmplRotations(rotations).unsqueeze(0);  // [1, N, 24, 3, 3]
  return body.Forward(betas.unsqueeze(0), local, gamma.unsqueeze(0)).vertices[0];
}

// The per-frame pose regularizer -> [N]: w_pose sum_{j >= 1} |theta_j - I_6D|^2
// + w_prior E_prior(theta).
torch::Tensor PosePenalty(const PerFrameFitOptions& options, const torch::Tensor& rotations) {
  torch::Tensor penalty =
      options.pose_weight * (rotations.narrow(1, 1, rotations.size(1) - 1) - RestSixD()).pow(2).sum({1, 2});
  if (options.pose_prior.defined() && options.pose_prior_weight > 0) {
    penalty = penalty + options.pose_prior_weight * options.pose_prior.Energy(rotations);
  }
  return penalty;
}

struct FitState {
  torch::Tensor rotations;  // [F, 20, 6]
  torch::Tensor gamma;      // [F, 3]
};

// Elapsed time and step counts shared by the two stages, for progress and ETA.
struct ProgressClock {
  Clock::time_point start;
  int64_t steps_done = 0;
  int64_t steps_total = 0;
};

void Report(const PerFrameFitOptions& options, ProgressClock* clock, PerFrameFitProgress::Stage stage,
            int64_t iteration, int64_t max_iterations, double loss, double chamfer_m) {
  ++clock->steps_done;
  if (!options.progress) return;
  PerFrameFitProgress p;
  p.stage = stage;
  p.iteration = iteration;
  p.max_iterations = max_iterations;
  p.loss = loss;
  p.chamfer_mm = chamfer_m * 1000.0;
  p.elapsed_seconds = SecondsSince(clock->start);
  p.eta_seconds = p.elapsed_seconds / clock->steps_done * (clock->steps_total - clock->steps_done);
  options.progress(p);
}

absl::Status Cancelled(const PerFrameFitOptions& options, absl::string_view where) {
  if (options.cancelled && options.cancelled()) {
    return absl::CancelledError(absl::StrCat("FitPerFrame: cancelled during the ", where));
  }
  return absl::OkStatus();
}

// Starting poses: every frame once per candidate yaw (row f * K + k), root at
// the cloud's centroid, all other joints at rest.
FitState InitialCandidates(const body::BodyModel& body, const PointCloudSequence& clouds, int64_t candidates) {
  const int64_t frames = static_cast<int64_t>(clouds.points.size());
  const torch::Tensor v_template = body.data().v_template.to(torch::kFloat);
  const torch::Tensor pelvis = body.RestJoints(v_template)[0];          // [3]
  const torch::Tensor rest_offset = v_template.mean(0) - pelvis;        // mesh centroid relative to the pelvis
  std::vector<torch::Tensor> centroids;
  for (const at::Tensor& p : clouds.points) centroids.push_back(p.to(torch::kFloat).mean(0));
  const torch::Tensor centroid = torch::stack(centroids).repeat_interleave(candidates, 0);  // [F K, 3]
  const torch::Tensor yaw =
      (torch::arange(candidates, torch::kFloat) * (2.0 * M_PI / candidates)).repeat({frames});  // [F K]
  const torch::Tensor root = YawSixD(yaw);
  FitState state;
  state.rotations = RestSixD().expand({frames * candidates, body::kNumModelledJoints, 6}).clone();
  state.rotations.select(1, 0).copy_(root);
  // The root rotates the mesh about the pelvis: centroid = R (c_rest - J0) + J0 + gamma.
  const torch::Tensor turned_offset = torch::matmul(geometry::SixDToMatrix(root), rest_offset.unsqueeze(-1)).squeeze(-1);
  state.gamma = centroid - pelvis - turned_offset;
  return state;
}

// The candidate per frame minimizing sum_f cost[f, k_f] + w * sum_f (1 - cos(heading[f, k_f] - heading[f-1, k_(f-1)]))
// (dynamic programming over the [F, K] candidates): the Chamfer of a body
// turned by 180 degrees is often as low as the right one's, and frames chosen
// independently then flip back and forth, which interpolation turns into
// spins. A real turn between frames costs little (30 degrees: 0.13 w).
std::vector<int64_t> ChooseHeadingPath(const torch::Tensor& cost, const torch::Tensor& heading, double weight) {
  const int64_t frames = cost.size(0), k = cost.size(1);
  auto c = cost.accessor<double, 2>();
  auto h = heading.accessor<double, 2>();
  std::vector<std::vector<double>> total(frames, std::vector<double>(k));
  std::vector<std::vector<int64_t>> from(frames, std::vector<int64_t>(k, 0));
  for (int64_t j = 0; j < k; ++j) total[0][j] = c[0][j];
  for (int64_t f = 1; f < frames; ++f) {
    for (int64_t j = 0; j < k; ++j) {
      double best = std::numeric_limits<double>::infinity();
      for (int64_t i = 0; i < k; ++i) {
        const double value = total[f - 1][i] + weight * (1.0 - std::cos(h[f][j] - h[f - 1][i]));
        if (value < best) best = value, from[f][j] = i;
      }
      total[f][j] = best + c[f][j];
    }
  }
  std::vector<int64_t> path(frames);
  path[frames - 1] = std::min_element(total[frames - 1].begin(), total[frames - 1].end()) - total[frames - 1].begin();
  for (int64_t f = frames - 1; f > 0; --f) path[f - 1] = from[f][path[f]];
  return path;
}

// Stage 1: optimize every (frame, yaw) candidate on a vertex subset, then
// keep one per frame (ChooseHeadingPath).
absl::StatusOr<FitState> SearchHeadings(const body::BodyModel& body, const PointCloudSequence& clouds,
                                        const PerFrameFitOptions& options, ProgressClock* clock,
                                        PerFrameFitSummary* summary) {
  const int64_t frames = static_cast<int64_t>(clouds.points.size());
  const int64_t k = options.heading_candidates;
  FitState state = InitialCandidates(body, clouds, k);
  if (k == 1) return state;
  std::vector<at::Tensor> repeated;
  for (const at::Tensor& p : clouds.points) {
    // Clouds are unordered, so an even stride through the rows is a fair subset.
    const int64_t stride = (p.size(0) + options.search_max_points - 1) / options.search_max_points;
    repeated.insert(repeated.end(), k, stride > 1 ? p.slice(0, 0, p.size(0), stride).contiguous() : p);
  }
  MP_ASSIGN_OR_RETURN(geometry::PointCloudChamfer chamfer, geometry::PointCloudChamfer::Create(repeated));
  const torch::Tensor subset = torch::arange(0, body.num_vertices(), options.search_vertex_stride, torch::kLong);
  const torch::Tensor no_betas = torch::zeros({0});
  auto objective = [&](torch::Tensor* chamfer_per_frame) {
    const torch::Tensor vertices = PoseVertices(body, state.rotations, state.gamma, no_betas).index_select(1, subset);
    *chamfer_per_frame = chamfer.Distance(vertices);
    return *chamfer_per_frame + PosePenalty(options, state.rotations);  // [F K]
  };
  state.rotations.requires_grad_(true);
  state.gamma.requires_grad_(true);
  torch::optim::Adam adam({state.rotations, state.gamma}, torch::optim::AdamOptions(options.learning_rate));
  for (int64_t it = 1; it <= options.search_iterations; ++it) {
    MP_RETURN_IF_ERROR(Cancelled(options, "heading search"));
    adam.zero_grad();
    torch::Tensor per_chamfer;
    // Summed, not averaged: the candidates are independent problems and Adam's
    // steps do not depend on the scale.
    const torch::Tensor loss = objective(&per_chamfer).sum();
    loss.backward();
    adam.step();
    Report(options, clock, PerFrameFitProgress::Stage::kHeadingSearch, it, options.search_iterations,
           loss.item<double>(), per_chamfer.mean().item<double>());
  }
  torch::NoGradGuard no_grad;
  torch::Tensor per_chamfer;
  const torch::Tensor cost = objective(&per_chamfer).reshape({frames, k}).to(torch::kDouble).contiguous();
  const torch::Tensor heading =
      model::RootHeading(state.rotations.select(1, 0)).reshape({frames, k}).to(torch::kDouble).contiguous();
  const std::vector<int64_t> best = ChooseHeadingPath(cost, heading, options.heading_continuity_weight);
  std::vector<int64_t> rows(frames);
  summary->chosen_heading_rad.clear();
  for (int64_t f = 0; f < frames; ++f) {
    rows[f] = f * k + best[f];
    summary->chosen_heading_rad.push_back(heading[f][best[f]].item<double>());
  }
  summary->search_iterations = options.search_iterations;
  const torch::Tensor index = torch::tensor(rows, torch::kLong);
  return FitState{state.rotations.detach().index_select(0, index), state.gamma.detach().index_select(0, index)};
}

// Stage 2: all frames together, full mesh, shared beta.
absl::Status FitAllFrames(const body::BodyModel& body, const PointCloudSequence& clouds,
                          const PerFrameFitOptions& options, ProgressClock* clock, FitState* state,
                          torch::Tensor* betas, PerFrameFitSummary* summary) {
  MP_ASSIGN_OR_RETURN(geometry::PointCloudChamfer chamfer, geometry::PointCloudChamfer::Create(clouds.points));
  const int64_t frames = static_cast<int64_t>(clouds.points.size());
  auto objective = [&](torch::Tensor* chamfer_per_frame) {
    *chamfer_per_frame = chamfer.Distance(PoseVertices(body, state->rotations, state->gamma, *betas));
    torch::Tensor loss = (*chamfer_per_frame + PosePenalty(options, state->rotations)).mean();
    if (options.smoothness_weight > 0 && frames > 1) {
      const torch::Tensor step =
          state->rotations.narrow(0, 1, frames - 1) - state->rotations.narrow(0, 0, frames - 1);
      loss = loss + options.smoothness_weight * step.pow(2).sum({1, 2}).sum() / frames;
    }
    if (betas->numel() > 0) loss = loss + options.betas_weight * betas->pow(2).sum();
    return loss;
  };
  {
    torch::NoGradGuard no_grad;
    torch::Tensor per_chamfer;
    objective(&per_chamfer);
    summary->search_chamfer_mm = per_chamfer.mean().item<double>() * 1000.0;
  }
  std::vector<torch::Tensor> parameters = {state->rotations.requires_grad_(true), state->gamma.requires_grad_(true)};
  if (options.optimize_betas && betas->numel() > 0) parameters.push_back(betas->requires_grad_(true));
  std::unique_ptr<torch::optim::Optimizer> optimizer;
  if (options.solver == PerFrameFitOptions::Solver::kAdam) {
    optimizer = std::make_unique<torch::optim::Adam>(parameters, torch::optim::AdamOptions(options.learning_rate));
  } else {
    optimizer = std::make_unique<torch::optim::LBFGS>(
        parameters, torch::optim::LBFGSOptions(1.0).max_iter(1).history_size(10).line_search_fn("strong_wolfe"));
  }
  for (int64_t it = 1; it <= options.iterations; ++it) {
    MP_RETURN_IF_ERROR(Cancelled(options, "fit"));
    torch::Tensor per_chamfer, last_loss;
    auto closure = [&]() -> torch::Tensor {
      optimizer->zero_grad();
      last_loss = objective(&per_chamfer);
      last_loss.backward();
      return last_loss;
    };
    if (options.solver == PerFrameFitOptions::Solver::kAdam) {
      // Linear decay to 10% of the rate: the last steps settle instead of
      // jittering between nearest-neighbour assignments.
      auto& group = optimizer->param_groups()[0];
      static_cast<torch::optim::AdamOptions&>(group.options())
          .lr(options.learning_rate * (1.0 - 0.9 * (it - 1.0) / std::max<int64_t>(1, options.iterations - 1)));
      closure();
      optimizer->step();
    } else {
      optimizer->step(closure);
    }
    Report(options, clock, PerFrameFitProgress::Stage::kFit, it, options.iterations, last_loss.item<double>(),
           per_chamfer.mean().item<double>());
  }
  torch::NoGradGuard no_grad;
  torch::Tensor per_chamfer;
  objective(&per_chamfer);
  summary->iterations = options.iterations;
  summary->final_chamfer_mm = per_chamfer.mean().item<double>() * 1000.0;
  const torch::Tensor per_mm = (per_chamfer.to(torch::kDouble) * 1000.0).contiguous();
  summary->per_frame_chamfer_mm.assign(per_mm.data_ptr<double>(), per_mm.data_ptr<double>() + frames);
  state->rotations = state->rotations.detach();
  state->gamma = state->gamma.detach();
  *betas = betas->detach();
  return absl::OkStatus();
}

}  // namespace

absl::Status PerFrameFitOptions::Validate() const {
  if (iterations < 1) return absl::InvalidArgumentError("PerFrameFitOptions.iterations must be >= 1");
  if (!(learning_rate > 0) || !std::isfinite(learning_rate)) {
    return absl::InvalidArgumentError("PerFrameFitOptions.learning_rate must be positive and finite");
  }
  if (heading_candidates < 1 || heading_candidates > 72) {
    return absl::InvalidArgumentError("PerFrameFitOptions.heading_candidates must be in [1, 72]");
  }
  if (search_iterations < 0) return absl::InvalidArgumentError("PerFrameFitOptions.search_iterations must be >= 0");
  if (!(heading_continuity_weight >= 0) || !std::isfinite(heading_continuity_weight)) {
    return absl::InvalidArgumentError("PerFrameFitOptions.heading_continuity_weight must be >= 0 and finite");
  }
  if (search_max_points < 1) return absl::InvalidArgumentError("PerFrameFitOptions.search_max_points must be >= 1");
  if (search_vertex_stride < 1) {
    return absl::InvalidArgumentError("PerFrameFitOptions.search_vertex_stride must be >= 1");
  }
  for (const auto& [value, name] : {std::pair{pose_weight, "pose_weight"},
                                    std::pair{smoothness_weight, "smoothness_weight"},
                                    std::pair{betas_weight, "betas_weight"},
                                    std::pair{pose_prior_weight, "pose_prior_weight"}}) {
    if (!(value >= 0) || !std::isfinite(value)) {
      return absl::InvalidArgumentError(absl::StrCat("PerFrameFitOptions.", name, " must be >= 0 and finite"));
    }
  }
  if (num_betas < 0) return absl::InvalidArgumentError("PerFrameFitOptions.num_betas must be >= 0");
  return absl::OkStatus();
}

std::string PerFrameFitSummary::BriefReport() const {
  return absl::StrFormat("per-frame fit: %d frames, Chamfer %.2f mm after the heading search, %.2f mm after %d "
                         "iterations (search %.2f s, fit %.2f s)",
                         per_frame_chamfer_mm.size(), search_chamfer_mm, final_chamfer_mm, iterations,
                         search_seconds, fit_seconds);
}

absl::StatusOr<PerFrameFitResult> FitPerFrame(const body::BodyModel& body, const PointCloudSequence& clouds,
                                              const PerFrameFitOptions& options, const CompletionLimits& limits) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(ValidatePointClouds(clouds, limits));
  return CatchTorchErrors("FitPerFrame", [&]() -> absl::StatusOr<PerFrameFitResult> {
    ProgressClock clock;
    clock.start = Clock::now();
    clock.steps_total = (options.heading_candidates > 1 ? options.search_iterations : 0) + options.iterations;
    PerFrameFitResult result;
    PerFrameFitSummary& summary = result.summary;
    MP_ASSIGN_OR_RETURN(FitState state, SearchHeadings(body, clouds, options, &clock, &summary));
    if (summary.chosen_heading_rad.empty()) summary.chosen_heading_rad.assign(clouds.points.size(), 0.0);
    summary.search_seconds = SecondsSince(clock.start);
    const auto fit_start = Clock::now();
    torch::Tensor betas = torch::zeros({std::min(options.num_betas, body.num_betas())});
    MP_RETURN_IF_ERROR(FitAllFrames(body, clouds, options, &clock, &state, &betas, &summary));
    summary.fit_seconds = SecondsSince(fit_start);
    summary.total_seconds = SecondsSince(clock.start);

    motion::BodyMotion& out = result.motion;
    out.rotations = geometry::MatrixToSixD(geometry::SixDToMatrix(state.rotations)).contiguous();
    out.translation = state.gamma.contiguous();
    out.betas = torch::zeros({body.num_betas()});
    out.betas.narrow(0, 0, betas.size(0)).copy_(betas);
    out.timestamps = torch::tensor(clouds.timestamps, torch::kDouble).to(torch::kFloat);
    out.fps = 0.0;
    out.name = "per_frame_fit";
    return result;
  });
}

absl::StatusOr<PerFrameFitResult> CompletePerFrame(const body::BodyModel& body, const PointCloudSequence& clouds,
                                                   const at::Tensor& timestamps, const PerFrameFitOptions& options,
                                                   const CompletionLimits& limits) {
  MP_ASSIGN_OR_RETURN(PerFrameFitResult fit, FitPerFrame(body, clouds, options, limits));
  MP_ASSIGN_OR_RETURN(fit.motion, motion::ResampleAt(fit.motion, timestamps));
  return fit;
}

}  // namespace motionprior::completion
