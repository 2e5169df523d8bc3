#include "core/body/makehuman/joint_regressor.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace motionprior::body::makehuman {
namespace {

// Gram matrix of the candidates' offsets from the joint over `samples`.
Eigen::MatrixXd OffsetGram(const RowMatrix& vertices, const RowMatrix& joints, const std::vector<int32_t>& cand,
                           int64_t joint, const std::vector<int64_t>& samples) {
  const int64_t k = static_cast<int64_t>(cand.size());
  Eigen::MatrixXd a(3 * static_cast<int64_t>(samples.size()), k);
  for (size_t s = 0; s < samples.size(); ++s) {
    for (int c = 0; c < 3; ++c) {
      const double j = joints(samples[s], 3 * joint + c);
      for (int64_t i = 0; i < k; ++i) a(3 * s + c, i) = vertices(samples[s], 3 * cand[i] + c) - j;
    }
  }
  return a.transpose() * a;
}

// argmin w^T G w + lambda |w|^2 s.t. sum w = 1.
Eigen::VectorXd SolveConstrained(const Eigen::MatrixXd& gram, double lambda) {
  Eigen::MatrixXd m = gram;
  m.diagonal().array() += lambda;
  const Eigen::VectorXd y = m.ldlt().solve(Eigen::VectorXd::Ones(m.rows()));
  return y / y.sum();
}

double JointError(const RowMatrix& vertices, const RowMatrix& joints, const std::vector<int32_t>& cand,
                  const Eigen::VectorXd& w, int64_t joint, int64_t sample) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < cand.size(); ++i) {
    for (int c = 0; c < 3; ++c) p[c] += w[i] * vertices(sample, 3 * cand[i] + c);
  }
  for (int c = 0; c < 3; ++c) p[c] -= joints(sample, 3 * joint + c);
  return p.norm();
}

}  // namespace

absl::Status JointRegressorOptions::Validate() const {
  if (num_neighbours < 4) return absl::InvalidArgumentError("JointRegressorOptions.num_neighbours must be >= 4");
  if (holdout_every < 2) return absl::InvalidArgumentError("JointRegressorOptions.holdout_every must be >= 2");
  return absl::OkStatus();
}

std::string JointRegressorFit::BriefReport() const {
  return absl::StrFormat("joint regressor: max error %.3f mm, mean %.3f mm over the samples (held-out max %.3f mm)",
                         1e3 * max_error_m, 1e3 * mean_error_m, 1e3 * max_holdout_error_m);
}

absl::StatusOr<JointRegressorFit> FitJointRegressor(const RowMatrix& vertices, const RowMatrix& joints,
                                                    const std::vector<int32_t>& mirror_vertex,
                                                    const std::vector<int64_t>& mirror_joint,
                                                    const JointRegressorOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  const int64_t n = vertices.rows();
  const int64_t nv = vertices.cols() / 3;
  const int64_t nj = joints.cols() / 3;
  if (n < 2 * options.holdout_every || joints.rows() != n || static_cast<int64_t>(mirror_vertex.size()) != nv ||
      static_cast<int64_t>(mirror_joint.size()) != nj || nv < options.num_neighbours) {
    return absl::InvalidArgumentError(absl::StrCat("FitJointRegressor: inconsistent sizes (", n, " samples, ", nv,
                                                   " vertices, ", nj, " joints)"));
  }
  std::vector<int64_t> train, holdout, all(n);
  std::iota(all.begin(), all.end(), 0);
  for (int64_t s = 0; s < n; ++s) (s % options.holdout_every == 0 ? holdout : train).push_back(s);
  const Eigen::VectorXd mean_v = vertices.colwise().mean().transpose();
  const Eigen::VectorXd mean_j = joints.colwise().mean().transpose();

  JointRegressorFit fit;
  fit.regressor = RowMatrix::Zero(nj, nv);
  for (int64_t j = 0; j < nj; ++j) {
    const int64_t mj = mirror_joint[j];
    if (mj < j) continue;  // filled from its counterpart (the lower index is fitted)
    // The nearest vertices in each octant around the joint (so the candidates
    // enclose it, e.g. belly and back for a spine joint), plus their mirrors
    // for a midline joint.
    std::array<std::vector<std::pair<double, int32_t>>, 8> octants;
    const Eigen::Vector3d centre = mean_j.segment<3>(3 * j);
    for (int64_t v = 0; v < nv; ++v) {
      const Eigen::Vector3d d = mean_v.segment<3>(3 * v) - centre;
      const int octant = (d.x() > 0) + 2 * (d.y() > 0) + 4 * (d.z() > 0);
      octants[octant].push_back({d.squaredNorm(), static_cast<int32_t>(v)});
    }
    std::vector<int32_t> cand;
    const size_t per_octant = static_cast<size_t>(std::max(1, options.num_neighbours / 8));
    for (auto& list : octants) {
      const size_t take = std::min(per_octant, list.size());
      std::partial_sort(list.begin(), list.begin() + static_cast<int64_t>(take), list.end());
      for (size_t i = 0; i < take; ++i) {
        cand.push_back(list[i].second);
        if (mj == j) cand.push_back(mirror_vertex[list[i].second]);
      }
    }
    std::sort(cand.begin(), cand.end());
    cand.erase(std::unique(cand.begin(), cand.end()), cand.end());

    const Eigen::MatrixXd gram_train = OffsetGram(vertices, joints, cand, j, train);
    const double scale = gram_train.trace() / static_cast<double>(cand.size());
    double best_lambda = 0, best_error = INFINITY;
    for (double t = 1e-9; t < 1.0; t *= 10) {
      const Eigen::VectorXd w = SolveConstrained(gram_train, t * scale);
      double worst = 0;
      for (int64_t s : holdout) worst = std::max(worst, JointError(vertices, joints, cand, w, j, s));
      if (worst < best_error) best_error = worst, best_lambda = t * scale;
    }
    fit.max_holdout_error_m = std::max(fit.max_holdout_error_m, best_error);
    const Eigen::VectorXd w = SolveConstrained(OffsetGram(vertices, joints, cand, j, all), best_lambda);
    for (size_t i = 0; i < cand.size(); ++i) {
      if (mj == j) {
        fit.regressor(j, cand[i]) += 0.5 * w[i];
        fit.regressor(j, mirror_vertex[cand[i]]) += 0.5 * w[i];
      } else {
        fit.regressor(j, cand[i]) = w[i];
        fit.regressor(mj, mirror_vertex[cand[i]]) = w[i];
      }
    }
  }
  // Errors of the final (symmetrized) regressor.
  double sum = 0;
  fit.joint_max_error_m.assign(nj, 0.0);
  for (int64_t s = 0; s < n; ++s) {
    for (int64_t j = 0; j < nj; ++j) {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (int64_t v = 0; v < nv; ++v) {
        const double w = fit.regressor(j, v);
        if (w != 0.0) p += w * vertices.row(s).segment<3>(3 * v).transpose();
      }
      const double e = (p - joints.row(s).segment<3>(3 * j).transpose()).norm();
      fit.max_error_m = std::max(fit.max_error_m, e);
      fit.joint_max_error_m[j] = std::max(fit.joint_max_error_m[j], e);
      sum += e;
    }
  }
  fit.mean_error_m = sum / static_cast<double>(n * nj);
  return fit;
}

}  // namespace motionprior::body::makehuman
