#include "server/completion_runner.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>

#include <cstring>

#include "absl/strings/str_format.h"

#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"
#include "server/convert.h"

namespace motionprior::server {
namespace {

absl::StatusOr<completion::PointCloudSequence> CloudsFromProto(const v1::CompleteRequest& request) {
  return CatchTorchErrors("completion input", [&]() -> absl::StatusOr<completion::PointCloudSequence> {
    completion::PointCloudSequence clouds;
    for (const v1::PointCloudFrame& frame : request.frames()) {
      const int64_t count = frame.points_m().values_size() / 3;
      at::Tensor points = at::empty({count, 3}, at::kFloat);
      std::memcpy(points.data_ptr<float>(), frame.points_m().values().data(), count * 3 * sizeof(float));
      clouds.points.push_back(std::move(points));
      clouds.timestamps.push_back(frame.timestamp_s());
    }
    return clouds;
  });
}

void SummaryToProto(const completion::CompletionSummary& summary, bool used_init_encoder,
                    v1::CompletionSummary* out) {
  out->set_termination(summary.termination == completion::TerminationType::kConverged ? "converged"
                                                                                       : "max_iterations");
  out->set_iterations(summary.iterations);
  out->set_initial_chamfer_mm(summary.initial_chamfer_mm);
  out->set_final_chamfer_mm(summary.final_chamfer_mm);
  out->set_init_s(summary.init_seconds);
  out->set_run_s(summary.total_seconds);
  out->set_used_init_encoder(used_init_encoder);
  out->set_best_iteration(summary.best_iteration);
  out->set_starts_tried(summary.starts_tried);
  out->set_repairs_tried(summary.repairs_tried);
  out->set_repairs_kept(summary.repairs_kept);
}

}  // namespace

completion::CompletionOptions CompletionOptionsFromProto(const v1::CompletionOptions& options) {
  completion::CompletionOptions out;  // core's defaults for whatever is unset
  if (options.max_iterations() > 0) out.max_iterations = options.max_iterations();
  if (options.learning_rate() > 0) out.learning_rate = options.learning_rate();
  if (options.has_prior_weight()) out.prior_weight = options.prior_weight();
  if (options.has_function_tolerance()) out.function_tolerance = options.function_tolerance();
  if (options.patience() > 0) out.patience = options.patience();
  if (options.has_optimize_betas()) out.optimize_betas = options.optimize_betas();
  if (options.starts() > 0) out.starts = options.starts();
  if (options.finalists() > 0) out.finalists = options.finalists();
  if (options.has_chamfer_vertices()) out.chamfer_vertices = options.chamfer_vertices();
  if (options.per_frame_start()) completion::UsePerFrameStart(&out);
  if (options.has_repair_passes()) out.repair_passes = options.repair_passes();
  return out;
}

completion::CompletionLimits CompletionLimitsFromConfig(const CompletionConfig& config) {
  completion::CompletionLimits limits;
  limits.max_frames = config.max_frames;
  limits.max_points_per_frame = config.max_points_per_frame;
  limits.max_total_points = config.max_total_points;
  limits.max_duration_seconds = config.max_duration_s;
  return limits;
}

JobRunner MakeCompletionRunner(std::shared_ptr<const model::MotionPriorRuntime> runtime,
                               std::shared_ptr<const completion::MotionCompleter> completer,
                               const CompletionConfig& config) {
  const completion::CompletionLimits limits = CompletionLimitsFromConfig(config);
  const int torch_threads = config.torch_threads;
  return [runtime, completer, limits, torch_threads](const v1::CompleteRequest& request,
                                                     JobRun* run) -> absl::StatusOr<JobOutput> {
    thread_local int configured_threads = 0;  // Worker threads keep theirs.
    if (configured_threads != torch_threads) {
      at::set_num_threads(torch_threads);
      configured_threads = torch_threads;
    }
    MP_ASSIGN_OR_RETURN(completion::PointCloudSequence clouds, CloudsFromProto(request));
    completion::CompletionOptions options = CompletionOptionsFromProto(request.options());
    options.progress = [run](const completion::CompletionProgress& p) {
      v1::JobProgress progress;
      progress.set_stage("optimizing");
      progress.set_iteration(p.iteration);
      progress.set_max_iterations(p.max_iterations);
      progress.set_fraction(p.max_iterations > 0 ? static_cast<double>(p.iteration) / p.max_iterations : 0.0);
      progress.set_loss(p.loss);
      progress.set_chamfer_mm(p.chamfer_mm);
      progress.set_elapsed_s(p.elapsed_seconds);
      progress.set_eta_s(p.eta_seconds);
      run->ReportProgress(progress);
    };
    if (options.per_frame_start) {
      // The per-frame start runs before the first full fit, for seconds on
      // dense clouds: its stage and step say what the job is doing meanwhile
      // (iteration 0, fraction 0: the bar counts the full fits only).
      options.per_frame_start->progress = [run](const completion::PerFrameFitProgress& p) {
        v1::JobProgress progress;
        progress.set_stage(absl::StrFormat(
            "per-frame start: %s %d/%d",
            p.stage == completion::PerFrameFitProgress::Stage::kHeadingSearch ? "heading search" : "fit",
            p.iteration, p.max_iterations));
        progress.set_chamfer_mm(p.chamfer_mm);
        progress.set_elapsed_s(p.elapsed_seconds);
        run->ReportProgress(progress);
      };
    }
    options.cancelled = [run] { return run->cancelled(); };
    MP_ASSIGN_OR_RETURN(completion::CompletionResult result, completer->Complete(clouds, options, limits));
    JobOutput output;
    LatentsToProto(result.latents, runtime->metadata().model_version, &output.latents);
    SummaryToProto(result.summary, completer->has_init_encoder(), &output.summary);
    return output;
  };
}

}  // namespace motionprior::server
