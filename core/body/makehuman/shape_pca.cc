#include "core/body/makehuman/shape_pca.h"

#include <Eigen/Eigenvalues>

#include <cmath>

#include "absl/strings/str_cat.h"

namespace motionprior::body::makehuman {

absl::StatusOr<ShapePca> ComputeShapePca(const RowMatrix& samples, int num_components) {
  const int64_t n = samples.rows();
  if (n < 2 || num_components < 1 || num_components >= n) {
    return absl::InvalidArgumentError(
        absl::StrCat("shape PCA: ", n, " samples cannot give ", num_components, " components (need S < N)"));
  }
  ShapePca pca;
  pca.mean = samples.colwise().mean().transpose();
  const RowMatrix centred = samples.rowwise() - pca.mean.transpose();
  const Eigen::MatrixXd gram = (centred * centred.transpose()) / static_cast<double>(n - 1);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(gram);
  if (solver.info() != Eigen::Success) return absl::InternalError("shape PCA: eigen decomposition failed");
  pca.total_variance = gram.trace();
  pca.directions.resize(num_components, samples.cols());
  for (int k = 0; k < num_components; ++k) {
    const int64_t col = n - 1 - k;  // eigenvalues come in ascending order
    const double lambda = std::max(solver.eigenvalues()[col], 0.0);
    pca.variance.push_back(lambda);
    // X_c^T e / sqrt(N-1) has squared norm lambda: one standard deviation.
    Eigen::VectorXd dir = centred.transpose() * solver.eigenvectors().col(col) / std::sqrt(static_cast<double>(n - 1));
    Eigen::Index arg = 0;
    dir.cwiseAbs().maxCoeff(&arg);
    if (dir[arg] < 0) dir = -dir;
    pca.directions.row(k) = dir.transpose();
  }
  return pca;
}

}  // namespace motionprior::body::makehuman
