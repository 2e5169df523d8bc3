#include "core/completion/pose_prior.h"

#include <torch/torch.h>

#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::completion {
namespace {

constexpr int64_t kPoseJoints = body::kNumModelledJoints - 1;  // all but the root
constexpr int64_t kPoseDims = kPoseJoints * 6;

at::Tensor PoseVectors(const at::Tensor& rotations) {
  return rotations.narrow(-2, 1, kPoseJoints).reshape({-1, kPoseDims});
}

}  // namespace

at::Tensor GaussianPosePrior::Energy(const at::Tensor& rotations) const {
  const at::Tensor centred = PoseVectors(rotations) - mean;  // [N, 114]
  return torch::matmul(centred, precision_factor).pow(2).sum(1);
}

absl::StatusOr<GaussianPosePrior> FitGaussianPosePrior(const std::vector<motion::BodyMotion>& clips,
                                                       double variance_floor) {
  if (!(variance_floor > 0) || !std::isfinite(variance_floor)) {
    return absl::InvalidArgumentError("FitGaussianPosePrior: variance_floor must be positive");
  }
  std::vector<at::Tensor> poses;
  int64_t frames = 0;
  for (const motion::BodyMotion& clip : clips) {
    MP_RETURN_IF_ERROR(motion::ValidateBodyMotion(clip));
    poses.push_back(PoseVectors(clip.rotations.to(at::kDouble)));
    frames += clip.num_frames();
  }
  if (frames < 1000) {
    return absl::InvalidArgumentError(
        absl::StrCat("FitGaussianPosePrior: ", frames, " frames are too few for a ", kPoseDims, "-dimensional Gaussian"));
  }
  return CatchTorchErrors("FitGaussianPosePrior", [&]() -> absl::StatusOr<GaussianPosePrior> {
    torch::NoGradGuard no_grad;
    const at::Tensor x = torch::cat(poses);  // [N, 114] double
    const at::Tensor mean = x.mean(0);
    const at::Tensor centred = x - mean;
    const at::Tensor covariance = torch::matmul(centred.t(), centred) / (frames - 1) +
                                  variance_floor * torch::eye(kPoseDims, torch::kDouble);
    // precision = L L^T with L = (C^-1)^T for the Cholesky factor C C^T = covariance.
    const at::Tensor cholesky = torch::linalg_cholesky(covariance);
    const at::Tensor inverse = torch::linalg_solve_triangular(cholesky, torch::eye(kPoseDims, torch::kDouble),
                                                               /*upper=*/false, /*left=*/true,
                                                               /*unitriangular=*/false);
    GaussianPosePrior prior;
    prior.mean = mean.to(torch::kFloat).contiguous();
    prior.precision_factor = inverse.t().to(torch::kFloat).contiguous();
    prior.frames = frames;
    return prior;
  });
}

}  // namespace motionprior::completion
