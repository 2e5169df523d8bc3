#include "core/train/evaluation.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/model/device.h"
#include "core/model/losses.h"
#include "core/model/motion_batch.h"
#include "core/train/window_sampler.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::train {

absl::Status EvaluationOptions::Validate() const {
  if (durations.empty()) return absl::InvalidArgumentError("evaluation: no durations");
  for (double d : durations) {
    if (!(d > 0)) return absl::InvalidArgumentError(absl::StrCat("evaluation: duration ", d, " must be positive"));
  }
  if (!(fps > 0)) return absl::InvalidArgumentError("evaluation: fps must be positive");
  if (max_encoder_frames < 0 || max_encoder_frames == 1) {
    return absl::InvalidArgumentError("evaluation: max_encoder_frames must be 0 (all) or >= 2");
  }
  if (windows_per_clip < 1 || batch_size < 1) {
    return absl::InvalidArgumentError("evaluation: windows_per_clip and batch_size must be >= 1");
  }
  return absl::OkStatus();
}

std::string EvaluationSummary::BriefReport() const {
  std::string out = absl::StrFormat("MPJPE 3-5 s: %.1f mm (root-relative %.1f) |", mpjpe_3_to_5_mm,
                                    root_relative_mpjpe_3_to_5_mm);
  for (const DurationResult& r : per_duration) absl::StrAppendFormat(&out, " %gs %.1f", r.seconds, r.mpjpe_mm);
  absl::StrAppendFormat(&out, " (%.0f s)", seconds);
  return out;
}

std::string EvaluationSummary::Csv() const {
  std::string out = "seconds,windows,mpjpe_mm,root_relative_mpjpe_mm\n";
  for (const DurationResult& r : per_duration) {
    absl::StrAppendFormat(&out, "%g,%d,%.3f,%.3f\n", r.seconds, r.windows, r.mpjpe_mm, r.root_relative_mpjpe_mm);
  }
  return out;
}

absl::StatusOr<MpjpeSums> BatchMpjpe(model::MotionPriorImpl& prior, const body::BodyModel& body,
                                     const std::vector<motion::BodyMotion>& windows, int64_t max_encoder_frames) {
  std::vector<const motion::BodyMotion*> pointers;
  for (const auto& w : windows) pointers.push_back(&w);
  MP_ASSIGN_OR_RETURN(model::MotionBatch batch, model::MakeMotionBatch(pointers, prior.options.num_betas));
  std::vector<motion::BodyMotion> seen;  // What the encoder sees, when bounded.
  std::vector<const motion::BodyMotion*> seen_pointers;
  if (max_encoder_frames > 0) {
    for (const auto& w : windows) seen.push_back(motion::EvenlySpacedFrames(w, max_encoder_frames));
    for (const auto& w : seen) seen_pointers.push_back(&w);
  }
  MP_ASSIGN_OR_RETURN(model::MotionBatch encoder_batch,
                      max_encoder_frames > 0 ? model::MakeMotionBatch(seen_pointers, prior.options.num_betas)
                                             : absl::StatusOr<model::MotionBatch>(batch));
  return CatchTorchErrors("BatchMpjpe", [&]() -> absl::StatusOr<MpjpeSums> {
    torch::NoGradGuard no_grad;
    const c10::Device device = prior.translation_low.device();  // A GPU during a GPU run's validation.
    if (!device.is_cpu()) {
      batch = model::MotionBatchOn(batch, device);
      encoder_batch = model::MotionBatchOn(encoder_batch, device);
    }
    const model::EncoderOutput encoded = prior.Encode(encoder_batch);
    const model::DecoderOutput decoded = prior.Decode(encoded.mu, batch.betas, batch.duration, batch.tau);
    const torch::Tensor truth = model::BodyJoints(body, batch.betas, batch.rotations, batch.translation);
    const torch::Tensor predicted = model::BodyJoints(body, batch.betas, decoded.rotations, decoded.translation);
    const torch::Tensor valid = batch.valid();
    auto window_sum = [&](const torch::Tensor& a, const torch::Tensor& b) {
      const torch::Tensor per_frame = (a - b).norm(2, -1).mean(-1);  // [B, n] metres
      return ((per_frame * valid).sum(1) / valid.sum(1)).sum().item<double>() * 1000.0;
    };
    MpjpeSums sums;
    sums.mpjpe_mm = window_sum(predicted, truth);
    sums.root_relative_mpjpe_mm =
        window_sum(predicted - predicted.narrow(2, 0, 1), truth - truth.narrow(2, 0, 1));
    sums.windows = batch.size();
    return sums;
  });
}

absl::StatusOr<MpjpeSums> WindowsMpjpe(model::MotionPriorImpl& prior, const body::BodyModel& body,
                                       const std::vector<motion::BodyMotion>& windows, int64_t batch_size,
                                       int64_t max_encoder_frames) {
  MpjpeSums sums;
  for (size_t begin = 0; begin < windows.size(); begin += static_cast<size_t>(batch_size)) {
    const size_t end = std::min(windows.size(), begin + static_cast<size_t>(batch_size));
    std::vector<motion::BodyMotion> chunk(windows.begin() + begin, windows.begin() + end);
    MP_ASSIGN_OR_RETURN(MpjpeSums part, BatchMpjpe(prior, body, chunk, max_encoder_frames));
    sums.mpjpe_mm += part.mpjpe_mm;
    sums.root_relative_mpjpe_mm += part.root_relative_mpjpe_mm;
    sums.windows += part.windows;
  }
  return sums;
}

absl::StatusOr<EvaluationSummary> EvaluateReconstruction(model::MotionPriorImpl& prior, const body::BodyModel& body,
                                                         const std::vector<motion::BodyMotion>& clips,
                                                         const EvaluationOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  const auto start_time = std::chrono::steady_clock::now();
  const bool was_training = prior.is_training();
  prior.eval();
  EvaluationSummary summary;
  MpjpeSums sums_3_to_5;
  std::mt19937_64 unused_rng(0);
  for (double seconds : options.durations) {
    std::vector<motion::BodyMotion> windows;
    for (const motion::BodyMotion& clip : clips) {
      const double duration = clip.duration();
      if (duration + 1e-6 < seconds) continue;
      const int64_t count = options.windows_per_clip;
      for (int64_t w = 0; w < count; ++w) {
        const double start = count == 1 ? 0.0 : (duration - seconds) * w / (count - 1.0);
        const int64_t frames = std::max<int64_t>(2, static_cast<int64_t>(std::llround(seconds * options.fps)) + 1);
        motion::BodyMotion window = CutWindow(clip, start, seconds, frames, /*random=*/false, &unused_rng);
        if (window.num_frames() >= 2) windows.push_back(std::move(window));
        if (duration - seconds < 1e-6) break;  // Only one distinct window fits.
      }
    }
    DurationResult result;
    result.seconds = seconds;
    MP_ASSIGN_OR_RETURN(const MpjpeSums sums,
                        WindowsMpjpe(prior, body, windows, options.batch_size, options.max_encoder_frames));
    result.windows = sums.windows;
    result.mpjpe_mm = sums.windows > 0 ? sums.mpjpe_mm / sums.windows : std::nan("");
    result.root_relative_mpjpe_mm = sums.windows > 0 ? sums.root_relative_mpjpe_mm / sums.windows : std::nan("");
    if (seconds >= 3.0 - 1e-9 && seconds <= 5.0 + 1e-9) {
      sums_3_to_5.mpjpe_mm += sums.mpjpe_mm;
      sums_3_to_5.root_relative_mpjpe_mm += sums.root_relative_mpjpe_mm;
      sums_3_to_5.windows += sums.windows;
    }
    summary.per_duration.push_back(result);
  }
  const int64_t n = sums_3_to_5.windows;
  summary.mpjpe_3_to_5_mm = n > 0 ? sums_3_to_5.mpjpe_mm / n : std::nan("");
  summary.root_relative_mpjpe_3_to_5_mm = n > 0 ? sums_3_to_5.root_relative_mpjpe_mm / n : std::nan("");
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  if (was_training) prior.train();
  return summary;
}

}  // namespace motionprior::train
