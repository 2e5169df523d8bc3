#include "core/train/diagnostics.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"
#include "core/model/losses.h"
#include "core/model/motion_batch.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::train {
namespace {

constexpr int64_t kBodyJoints = body::kSmplNumBodyJoints;

// Sums over windows (each window's mean over its valid frames).
struct StageSums {
  double mpjpe = 0, root_relative = 0, pelvis = 0, orientation = 0, iterations = 0, milliseconds = 0;
  std::vector<double> per_joint = std::vector<double>(kBodyJoints, 0.0);
  int64_t windows = 0, batches = 0;
};

void Accumulate(const body::BodyModel& body, const model::MotionBatch& batch, const model::DecoderOutput& decoded,
                StageSums* sums) {
  const torch::Tensor valid = batch.valid();           // [B, n]
  const torch::Tensor frames = valid.sum(1);           // [B]
  auto window_mean = [&](const torch::Tensor& per_frame) {  // [B, n] -> sum over windows of the mean
    return ((per_frame * valid).sum(1) / frames).sum().item<double>();
  };
  const torch::Tensor truth = model::BodyJoints(body, batch.betas, batch.rotations, batch.translation);
  const torch::Tensor predicted = model::BodyJoints(body, batch.betas, decoded.rotations, decoded.translation);
  const torch::Tensor error = (predicted - truth).norm(2, -1);  // [B, n, 22] metres
  sums->mpjpe += 1000.0 * window_mean(error.mean(-1));
  sums->root_relative +=
      1000.0 * window_mean(((predicted - predicted.narrow(2, 0, 1)) - (truth - truth.narrow(2, 0, 1))).norm(2, -1).mean(-1));
  sums->pelvis += 1000.0 * window_mean(error.select(-1, 0));
  const torch::Tensor r_true = geometry::SixDToMatrix(batch.rotations.select(2, 0));   // [B, n, 3, 3]
  const torch::Tensor r_pred = geometry::SixDToMatrix(decoded.rotations.select(2, 0));
  const torch::Tensor cosine =
      ((r_true.transpose(-1, -2).matmul(r_pred)).diagonal(0, -2, -1).sum(-1) - 1.0).mul(0.5).clamp(-1.0, 1.0);
  sums->orientation += window_mean(cosine.acos()) * 180.0 / M_PI;
  const torch::Tensor per_joint = ((error * valid.unsqueeze(-1)).sum(1) / frames.unsqueeze(-1)).sum(0);  // [22]
  for (int64_t j = 0; j < kBodyJoints; ++j) sums->per_joint[j] += 1000.0 * per_joint[j].item<double>();
  sums->windows += batch.size();
}

StageResult Finish(const std::string& label, const StageSums& s) {
  StageResult r;
  r.label = label;
  const double n = std::max<int64_t>(1, s.windows);
  r.mpjpe_mm = s.mpjpe / n;
  r.root_relative_mpjpe_mm = s.root_relative / n;
  r.pelvis_mm = s.pelvis / n;
  r.root_orientation_deg = s.orientation / n;
  for (double v : s.per_joint) r.per_joint_mm.push_back(v / n);
  r.mean_iterations = s.iterations / std::max<int64_t>(1, s.batches);
  r.milliseconds_per_window = s.milliseconds / n;
  return r;
}

}  // namespace

std::string DiagnosticSummary::MarkdownHeader() {
  return "| split | stage | steps | MPJPE (mm) | root-relative (mm) | pelvis (mm) | root orientation (deg) | "
         "worst joints (mm) | ms / window |\n|---|---|---|---|---|---|---|---|---|\n";
}

std::string DiagnosticSummary::MarkdownRows(const std::string& split) const {
  std::string out;
  const auto& names = body::SmplJointNames();
  for (const StageResult& s : stages) {
    std::vector<int64_t> order(s.per_joint_mm.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) { return s.per_joint_mm[a] > s.per_joint_mm[b]; });
    std::string worst;
    for (size_t i = 0; i < std::min<size_t>(3, order.size()); ++i) {
      absl::StrAppendFormat(&worst, "%s%s %.0f", i ? ", " : "", names[order[i]], s.per_joint_mm[order[i]]);
    }
    absl::StrAppendFormat(&out, "| %s (%d windows) | %s | %.0f | %.1f | %.1f | %.1f | %.1f | %s | %.1f |\n", split,
                          windows, s.label, s.mean_iterations, s.mpjpe_mm, s.root_relative_mpjpe_mm, s.pelvis_mm,
                          s.root_orientation_deg, worst, s.milliseconds_per_window);
  }
  return out;
}

std::string DiagnosticSummary::CsvRows(const std::string& split) const {
  std::string out;
  const auto& names = body::SmplJointNames();
  for (const StageResult& s : stages) {
    absl::StrAppendFormat(&out, "%s,%s,%.1f,all,%.3f\n", split, s.label, s.mean_iterations, s.mpjpe_mm);
    for (size_t j = 0; j < s.per_joint_mm.size(); ++j) {
      absl::StrAppendFormat(&out, "%s,%s,%.1f,%s,%.3f\n", split, s.label, s.mean_iterations, names[j],
                            s.per_joint_mm[j]);
    }
  }
  return out;
}

absl::StatusOr<std::vector<motion::BodyMotion>> FixedWindows(const std::vector<motion::BodyMotion>& clips,
                                                             const body::BodyModel& body, WindowOptions options,
                                                             int64_t count, uint64_t seed,
                                                             const std::vector<double>& clip_weights) {
  if (clips.empty()) return absl::FailedPreconditionError("no clips to cut windows from");
  options.max_speed_factor = 1.0;
  options.random_rotation = false;
  options.random_mirror = false;
  options.betas_noise = 0.0;
  options.pose_offset_degrees = 0.0;
  WindowSampler sampler(&clips, &body, options, seed, clip_weights);
  std::vector<motion::BodyMotion> windows;
  windows.reserve(count);
  for (int64_t i = 0; i < count; ++i) {
    MP_ASSIGN_OR_RETURN(motion::BodyMotion w, sampler.Sample());
    windows.push_back(std::move(w));
  }
  return windows;
}

absl::StatusOr<DiagnosticSummary> DiagnoseReconstruction(model::MotionPriorImpl& prior, const body::BodyModel& body,
                                                         const std::vector<motion::BodyMotion>& windows,
                                                         const DiagnosticOptions& options) {
  if (options.batch_size < 1) return absl::InvalidArgumentError("batch_size must be >= 1");
  MP_RETURN_IF_ERROR(options.refinement.Validate());
  for (int64_t k : options.refine_iterations) {
    if (k < 1) return absl::InvalidArgumentError(absl::StrCat("refine_iterations must be >= 1, got ", k));
  }
  const bool was_training = prior.is_training();
  prior.eval();
  // Stage plan: encoder, each K, then the bound.
  struct Stage {
    std::string label;
    model::RefinementOptions refinement;
  };
  std::vector<Stage> plan = {{"encoder", options.refinement}};
  plan[0].refinement.max_iterations = 0;
  for (int64_t k : options.refine_iterations) {
    Stage s{absl::StrCat("refined ", k), options.refinement};
    s.refinement.max_iterations = k;
    s.refinement.patience = 0;
    plan.push_back(s);
  }
  if (options.bound_max_iterations > 0) {
    Stage s{"bound", options.refinement};
    s.refinement.max_iterations = options.bound_max_iterations;
    s.refinement.patience = options.bound_patience;
    s.refinement.tolerance = 1e-3;
    plan.push_back(s);
  }
  std::vector<StageSums> sums(plan.size());
  absl::Status status = absl::OkStatus();
  for (size_t begin = 0; begin < windows.size() && status.ok(); begin += options.batch_size) {
    const size_t end = std::min(windows.size(), begin + static_cast<size_t>(options.batch_size));
    std::vector<const motion::BodyMotion*> pointers;
    for (size_t i = begin; i < end; ++i) pointers.push_back(&windows[i]);
    MP_ASSIGN_OR_RETURN(model::MotionBatch batch, model::MakeMotionBatch(pointers, prior.options.num_betas));
    status = CatchTorchErrors("DiagnoseReconstruction", [&]() -> absl::Status {
      torch::Tensor mu;
      {
        torch::NoGradGuard no_grad;
        mu = prior.Encode(batch).mu;
      }
      for (size_t s = 0; s < plan.size(); ++s) {
        const auto start = std::chrono::steady_clock::now();
        model::RefinementSummary refined;
        MP_ASSIGN_OR_RETURN(torch::Tensor z,
                            model::RefineLatents(prior, batch, mu, plan[s].refinement, &body, &refined));
        torch::NoGradGuard no_grad;
        const model::DecoderOutput decoded = prior.Decode(z, batch.betas, batch.duration, batch.tau);
        sums[s].milliseconds +=
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
        sums[s].iterations += refined.iterations;
        ++sums[s].batches;
        Accumulate(body, batch, decoded, &sums[s]);
      }
      return absl::OkStatus();
    });
  }
  if (was_training) prior.train();
  MP_RETURN_IF_ERROR(status);
  DiagnosticSummary summary;
  summary.windows = static_cast<int64_t>(windows.size());
  for (size_t s = 0; s < plan.size(); ++s) summary.stages.push_back(Finish(plan[s].label, sums[s]));
  return summary;
}

}  // namespace motionprior::train
