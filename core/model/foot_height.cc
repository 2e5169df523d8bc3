#include "core/model/foot_height.h"

#include <torch/torch.h>

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::model {

at::Tensor LowestFootJointHeights(const at::Tensor& joints) {
  const at::Tensor feet = torch::tensor({static_cast<int64_t>(body::kLeftAnkle), static_cast<int64_t>(body::kRightAnkle),
                                         static_cast<int64_t>(body::kLeftFoot), static_cast<int64_t>(body::kRightFoot)});
  return joints.index_select(1, feet).select(2, 1).amin(1);
}

absl::StatusOr<double> MedianFootHeight(const at::Tensor& joints) {
  if (!joints.defined() || joints.dim() != 3 || joints.size(0) < 1 || joints.size(1) < body::kSmplNumBodyJoints ||
      joints.size(2) != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat("joints: [frames >= 1, >= ", body::kSmplNumBodyJoints, ", 3] expected"));
  }
  return CatchTorchErrors("MedianFootHeight", [&]() -> absl::StatusOr<double> {
    const at::Tensor heights = LowestFootJointHeights(joints.to(torch::kDouble));
    if (!torch::isfinite(heights).all().item<bool>()) {
      return absl::InvalidArgumentError("joints: the foot joints' positions must be finite");
    }
    // The lower median: a value of the motion itself, as for the corpus below.
    return heights.median().item<double>();
  });
}

absl::StatusOr<double> TypicalFootHeight(const JointRig& rig, const std::vector<motion::BodyMotion>& motions) {
  if (motions.empty()) return absl::InvalidArgumentError("TypicalFootHeight: no motions");
  std::vector<double> medians;
  for (const motion::BodyMotion& m : motions) {
    at::Tensor joints;
    MP_RETURN_IF_ERROR(CatchTorchErrors("TypicalFootHeight", [&]() -> absl::Status {
      joints = rig.PosedJoints(m.betas, m.rotations, m.translation);
      return absl::OkStatus();
    }));
    MP_ASSIGN_OR_RETURN(const double median, MedianFootHeight(joints));
    medians.push_back(median);
  }
  std::nth_element(medians.begin(), medians.begin() + (medians.size() - 1) / 2, medians.end());
  return medians[(medians.size() - 1) / 2];
}

}  // namespace motionprior::model
