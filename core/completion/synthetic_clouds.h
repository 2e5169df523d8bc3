// File: synthetic_clouds.h
//
// Point clouds of a known motion: the motion posed and skinned with the body
// model at its own timestamps, then sampled over the surface (area-weighted,
// optional noise; geometry::SampleSurface). This is how the initialization
// encoder's training data, the completion tests and the evaluation make
// "sparse, noisy point-cloud sequences" with a ground truth.
#ifndef MOTIONPRIOR_CORE_COMPLETION_SYNTHETIC_CLOUDS_H_
#define MOTIONPRIOR_CORE_COMPLETION_SYNTHETIC_CLOUDS_H_

#include <ATen/core/Tensor.h>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/completion/completion.h"
#include "core/geometry/surface_sampling.h"
#include "core/motion/body_motion.h"

namespace motionprior::completion {

// Skinned vertices [T, V, 3] (float32) of `motion` on `body`.
absl::StatusOr<at::Tensor> MotionVertices(const body::BodyModel& body, const motion::BodyMotion& motion);

// One cloud per frame of `motion`, stamped with its timestamps.
absl::StatusOr<PointCloudSequence> SampleMotionClouds(const body::BodyModel& body, const motion::BodyMotion& motion,
                                                      const geometry::SurfaceSamplingOptions& options);

}  // namespace motionprior::completion

#endif  // MOTIONPRIOR_CORE_COMPLETION_SYNTHETIC_CLOUDS_H_
