#include "core/motion/body_motion.h"

#include <ATen/ATen.h>

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"

namespace motionprior::motion {
namespace {

at::Tensor ModelledIndex() {
  const auto& joints = body::ModelledJoints();
  return at::tensor(std::vector<int64_t>(joints.begin(), joints.end()), at::kLong);
}

absl::Status CheckFinite(const at::Tensor& t, absl::string_view field) {
  if (t.numel() == 0) return absl::OkStatus();
  const at::Tensor bad = ~at::isfinite(t).reshape({t.size(0), -1}).all(1);
  if (bad.any().item<bool>()) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": NaN or infinite value at index ", bad.nonzero()[0][0].item<int64_t>()));
  }
  return absl::OkStatus();
}

}  // namespace

BodyMotion EvenlySpacedFrames(const BodyMotion& motion, int64_t max_frames) {
  if (motion.num_frames() <= std::max<int64_t>(max_frames, 2)) return motion;
  BodyMotion subset = motion;
  const at::Tensor index = at::linspace(0, motion.num_frames() - 1, std::max<int64_t>(max_frames, 2))
                               .round()
                               .to(at::kLong);
  subset.rotations = motion.rotations.index_select(0, index);
  subset.translation = motion.translation.index_select(0, index);
  subset.timestamps = motion.timestamps.index_select(0, index);
  return subset;
}

double BodyMotion::duration() const {
  if (num_frames() < 2) return 0.0;
  return (timestamps[-1] - timestamps[0]).item<double>();
}

absl::Status ValidateBodyMotion(const BodyMotion& motion) {
  const std::string prefix = motion.name.empty() ? "motion" : motion.name;
  if (!motion.timestamps.defined() || motion.timestamps.dim() != 1 || motion.timestamps.size(0) == 0) {
    return absl::InvalidArgumentError(absl::StrCat(prefix, ": timestamps must be a non-empty [T] tensor"));
  }
  const int64_t frames = motion.timestamps.size(0);
  if (!motion.rotations.defined() || motion.rotations.dim() != 3 || motion.rotations.size(0) != frames ||
      motion.rotations.size(1) != body::kNumModelledJoints || motion.rotations.size(2) != 6) {
    return absl::InvalidArgumentError(absl::StrCat(prefix, ": rotations must be [", frames, ", ",
                                                   body::kNumModelledJoints, ", 6]"));
  }
  if (!motion.translation.defined() || motion.translation.dim() != 2 || motion.translation.size(0) != frames ||
      motion.translation.size(1) != 3) {
    return absl::InvalidArgumentError(absl::StrCat(prefix, ": translation must be [", frames, ", 3]"));
  }
  if (!motion.betas.defined() || motion.betas.dim() != 1) {
    return absl::InvalidArgumentError(absl::StrCat(prefix, ": betas must be a [S] tensor"));
  }
  for (const auto& [t, field] : {std::pair{&motion.timestamps, "timestamps"}, std::pair{&motion.rotations, "rotations"},
                                 std::pair{&motion.translation, "translation"}}) {
    if (absl::Status s = CheckFinite(*t, absl::StrCat(prefix, ": ", field)); !s.ok()) return s;
  }
  if (absl::Status s = CheckFinite(motion.betas.unsqueeze(0), absl::StrCat(prefix, ": betas")); !s.ok()) return s;
  if (frames > 1) {
    const at::Tensor steps = motion.timestamps.narrow(0, 1, frames - 1) - motion.timestamps.narrow(0, 0, frames - 1);
    const at::Tensor bad = steps <= 0;
    if (bad.any().item<bool>()) {
      const int64_t i = bad.nonzero()[0][0].item<int64_t>() + 1;
      return absl::InvalidArgumentError(absl::StrCat(prefix, ": timestamps must increase strictly; frame ", i, " at ",
                                                     motion.timestamps[i].item<double>(), " s follows ",
                                                     motion.timestamps[i - 1].item<double>(), " s"));
    }
  }
  return absl::OkStatus();
}

at::Tensor ModelledToSmplRotations(const at::Tensor& rotations_6d) {
  TORCH_CHECK_VALUE(rotations_6d.dim() >= 2 && rotations_6d.size(-2) == body::kNumModelledJoints &&
                        rotations_6d.size(-1) == 6,
                    "modelled rotations must be [..., 20, 6], got ", rotations_6d.sizes());
  const at::Tensor matrices = geometry::SixDToMatrix(rotations_6d);  // [..., 20, 3, 3]
  std::vector<int64_t> shape(rotations_6d.sizes().begin(), rotations_6d.sizes().end() - 2);
  shape.insert(shape.end(), {body::kSmplNumJoints, 3, 3});
  at::Tensor full = at::eye(3, matrices.options()).expand(shape).clone();
  return full.index_copy(-3, ModelledIndex().to(matrices.device()), matrices);
}

}  // namespace motionprior::motion
