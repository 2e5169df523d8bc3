#include "core/motion/resample.h"

#include <ATen/ATen.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::motion {
namespace {

Eigen::Quaterniond SixDToQuaternion(const float* six) {
  const Eigen::Vector3d c0 = Eigen::Vector3d(six[0], six[1], six[2]).normalized();
  Eigen::Vector3d c1(six[3], six[4], six[5]);
  c1 = (c1 - c1.dot(c0) * c0).normalized();
  Eigen::Matrix3d r;
  r.col(0) = c0;
  r.col(1) = c1;
  r.col(2) = c0.cross(c1);
  return Eigen::Quaterniond(r);
}

void QuaternionToSixD(const Eigen::Quaterniond& q, float* six) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  for (int a = 0; a < 3; ++a) {
    six[a] = static_cast<float>(r(a, 0));
    six[3 + a] = static_cast<float>(r(a, 1));
  }
}

}  // namespace

absl::StatusOr<BodyMotion> ResampleAt(const BodyMotion& motion, const at::Tensor& timestamps) {
  MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
  return CatchTorchErrors("ResampleAt", [&]() -> absl::StatusOr<BodyMotion> {
    if (timestamps.dim() != 1 || timestamps.size(0) == 0) {
      return absl::InvalidArgumentError("ResampleAt: timestamps must be a non-empty [T] tensor");
    }
    const at::Tensor src_t = motion.timestamps.to(at::kDouble).contiguous();
    const at::Tensor dst_t = timestamps.to(at::kDouble).contiguous();
    const at::Tensor src_r = motion.rotations.to(at::kFloat).contiguous();
    const at::Tensor src_g = motion.translation.to(at::kFloat).contiguous();
    const int64_t n = src_t.size(0), m = dst_t.size(0), joints = body::kNumModelledJoints;
    const double* st = src_t.data_ptr<double>();
    const double* dt = dst_t.data_ptr<double>();
    for (int64_t i = 1; i < m; ++i) {
      if (!(dt[i] > dt[i - 1])) return absl::InvalidArgumentError("ResampleAt: timestamps must increase strictly");
    }
    at::Tensor rotations = at::empty({m, joints, 6}, at::kFloat);
    at::Tensor translation = at::empty({m, 3}, at::kFloat);
    const float* r = src_r.data_ptr<float>();
    const float* g = src_g.data_ptr<float>();
    float* out_r = rotations.data_ptr<float>();
    float* out_g = translation.data_ptr<float>();
    int64_t k = 0;
    for (int64_t i = 0; i < m; ++i) {
      const double t = std::clamp(dt[i], st[0], st[n - 1]);
      while (k + 1 < n - 1 && st[k + 1] <= t) ++k;
      const int64_t k1 = std::min(k + 1, n - 1);
      const double span = st[k1] - st[k];
      const double w = span > 0 ? std::clamp((t - st[k]) / span, 0.0, 1.0) : 0.0;
      if (w == 0.0 || w == 1.0) {
        const int64_t src = w == 0.0 ? k : k1;
        std::copy(r + src * joints * 6, r + (src + 1) * joints * 6, out_r + i * joints * 6);
      } else {
        for (int64_t j = 0; j < joints; ++j) {
          const Eigen::Quaterniond a = SixDToQuaternion(r + (k * joints + j) * 6);
          const Eigen::Quaterniond b = SixDToQuaternion(r + (k1 * joints + j) * 6);
          QuaternionToSixD(a.slerp(w, b), out_r + (i * joints + j) * 6);  // Eigen takes the shorter arc.
        }
      }
      for (int a = 0; a < 3; ++a) out_g[i * 3 + a] = static_cast<float>((1 - w) * g[k * 3 + a] + w * g[k1 * 3 + a]);
    }
    BodyMotion out;
    out.betas = motion.betas;
    out.rotations = rotations;
    out.translation = translation;
    out.timestamps = timestamps.to(at::kFloat).contiguous();
    out.fps = 0.0;
    out.name = motion.name;
    return out;
  });
}

absl::StatusOr<BodyMotion> ResampleToFps(const BodyMotion& motion, double fps) {
  if (!(fps > 0) || !std::isfinite(fps)) return absl::InvalidArgumentError(absl::StrCat("ResampleToFps: fps ", fps));
  MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
  const double t0 = motion.timestamps[0].item<double>();
  const double duration = motion.duration();
  const int64_t count = static_cast<int64_t>(std::floor(duration * fps + 1e-6)) + 1;
  std::vector<double> times(count);
  for (int64_t i = 0; i < count; ++i) times[i] = t0 + i / fps;
  MP_ASSIGN_OR_RETURN(BodyMotion out, ResampleAt(motion, at::tensor(times, at::kDouble)));
  out.fps = fps;
  return out;
}

}  // namespace motionprior::motion
