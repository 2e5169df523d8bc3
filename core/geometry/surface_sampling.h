// File: surface_sampling.h
//
// Area-weighted random points on triangle meshes: the synthetic "sparse,
// noisy point clouds" of the completion task (METHOD.md, "Completion"), used
// to train the initialization encoder and to evaluate completion.
//
// A triangle is chosen with probability proportional to its area, then a point
// uniformly inside it (barycentric sqrt trick); optional isotropic Gaussian
// noise. Seeded and deterministic: frame f of a call uses its own stream
// derived from (seed, f), so results do not depend on thread count.
#ifndef MOTIONPRIOR_CORE_GEOMETRY_SURFACE_SAMPLING_H_
#define MOTIONPRIOR_CORE_GEOMETRY_SURFACE_SAMPLING_H_

#include <ATen/core/Tensor.h>

#include <cstdint>

#include "absl/status/statusor.h"

namespace motionprior::geometry {

struct SurfaceSamplingOptions {
  int64_t points_per_frame = 1000;
  double noise_std = 0.0;  // metres, isotropic Gaussian added to every point
  uint64_t seed = 0;
};

// vertices [F, V, 3] (float or double), faces [T, 3] int64 -> [F, P, 3] points
// in the vertices' dtype (no gradient). Errors: bad shapes, face indices out of
// range, a frame whose total area is zero or not finite, points_per_frame < 1.
absl::StatusOr<at::Tensor> SampleSurface(const at::Tensor& vertices, const at::Tensor& faces,
                                         const SurfaceSamplingOptions& options);

}  // namespace motionprior::geometry

#endif  // MOTIONPRIOR_CORE_GEOMETRY_SURFACE_SAMPLING_H_
