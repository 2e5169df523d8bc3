#include "core/train/window_sampler.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "core/geometry/rotations.h"
#include "core/motion/augment.h"
#include "core/train/training_loop.h"
#include "core/util/status_macros.h"

namespace motionprior::train {

namespace {

// [joints, 3, 3]: the identity for the root, elsewhere the rotation of an
// axis-angle vector with N(0, sigma^2) components.
at::Tensor RandomPostureOffsets(int64_t joints, double sigma_degrees, std::mt19937_64& rng) {
  std::normal_distribution<float> component(0.0f, static_cast<float>(sigma_degrees * M_PI / 180.0));
  at::Tensor axis_angle = at::zeros({joints, 3}, at::kFloat);
  float* a = axis_angle.data_ptr<float>();
  for (int64_t i = 3; i < joints * 3; ++i) a[i] = component(rng);
  return geometry::AxisAngleToMatrix(axis_angle);
}

}  // namespace

absl::Status WindowOptions::Validate() const {
  if (!(min_seconds > 0 && max_seconds >= min_seconds)) {
    return absl::InvalidArgumentError(
        absl::StrCat("window seconds must satisfy 0 < min <= max, got ", min_seconds, " and ", max_seconds));
  }
  if (frames < 2) return absl::InvalidArgumentError(absl::StrCat("window frames must be >= 2, got ", frames));
  if (!(betas_noise >= 0.0 && betas_noise <= 3.0)) {
    return absl::InvalidArgumentError(absl::StrCat("betas_noise must be in [0, 3], got ", betas_noise));
  }
  if (!(pose_offset_degrees >= 0.0 && pose_offset_degrees <= 30.0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("pose_offset_degrees must be in [0, 30], got ", pose_offset_degrees));
  }
  if (!(max_speed_factor >= 1.0 && max_speed_factor <= 4.0)) {
    return absl::InvalidArgumentError(absl::StrCat("max_speed_factor must be in [1, 4], got ", max_speed_factor));
  }
  return absl::OkStatus();
}

motion::BodyMotion CutWindow(const motion::BodyMotion& clip, double start, double seconds, int64_t max_frames,
                             bool random, std::mt19937_64* rng) {
  const at::Tensor t = clip.timestamps.to(at::kDouble);
  const double t0 = clip.timestamps[0].item<double>() + start;
  const at::Tensor inside = ((t >= t0 - 1e-9) & (t <= t0 + seconds + 1e-9)).nonzero().view(-1);
  std::vector<int64_t> frames(inside.data_ptr<int64_t>(), inside.data_ptr<int64_t>() + inside.numel());
  if (static_cast<int64_t>(frames.size()) > max_frames) {
    std::vector<int64_t> chosen;
    if (random) {
      std::sample(frames.begin(), frames.end(), std::back_inserter(chosen), max_frames, *rng);
    } else {
      for (int64_t i = 0; i < max_frames; ++i) {
        chosen.push_back(frames[static_cast<size_t>(std::llround(i * (frames.size() - 1.0) / (max_frames - 1.0)))]);
      }
    }
    frames = std::move(chosen);
  }
  const at::Tensor index = at::tensor(frames, at::kLong);
  motion::BodyMotion window;
  window.betas = clip.betas;
  window.rotations = clip.rotations.index_select(0, index);
  window.translation = clip.translation.index_select(0, index);
  window.timestamps = clip.timestamps.index_select(0, index);
  window.fps = random ? 0.0 : clip.fps;
  window.name = clip.name;
  return window;
}

WindowSampler::WindowSampler(const std::vector<motion::BodyMotion>* clips, const body::BodyModel* body,
                             WindowOptions options, uint64_t seed, const std::vector<double>& clip_weights)
    : clips_(clips), options_(options), rng_(seed) {
  std::vector<double> durations;
  for (size_t i = 0; i < clips_->size(); ++i) {
    const motion::BodyMotion& clip = (*clips_)[i];
    const double weight = i < clip_weights.size() ? clip_weights[i] : 1.0;
    durations.push_back(std::max(clip.duration(), 1e-3) * weight);
    const int64_t s = std::min<int64_t>(clip.betas.size(0), body->num_betas());
    const at::Tensor betas = clip.betas.narrow(0, 0, s).to(at::kDouble).unsqueeze(0);
    pelvis_rest_.push_back(body->RestJoints(body->ShapedVertices(betas))[0][0].to(at::kFloat));
  }
  clip_choice_ = std::discrete_distribution<size_t>(durations.begin(), durations.end());
}

absl::StatusOr<motion::BodyMotion> WindowSampler::Sample() { return SampleWith(rng_); }

absl::StatusOr<std::vector<motion::BodyMotion>> WindowSampler::SampleBatch(uint64_t seed, int64_t count) const {
  std::vector<absl::StatusOr<motion::BodyMotion>> drawn(static_cast<size_t>(count),
                                                        absl::UnknownError("window not drawn"));
  at::parallel_for(0, count, 1, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      std::mt19937_64 rng(StepSeed(seed, i));
      drawn[static_cast<size_t>(i)] = SampleWith(rng);
    }
  });
  std::vector<motion::BodyMotion> windows;
  windows.reserve(drawn.size());
  for (auto& w : drawn) {
    if (!w.ok()) return w.status();
    windows.push_back(*std::move(w));
  }
  return windows;
}

absl::StatusOr<motion::BodyMotion> WindowSampler::SampleWith(std::mt19937_64& rng) const {
  // A copy: discrete_distribution's call operator is not const.
  std::discrete_distribution<size_t> clip_choice(clip_choice_.param());
  const size_t c = clip_choice(rng);
  const motion::BodyMotion& clip = (*clips_)[c];
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double speed = std::exp((2 * unit(rng) - 1) * std::log(options_.max_speed_factor));
  const double seconds = options_.min_seconds + unit(rng) * (options_.max_seconds - options_.min_seconds);
  // The window covers seconds * speed of the source; played `speed` times faster.
  const double source_seconds = std::min(seconds * speed, clip.duration());
  const double start = unit(rng) * (clip.duration() - source_seconds);
  motion::BodyMotion window = CutWindow(clip, start, source_seconds, options_.frames, /*random=*/true, &rng);
  if (window.num_frames() < 2) {
    return absl::FailedPreconditionError(absl::StrCat(clip.name, ": window has fewer than 2 frames"));
  }
  if (speed != 1.0) {
    MP_ASSIGN_OR_RETURN(window, motion::ScaleSpeed(window, speed));
  }
  if (options_.random_rotation) {
    MP_ASSIGN_OR_RETURN(window, motion::RotateAboutVertical(window, 2 * M_PI * unit(rng), pelvis_rest_[c]));
  }
  if (options_.random_mirror && unit(rng) < 0.5) {
    MP_ASSIGN_OR_RETURN(window, motion::MirrorLeftRight(window, pelvis_rest_[c]));
  }
  if (options_.pose_offset_degrees > 0.0) {
    MP_ASSIGN_OR_RETURN(window,
                        motion::OffsetJointRotations(
                            window, RandomPostureOffsets(window.rotations.size(1), options_.pose_offset_degrees, rng)));
  }
  if (options_.betas_noise > 0.0) {
    std::normal_distribution<float> noise(0.0f, static_cast<float>(options_.betas_noise));
    at::Tensor betas = window.betas.to(at::kFloat).clone();
    float* b = betas.data_ptr<float>();
    for (int64_t i = 0; i < betas.numel(); ++i) b[i] += noise(rng);
    window.betas = betas;
  }
  return window;
}

}  // namespace motionprior::train
