// File: chamfer.h
//
// Chamfer distance between observed point clouds and posed meshes (METHOD.md,
// "Completion"): per frame,
//
//   C(P, V) = 1/2 (mean_{p in P} min_{v in V} |p - v|  +  mean_{v in V} min_{p in P} |v - p|),
//
// with V the mesh vertices (metres in, metres out; callers report mm).
// Nearest neighbours are exact; they are found without gradient and the
// distances are then computed with a hand-written autograd kernel, so the
// result is differentiable with respect to the vertices (not the points).
//
//   MP_ASSIGN_OR_RETURN(PointCloudChamfer chamfer, PointCloudChamfer::Create(clouds));
//   at::Tensor per_frame = chamfer.Distance(vertices);  // [F], differentiable in vertices
//
// The observed clouds are fixed for a whole optimization, so their KD-trees
// (nanoflann) are built once in Create; the vertices move every iteration, so
// they are indexed again on every call by a uniform grid, which is ~6x
// cheaper to build than a tree (nearest_neighbors.h). Frames are searched in
// parallel (at::parallel_for); the result does not depend on the thread
// count. Distance and OneSided are const and keep no state between calls, so
// one object may serve concurrent callers.
//
// Each distance |d| is smoothed to sqrt(|d|^2 + eps^2) - eps with eps = 1e-6 m:
// exactly 0 at d = 0, within 1 micrometre of |d| elsewhere, and with a finite
// gradient at d = 0 (where the plain norm's gradient is NaN). ChamferBruteForce
// uses the same definition, with plain ATen ops (an independent reference).
//
// Cost (bench/chamfer_bench, 40 frames x 7,000 vertices, one thread): about
// 1.2 ms of CPU per frame with 1,000 points per frame, forward + backward.
#ifndef MOTIONPRIOR_CORE_GEOMETRY_CHAMFER_H_
#define MOTIONPRIOR_CORE_GEOMETRY_CHAMFER_H_

#include <ATen/core/Tensor.h>

#include <memory>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"

namespace motionprior::geometry {

class PointCloudChamfer {
 public:
  // `clouds`: one [P_f, 3] float32 or float64 tensor per frame, P_f >= 1,
  // finite. Frames may have different point counts. Errors name the frame.
  static absl::StatusOr<PointCloudChamfer> Create(const std::vector<at::Tensor>& clouds);
  PointCloudChamfer(PointCloudChamfer&&) noexcept;
  PointCloudChamfer& operator=(PointCloudChamfer&&) noexcept;
  ~PointCloudChamfer();

  int64_t num_frames() const;

  // vertices [F, V, 3] (float32 or float64, may require grad; F = num_frames())
  // -> [F] symmetric Chamfer distance per frame, in the vertices' dtype.
  // Throws c10::Error on a shape mismatch or non-finite vertices (callers
  // validate first).
  at::Tensor Distance(const at::Tensor& vertices) const;

  // The two one-sided terms separately, [F] each: points->mesh and mesh->points
  // (Distance is their mean). Same contract as Distance.
  std::pair<at::Tensor, at::Tensor> OneSided(const at::Tensor& vertices) const;

 private:
  struct Trees;
  explicit PointCloudChamfer(std::unique_ptr<Trees> trees);
  std::unique_ptr<Trees> trees_;
};

// Exact reference by blocked brute force (tests, benchmarks): same definition,
// one frame, points [P, 3], vertices [V, 3] -> scalar tensor (differentiable in vertices).
at::Tensor ChamferBruteForce(const at::Tensor& points, const at::Tensor& vertices);

}  // namespace motionprior::geometry

#endif  // MOTIONPRIOR_CORE_GEOMETRY_CHAMFER_H_
