// File: shape_pca.h
//
// Principal components of a set of shape samples (rows of X, N x D): the
// mean row and the first S directions scaled to one standard deviation, so
// x(beta) = mean + sum_k beta_k * direction_k with beta ~ N(0, I) reproduces
// the samples' covariance in the span. Computed through the N x N Gram matrix
// (N << D). Signs are fixed (largest-magnitude entry positive) so a rebuild
// gives the same directions.
#ifndef MOTIONPRIOR_CORE_BODY_MAKEHUMAN_SHAPE_PCA_H_
#define MOTIONPRIOR_CORE_BODY_MAKEHUMAN_SHAPE_PCA_H_

#include <Eigen/Core>

#include <vector>

#include "absl/status/statusor.h"

namespace motionprior::body::makehuman {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct ShapePca {
  Eigen::VectorXd mean;            // [D]
  RowMatrix directions;            // [S, D], one standard deviation each.
  std::vector<double> variance;    // [S] eigenvalues (sample variance along each direction).
  double total_variance = 0.0;     // trace of the sample covariance.
};

// InvalidArgument when N < 2 or S >= N.
absl::StatusOr<ShapePca> ComputeShapePca(const RowMatrix& samples, int num_components);

}  // namespace motionprior::body::makehuman

#endif  // MOTIONPRIOR_CORE_BODY_MAKEHUMAN_SHAPE_PCA_H_
