// File: window_sampler.h
//
// Training windows (METHOD.md, "Encoder": n = 100 frames sampled from 3-5 s
// clips): a random window of a random duration, n frames at random (sorted,
// non-uniform) timestamps within it, and the augmentations of the corpus
// issue: speed scaling, rotation about the vertical axis, left/right mirror;
// and posture offsets and shape noise against the few subjects.
#ifndef MOTIONPRIOR_CORE_TRAIN_WINDOW_SAMPLER_H_
#define MOTIONPRIOR_CORE_TRAIN_WINDOW_SAMPLER_H_

#include <ATen/core/Tensor.h>

#include <random>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/motion/body_motion.h"

namespace motionprior::train {

struct WindowOptions {
  // Window duration range in seconds (uniform).
  double min_seconds = 3.0;
  double max_seconds = 5.0;
  // Frames per window, chosen at random among the window's frames.
  int64_t frames = 100;
  // Speed augmentation: play the window at a factor in [1/s, s] (1 = off).
  double max_speed_factor = 1.2;
  // Rotate each window by a uniform angle about the vertical axis. Off by
  // default: MakeMotionBatch turns every window to face +Z at its first frame,
  // which undoes any such rotation exactly.
  bool random_rotation = false;
  // Mirror left/right with probability 1/2.
  bool random_mirror = true;
  // Gaussian noise (standard deviation, in the body model's shape units) added
  // to each window's betas. With a few dozen subjects a clip's exact betas
  // identify its subject, so the network can memorize per-subject motion
  // through them; noise keeps beta a body shape rather than an identity code.
  double betas_noise = 0.0;
  // Posture offsets (motion::OffsetJointRotations): each non-root joint's
  // local rotations composed with one fixed rotation per window, its
  // axis-angle components N(0, sigma^2), sigma in degrees (0 = off). Held-out
  // subjects differ from the training ones most in such habitual postures.
  double pose_offset_degrees = 0.0;

  absl::Status Validate() const;
};

class WindowSampler {
 public:
  // `clips` must outlive the sampler; `body` gives each clip's rest pelvis
  // (needed to mirror and rotate the displacement). `clip_weights`, when
  // given, multiplies each clip's probability (parallel to `clips`).
  WindowSampler(const std::vector<motion::BodyMotion>* clips, const body::BodyModel* body, WindowOptions options,
                uint64_t seed, const std::vector<double>& clip_weights = {});

  // One augmented window of a clip chosen with probability proportional to
  // its duration times its weight, drawn with the sampler's own generator.
  absl::StatusOr<motion::BodyMotion> Sample();
  // The same, drawn with `rng`; safe to call from several threads at once.
  absl::StatusOr<motion::BodyMotion> SampleWith(std::mt19937_64& rng) const;
  // `count` windows, window i drawn with a generator seeded from (seed, i),
  // in parallel on libtorch's intra-op threads: the result depends on `seed`
  // alone, not on the thread count. A large GPU batch is otherwise bound by
  // this CPU work (~3 ms a window).
  absl::StatusOr<std::vector<motion::BodyMotion>> SampleBatch(uint64_t seed, int64_t count) const;


 private:
  const std::vector<motion::BodyMotion>* clips_;
  WindowOptions options_;
  std::mt19937_64 rng_;
  std::discrete_distribution<size_t> clip_choice_;
  std::vector<at::Tensor> pelvis_rest_;  // Per clip, [3].
};

// The frames of `clip` with timestamps in [start, start + seconds], subsampled
// to at most `max_frames` (evenly when `random` is false, else at random).
motion::BodyMotion CutWindow(const motion::BodyMotion& clip, double start, double seconds, int64_t max_frames,
                             bool random, std::mt19937_64* rng);

}  // namespace motionprior::train

#endif  // MOTIONPRIOR_CORE_TRAIN_WINDOW_SAMPLER_H_
