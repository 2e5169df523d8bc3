// File: joint_regressor.h
//
// Fits a sparse joint regressor J = R * V over mesh vertices so that it
// reproduces reference joints (here: the joint-helper cubes, re-posed) across
// shape samples. For each joint, the K/8 nearest vertices of the mean shape in each
// octant around the joint are candidates (so they enclose it); the weights minimize
//   sum_samples |sum_k w_k v_k - j|^2 + lambda |w|^2   subject to sum_k w_k = 1
// (sum 1 makes the regressor translation-equivariant). lambda is chosen per
// joint from a grid by the error on held-out samples, then the fit is redone
// on all samples. Left/right symmetry: a right joint's row is its left
// joint's row on mirrored vertices; a midline joint's row is averaged with
// its mirror image.
#ifndef MOTIONPRIOR_CORE_BODY_MAKEHUMAN_JOINT_REGRESSOR_H_
#define MOTIONPRIOR_CORE_BODY_MAKEHUMAN_JOINT_REGRESSOR_H_

#include <Eigen/Core>

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/makehuman/shape_pca.h"

namespace motionprior::body::makehuman {

struct JointRegressorOptions {
  // Candidate vertices per joint (K/8 nearest in each octant around the
  // joint in the mean shape).
  int num_neighbours = 256;
  // Every `holdout_every`-th sample is held out to choose lambda.
  int holdout_every = 5;
  absl::Status Validate() const;
};

struct JointRegressorFit {
  RowMatrix regressor;                // [J, V], rows sum to 1.
  double max_error_m = 0.0;           // over all samples and joints.
  double mean_error_m = 0.0;
  double max_holdout_error_m = 0.0;   // of the held-out fit used to choose lambda.
  std::vector<double> joint_max_error_m;  // [J] per joint, over all samples.
  std::string BriefReport() const;
};

// vertices: [N, V*3] (x, y, z per vertex); joints: [N, J*3]; mirror_vertex:
// [V]; mirror_joint: [J].
absl::StatusOr<JointRegressorFit> FitJointRegressor(const RowMatrix& vertices, const RowMatrix& joints,
                                                    const std::vector<int32_t>& mirror_vertex,
                                                    const std::vector<int64_t>& mirror_joint,
                                                    const JointRegressorOptions& options);

}  // namespace motionprior::body::makehuman

#endif  // MOTIONPRIOR_CORE_BODY_MAKEHUMAN_JOINT_REGRESSOR_H_
