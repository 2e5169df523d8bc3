#include "core/motion/augment.h"

#include <ATen/ATen.h>

#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::motion {
namespace {

absl::Status CheckPelvis(const at::Tensor& pelvis_rest) {
  if (!pelvis_rest.defined() || pelvis_rest.numel() != 3) {
    return absl::InvalidArgumentError("pelvis_rest must hold 3 numbers (the rest pelvis position, metres)");
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<BodyMotion> MirrorLeftRight(const BodyMotion& motion, const at::Tensor& pelvis_rest) {
  MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
  MP_RETURN_IF_ERROR(CheckPelvis(pelvis_rest));
  return CatchTorchErrors("MirrorLeftRight", [&]() -> absl::StatusOr<BodyMotion> {
    // Mirror permutation within the 20 modelled joints.
    const auto& modelled = body::ModelledJoints();
    const auto& mirror = body::SmplMirrorJoints();
    std::vector<int64_t> permutation;
    for (int64_t joint : modelled) {
      const int64_t other = mirror[joint];
      permutation.push_back(std::find(modelled.begin(), modelled.end(), other) - modelled.begin());
    }
    const at::Tensor index = at::tensor(permutation, at::kLong);
    // M R M on the 6D columns: entry (a, c) flips sign when exactly one of a,
    // c is the x axis. Columns 0 and 1 of R are stored; c = 0 is x.
    const at::Tensor sign = at::tensor({1.f, -1.f, -1.f, -1.f, 1.f, 1.f}, motion.rotations.options());
    BodyMotion out = motion;
    out.rotations = (motion.rotations.index_select(1, index) * sign).contiguous();
    const at::Tensor pelvis = pelvis_rest.reshape({3}).to(motion.translation.options());
    // Pelvis world p = J + gamma mirrors to M p; gamma' = M (J + gamma) - J.
    const at::Tensor m = at::tensor({-1.f, 1.f, 1.f}, motion.translation.options());
    out.translation = ((pelvis + motion.translation) * m - pelvis).contiguous();
    return out;
  });
}

absl::StatusOr<BodyMotion> RotateAboutVertical(const BodyMotion& motion, double angle, const at::Tensor& pelvis_rest) {
  MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
  MP_RETURN_IF_ERROR(CheckPelvis(pelvis_rest));
  if (!std::isfinite(angle)) return absl::InvalidArgumentError("RotateAboutVertical: angle is not finite");
  return CatchTorchErrors("RotateAboutVertical", [&]() -> absl::StatusOr<BodyMotion> {
    const at::Tensor turn =
        geometry::AxisRotationMatrix(at::tensor(angle, at::kDouble), 'Y').to(at::kFloat).reshape({3, 3});
    BodyMotion out = motion;
    const at::Tensor root = geometry::SixDToMatrix(motion.rotations.select(1, 0));  // [T, 3, 3]
    at::Tensor rotations = motion.rotations.clone();
    rotations.select(1, 0).copy_(geometry::MatrixToSixD(at::matmul(turn, root)));
    out.rotations = rotations;
    const at::Tensor pelvis = pelvis_rest.reshape({1, 3}).to(at::kFloat);
    out.translation = (at::matmul(pelvis + motion.translation, turn.t()) - pelvis).contiguous();
    return out;
  });
}

absl::StatusOr<BodyMotion> ScaleSpeed(const BodyMotion& motion, double factor) {
  MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
  if (!(factor > 0) || !std::isfinite(factor)) {
    return absl::InvalidArgumentError(absl::StrCat("ScaleSpeed: factor ", factor, " must be positive"));
  }
  BodyMotion out = motion;
  out.timestamps = (motion.timestamps / factor).contiguous();
  out.fps = motion.fps * factor;
  return out;
}

absl::StatusOr<BodyMotion> OffsetJointRotations(const BodyMotion& motion, const at::Tensor& offsets) {
  MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
  const int64_t joints = motion.rotations.size(1);
  if (!offsets.defined() || offsets.dim() != 3 || offsets.size(0) != joints || offsets.size(1) != 3 ||
      offsets.size(2) != 3) {
    return absl::InvalidArgumentError(absl::StrCat("OffsetJointRotations: offsets must be [", joints, ", 3, 3]"));
  }
  return CatchTorchErrors("OffsetJointRotations", [&]() -> absl::StatusOr<BodyMotion> {
    const at::Tensor o = offsets.to(motion.rotations.options());
    const at::Tensor identity = at::eye(3, o.options());
    if (!at::allclose(o[0], identity, 0.0, 1e-6)) {
      return absl::InvalidArgumentError("OffsetJointRotations: the root's offset must be the identity");
    }
    const at::Tensor deviation = at::matmul(o, o.transpose(1, 2)) - identity;
    if (deviation.abs().max().item<float>() > 1e-4f) {
      return absl::InvalidArgumentError("OffsetJointRotations: offsets must be rotation matrices");
    }
    BodyMotion out = motion;
    out.rotations = geometry::MatrixToSixD(at::matmul(geometry::SixDToMatrix(motion.rotations), o)).contiguous();
    return out;
  });
}

}  // namespace motionprior::motion
