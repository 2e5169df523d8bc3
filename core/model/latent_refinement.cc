#include "core/model/latent_refinement.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/model/losses.h"
#include "core/model/motion_prior.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::model {

absl::Status RefinementOptions::Validate() const {
  if (max_iterations < 0) return absl::InvalidArgumentError(absl::StrCat("max_iterations must be >= 0, got ", max_iterations));
  if (!(max_milliseconds >= 0) || !std::isfinite(max_milliseconds)) {
    return absl::InvalidArgumentError(absl::StrCat("max_milliseconds must be >= 0, got ", max_milliseconds));
  }
  if (patience < 0) return absl::InvalidArgumentError(absl::StrCat("patience must be >= 0, got ", patience));
  if (!(tolerance >= 0 && tolerance < 1)) {
    return absl::InvalidArgumentError(absl::StrCat("tolerance must be in [0, 1), got ", tolerance));
  }
  if (!(negligible_blend_weight >= 0 && negligible_blend_weight < 0.1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("negligible_blend_weight must be in [0, 0.1), got ", negligible_blend_weight));
  }
  if (!(learning_rate > 0) || !std::isfinite(learning_rate)) {
    return absl::InvalidArgumentError(absl::StrCat("learning_rate must be positive, got ", learning_rate));
  }
  for (const auto& [value, name] : {std::pair{translation_weight, "translation_weight"},
                                    std::pair{joints_3d_weight, "joints_3d_weight"},
                                    std::pair{prior_weight, "prior_weight"}}) {
    if (!(value >= 0) || !std::isfinite(value)) {
      return absl::InvalidArgumentError(absl::StrCat(name, " must be >= 0, got ", value));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<at::Tensor> RefineLatents(MotionPriorImpl& prior, const MotionBatch& batch, const at::Tensor& z0,
                                         const RefinementOptions& options, const body::BodyModel* body,
                                         RefinementSummary* summary) {
  MP_RETURN_IF_ERROR(options.Validate());
  RefinementSummary local;
  RefinementSummary& s = summary != nullptr ? *summary : local;
  s = RefinementSummary();
  return CatchTorchErrors("RefineLatents", [&]() -> absl::StatusOr<at::Tensor> {
    torch::AutoGradMode enable_grad(true);  // Callers may hold a NoGradGuard.
    const auto start = std::chrono::steady_clock::now();
    auto elapsed_ms = [&] {
      return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    };
    const torch::Tensor valid = batch.valid();
    const torch::Tensor frame_count = valid.sum().clamp_min(1.0);
    const bool use_joints = body != nullptr && options.joints_3d_weight > 0;
    torch::Tensor truth_joints;
    if (use_joints) {
      torch::NoGradGuard no_grad;
      truth_joints = BodyJoints(*body, batch.betas, batch.rotations, batch.translation);
    }
    auto loss_of = [&](const torch::Tensor& z) {
      // Training's sparse pairs: the same loss to 1e-3, ~0.4x the decoder's work.
      const DecoderOutput decoded =
          prior.Decode(z, batch.betas, batch.duration, batch.tau, options.negligible_blend_weight);
      torch::Tensor per_frame = (decoded.rotations - batch.rotations).square().sum({-1, -2}) +
                                options.translation_weight * (decoded.translation - batch.translation).square().sum(-1);
      if (use_joints) {
        const torch::Tensor joints = BodyJoints(*body, batch.betas, decoded.rotations, decoded.translation);
        per_frame = per_frame + options.joints_3d_weight * (joints - truth_joints).square().sum({-1, -2});
      }
      return (per_frame * valid).sum() / frame_count +
             options.prior_weight * 0.5 * z.square().sum(-1).mean();
    };

    torch::Tensor z = z0.detach().clone().set_requires_grad(true);
    torch::Tensor best = z0.detach().clone();
    {
      torch::NoGradGuard no_grad;
      s.initial_loss = loss_of(best).item<double>();
    }
    double best_loss = s.initial_loss, previous = s.initial_loss;
    // Keeps z as the best iterate when `value` (L at z) beats it.
    auto keep_if_best = [&](double value) {
      if (value >= best_loss) return;
      best_loss = value;
      best = z.detach().clone();
      s.best_iteration = s.iterations;
    };
    int64_t stalled = 0;
    if (options.max_iterations == 0) {
      s.stop_reason = "no budget";
    } else {
      torch::optim::Adam adam({z}, torch::optim::AdamOptions(options.learning_rate));
      s.stop_reason = "iterations";
      // A step that would end past the time budget is not begun: the longest
      // step so far is the guess of the next one's length (a loaded machine's
      // steps are long, and a deadline-derived budget must still be met).
      double longest_step_ms = 0.0;
      while (s.iterations < options.max_iterations) {
        const double step_start_ms = elapsed_ms();
        if (options.max_milliseconds > 0 && step_start_ms + longest_step_ms >= options.max_milliseconds) {
          s.stop_reason = "time";
          break;
        }
        const torch::Tensor loss = loss_of(z);
        const double value = loss.item<double>();
        keep_if_best(value);  // L at the current z, before this step.
        if (options.patience > 0) {
          stalled = value > previous * (1.0 - options.tolerance) ? stalled + 1 : 0;
          previous = std::min(previous, value);
          if (stalled >= options.patience) {
            s.stop_reason = "converged";
            break;
          }
        }
        // Gradients of z alone: the network's parameters get none, so a
        // serving model shared by concurrent requests is never written to.
        z.mutable_grad() = torch::autograd::grad({loss}, {z})[0];
        adam.step();
        ++s.iterations;
        longest_step_ms = std::max(longest_step_ms, elapsed_ms() - step_start_ms);
      }
      if (s.stop_reason != "converged") {
        // The last step's result has not been scored yet.
        torch::NoGradGuard no_grad;
        keep_if_best(loss_of(z.detach()).item<double>());
      }
    }
    s.final_loss = best_loss;
    s.milliseconds = elapsed_ms();
    return best;
  });
}

}  // namespace motionprior::model
