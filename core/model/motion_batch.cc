#include "core/model/motion_batch.h"

#include <ATen/ATen.h>

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::model {

at::Tensor MotionBatch::valid() const { return (~padding).to(at::kFloat); }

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
    for (int64_t i = 0; i < b; ++i) {
      const motion::BodyMotion& m = *motions[i];
      const int64_t n = m.num_frames();
      const at::Tensor t = m.timestamps.to(at::kDouble);
      const double t0 = t[0].item<double>();
      const double duration = (t[n - 1] - t0).item<double>();
      batch.tau[i].narrow(0, 0, n).copy_((t - t0) / duration);
      batch.padding[i].narrow(0, 0, n).fill_(false);
      batch.rotations[i].narrow(0, 0, n).copy_(m.rotations);
      at::Tensor origin = m.translation[0].to(at::kFloat).clone();
      origin[1] = 0.0f;
      batch.translation[i].narrow(0, 0, n).copy_(m.translation.to(at::kFloat) - origin);
      batch.origin[i].copy_(origin);
      const int64_t s = std::min<int64_t>(num_betas, m.betas.size(0));
      if (s > 0) batch.betas[i].narrow(0, 0, s).copy_(m.betas.narrow(0, 0, s));
      batch.duration[i] = duration;
      batch.start_time[i] = t0;
      if (n < max_frames) {
        // Padded frames repeat the last real one, so nothing downstream sees
        // garbage even before masking.
        batch.rotations[i].narrow(0, n, max_frames - n).copy_(m.rotations[n - 1].expand({max_frames - n, 20, 6}));
        batch.translation[i].narrow(0, n, max_frames - n).copy_(batch.translation[i][n - 1].expand({max_frames - n, 3}));
        batch.tau[i].narrow(0, n, max_frames - n).fill_(1.0f);
      }
    }
    return batch;
  });
}

}  // namespace motionprior::model
