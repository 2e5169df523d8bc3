#include "core/model/motion_batch.h"

#include <ATen/ATen.h>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::model {

at::Tensor MotionBatch::valid() const { return (~padding).to(at::kFloat); }

std::pair<at::Tensor, at::Tensor> RotateRootAboutVertical(const at::Tensor& rotations, const at::Tensor& translation,
                                                          const at::Tensor& angle) {
  const at::Tensor c = angle.cos(), s = angle.sin();
  // R_y(a) (x, y, z) = (c x + s z, y, -s x + c z) on [..., 3].
  auto rotate = [&](const at::Tensor& v) {
    const at::Tensor x = v.select(-1, 0), y = v.select(-1, 1), z = v.select(-1, 2);
    return at::stack({c * x + s * z, y, -s * x + c * z}, -1);
  };
  const at::Tensor root = rotations.select(-2, 0);
  const at::Tensor turned = at::cat({rotate(root.narrow(-1, 0, 3)), rotate(root.narrow(-1, 3, 3))}, -1);
  const int64_t joints = rotations.size(-2);
  return {at::cat({turned.unsqueeze(-2), rotations.narrow(-2, 1, joints - 1)}, -2), rotate(translation)};
}

at::Tensor RootHeading(const at::Tensor& root_six_d) {
  // Forward = R * (0, 0, 1) = the third column = first x second column.
  const at::Tensor forward = at::cross(root_six_d.narrow(-1, 0, 3), root_six_d.narrow(-1, 3, 3), -1);
  return at::atan2(forward.select(-1, 0), forward.select(-1, 2));
}

absl::StatusOr<MotionBatch> MakeMotionBatch(const std::vector<const motion::BodyMotion*>& motions,
                                            int64_t num_betas) {
  if (motions.empty()) return absl::InvalidArgumentError("MakeMotionBatch: no motions");
  int64_t max_frames = 0;
  for (const motion::BodyMotion* m : motions) {
    MP_RETURN_IF_ERROR(motion::ValidateBodyMotion(*m));
    if (m->num_frames() < 2 || m->duration() <= 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(m->name.empty() ? "motion" : m->name, ": needs at least 2 frames spanning a positive duration"));
    }
    max_frames = std::max(max_frames, m->num_frames());
  }
  return CatchTorchErrors("MakeMotionBatch", [&]() -> absl::StatusOr<MotionBatch> {
    const int64_t b = static_cast<int64_t>(motions.size());
    MotionBatch batch;
    batch.rotations = at::zeros({b, max_frames, 20, 6}, at::kFloat);
    batch.translation = at::zeros({b, max_frames, 3}, at::kFloat);
    batch.tau = at::zeros({b, max_frames}, at::kFloat);
    batch.padding = at::ones({b, max_frames}, at::kBool);
    batch.betas = at::zeros({b, num_betas}, at::kFloat);
    batch.duration = at::zeros({b}, at::kFloat);
    batch.start_time = at::zeros({b}, at::kFloat);
    batch.origin = at::zeros({b, 3}, at::kFloat);
    batch.heading = at::zeros({b}, at::kFloat);
    for (int64_t i = 0; i < b; ++i) {
      const motion::BodyMotion& m = *motions[i];
      const int64_t n = m.num_frames();
      const at::Tensor t = m.timestamps.to(at::kDouble);
      const double t0 = t[0].item<double>();
      const double duration = (t[n - 1] - t0).item<double>();
      batch.tau[i].narrow(0, 0, n).copy_((t - t0) / duration);
      batch.padding[i].narrow(0, 0, n).fill_(false);
      at::Tensor origin = m.translation[0].to(at::kFloat).clone();
      origin[1] = 0.0f;
      const at::Tensor heading = RootHeading(m.rotations[0][0].to(at::kFloat));
      auto [rotations, translation] =
          RotateRootAboutVertical(m.rotations.to(at::kFloat), m.translation.to(at::kFloat) - origin, -heading);
      batch.rotations[i].narrow(0, 0, n).copy_(rotations);
      batch.translation[i].narrow(0, 0, n).copy_(translation);
      batch.origin[i].copy_(origin);
      batch.heading[i] = heading;
      const int64_t s = std::min<int64_t>(num_betas, m.betas.size(0));
      if (s > 0) batch.betas[i].narrow(0, 0, s).copy_(m.betas.narrow(0, 0, s));
      batch.duration[i] = duration;
      batch.start_time[i] = t0;
      if (n < max_frames) {
        // Padded frames repeat the last real one, so nothing downstream sees
        // garbage even before masking.
        batch.rotations[i].narrow(0, n, max_frames - n).copy_(batch.rotations[i][n - 1].expand({max_frames - n, 20, 6}));
        batch.translation[i].narrow(0, n, max_frames - n).copy_(batch.translation[i][n - 1].expand({max_frames - n, 3}));
        batch.tau[i].narrow(0, n, max_frames - n).fill_(1.0f);
      }
    }
    return batch;
  });
}

}  // namespace motionprior::model
