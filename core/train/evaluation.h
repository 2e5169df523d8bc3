// File: evaluation.h
//
// Evaluation of the prior as in the paper (METHOD.md, "Evaluation of the
// prior"; Fig. 4): windows of validation clips of a given duration, encoded
// (z = mu) and decoded at the same timestamps; MPJPE in millimetres between
// the 22 body joints of the input and of the reconstruction, averaged over
// frames. Durations 0.2-8 s; training used 3-5 s.
#ifndef MOTIONPRIOR_CORE_TRAIN_EVALUATION_H_
#define MOTIONPRIOR_CORE_TRAIN_EVALUATION_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/model/motion_prior.h"
#include "core/motion/body_motion.h"

namespace motionprior::train {

struct EvaluationOptions {
  // Window durations in seconds.
  std::vector<double> durations = {0.2, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0};
  // Frames per second of the evaluated windows (native frames, subsampled).
  double fps = 30.0;
  // Windows per clip and duration, spread evenly over the clip.
  int64_t windows_per_clip = 4;
  // Windows per forward pass.
  int64_t batch_size = 32;
  // The encoder sees at most this many evenly spaced frames of a window
  // (motion::EvenlySpacedFrames); the error is still over every frame. 0: all
  // frames. Measures the runtime's model::kEncoderFrames rule.
  int64_t max_encoder_frames = 0;

  absl::Status Validate() const;
};

struct DurationResult {
  double seconds = 0.0;
  int64_t windows = 0;
  double mpjpe_mm = 0.0;
  // With both skeletons' pelvis moved to the same point per frame: the pose
  // error without the root displacement error.
  double root_relative_mpjpe_mm = 0.0;
};

struct EvaluationSummary {
  std::vector<DurationResult> per_duration;
  // Window-weighted mean over durations in [3, 5] s (the training range).
  double mpjpe_3_to_5_mm = 0.0;
  double root_relative_mpjpe_3_to_5_mm = 0.0;
  double seconds = 0.0;  // Wall time of the evaluation.

  std::string BriefReport() const;
  // "seconds,windows,mpjpe_mm,root_relative_mpjpe_mm" rows with a header.
  std::string Csv() const;
};

absl::StatusOr<EvaluationSummary> EvaluateReconstruction(model::MotionPriorImpl& prior, const body::BodyModel& body,
                                                         const std::vector<motion::BodyMotion>& clips,
                                                         const EvaluationOptions& options);

struct MpjpeSums {
  double mpjpe_mm = 0.0;                // Sum over windows of the per-window MPJPE.
  double root_relative_mpjpe_mm = 0.0;  // Likewise, pelvis-aligned.
  int64_t windows = 0;
};

// MPJPE (mm) of one batch of windows: encode with z = mu (from at most
// `max_encoder_frames` evenly spaced frames of each; 0: all), decode at every
// input timestamp.
absl::StatusOr<MpjpeSums> BatchMpjpe(model::MotionPriorImpl& prior, const body::BodyModel& body,
                                     const std::vector<motion::BodyMotion>& windows, int64_t max_encoder_frames = 0);

// BatchMpjpe over any number of windows, `batch_size` per forward pass.
absl::StatusOr<MpjpeSums> WindowsMpjpe(model::MotionPriorImpl& prior, const body::BodyModel& body,
                                       const std::vector<motion::BodyMotion>& windows, int64_t batch_size,
                                       int64_t max_encoder_frames = 0);

}  // namespace motionprior::train

#endif  // MOTIONPRIOR_CORE_TRAIN_EVALUATION_H_
