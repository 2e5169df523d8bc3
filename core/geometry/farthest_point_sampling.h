// File: farthest_point_sampling.h
//
// An evenly spread subset of a point set: greedy farthest-point sampling
// (each next point is the one farthest from those already chosen). Completion
// fits the body mesh to clouds through a subset of its vertices chosen once
// this way: the mesh's vertices are dense on the face and hands and sparse on
// the trunk, and the Chamfer's cost grows with the vertex count.
#ifndef MOTIONPRIOR_CORE_GEOMETRY_FARTHEST_POINT_SAMPLING_H_
#define MOTIONPRIOR_CORE_GEOMETRY_FARTHEST_POINT_SAMPLING_H_

#include <ATen/core/Tensor.h>

#include <cstdint>

#include "absl/status/statusor.h"

namespace motionprior::geometry {

// points [N, 3] (float or double, finite) -> `count` distinct indices into
// them (int64 [count]), starting from the point farthest from the centroid;
// deterministic. count >= N returns 0 .. N - 1. Errors: bad shape, count < 1,
// a non-finite coordinate.
absl::StatusOr<at::Tensor> FarthestPointSubset(const at::Tensor& points, int64_t count);

}  // namespace motionprior::geometry

#endif  // MOTIONPRIOR_CORE_GEOMETRY_FARTHEST_POINT_SAMPLING_H_
