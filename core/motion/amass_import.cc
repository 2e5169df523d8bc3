#include "core/motion/amass_import.h"

#include <ATen/ATen.h>

#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/io/npy_tensor.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::motion {

absl::Status AmassImportOptions::Validate() const {
  if (num_betas < 0) return absl::InvalidArgumentError("AmassImportOptions.num_betas must be >= 0");
  if (!(fps >= 0)) return absl::InvalidArgumentError("AmassImportOptions.fps must be >= 0");
  return absl::OkStatus();
}

absl::StatusOr<BodyMotion> ParseAmass(const io::NpzArchive& archive, const RetargetTarget& target,
                                      const AmassImportOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  const std::string& src = archive.source;
  MP_ASSIGN_OR_RETURN(const io::NpyArray* poses_array, archive.Get("poses"));
  MP_ASSIGN_OR_RETURN(const io::NpyArray* trans_array, archive.Get("trans"));
  MP_ASSIGN_OR_RETURN(at::Tensor poses, io::NpyToFloat64(*poses_array, src + ":poses", {-1, -1}));
  const int64_t frames = poses.size(0);
  MP_ASSIGN_OR_RETURN(at::Tensor trans, io::NpyToFloat64(*trans_array, src + ":trans", {frames, 3}));
  if (poses.size(1) < body::kSmplNumBodyJoints * 3 || poses.size(1) % 3 != 0) {
    return absl::InvalidArgumentError(absl::StrCat(src, ":poses has ", poses.size(1),
                                                   " columns, expected 3 per joint for >= 22 joints (66, 72, 156)"));
  }
  if (frames < 2) return absl::InvalidArgumentError(absl::StrCat(src, ": fewer than 2 frames"));
  double fps = options.fps;
  if (fps <= 0) {
    const io::NpyArray* rate = archive.Find("mocap_framerate");
    if (rate == nullptr) rate = archive.Find("mocap_frame_rate");
    if (rate == nullptr) {
      return absl::InvalidArgumentError(absl::StrCat(src, ": no mocap_framerate / mocap_frame_rate (give fps)"));
    }
    MP_ASSIGN_OR_RETURN(at::Tensor r, io::NpyToFloat64(*rate, src + ":mocap_framerate"));
    if (r.numel() != 1 || !(r.item<double>() > 0)) {
      return absl::InvalidArgumentError(absl::StrCat(src, ": mocap_framerate must be one positive number"));
    }
    fps = r.item<double>();
  }
  const int64_t s = std::min<int64_t>(options.num_betas, target.num_betas);
  Eigen::VectorXd betas = Eigen::VectorXd::Zero(s);
  if (options.use_file_betas && s > 0) {
    if (const io::NpyArray* b = archive.Find("betas")) {
      MP_ASSIGN_OR_RETURN(at::Tensor file_betas, io::NpyToFloat64(*b, src + ":betas"));
      file_betas = file_betas.reshape({-1});
      for (int64_t i = 0; i < std::min<int64_t>(s, file_betas.numel()); ++i) betas[i] = file_betas[i].item<double>();
    }
  }
  const Eigen::Vector3d pelvis = target.RestJoints(betas)[0];
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  if (options.z_up) axes << 1, 0, 0, 0, 0, 1, 0, -1, 0;

  return CatchTorchErrors("ParseAmass", [&]() -> absl::StatusOr<BodyMotion> {
    const at::Tensor p = poses.contiguous(), t = trans.contiguous();
    const double* pd = p.data_ptr<double>();
    const double* td = t.data_ptr<double>();
    const auto& modelled = body::ModelledJoints();
    std::vector<float> rot6d(frames * body::kNumModelledJoints * 6), gamma(frames * 3), times(frames);
    for (int64_t f = 0; f < frames; ++f) {
      for (int64_t i = 0; i < body::kNumModelledJoints; ++i) {
        const double* a = pd + f * p.size(1) + modelled[i] * 3;
        const Eigen::Vector3d v(a[0], a[1], a[2]);
        Eigen::Matrix3d r = v.norm() > 1e-12 ? Eigen::AngleAxisd(v.norm(), v.normalized()).toRotationMatrix()
                                              : Eigen::Matrix3d::Identity();
        if (i == 0) r = axes * r;
        for (int k = 0; k < 3; ++k) {
          rot6d[(f * body::kNumModelledJoints + i) * 6 + k] = static_cast<float>(r(k, 0));
          rot6d[(f * body::kNumModelledJoints + i) * 6 + 3 + k] = static_cast<float>(r(k, 1));
        }
      }
      const Eigen::Vector3d g = axes * (pelvis + Eigen::Vector3d(td[f * 3], td[f * 3 + 1], td[f * 3 + 2])) - pelvis;
      for (int k = 0; k < 3; ++k) gamma[f * 3 + k] = static_cast<float>(g[k]);
      times[f] = static_cast<float>(f / fps);
    }
    BodyMotion m;
    std::vector<float> b(betas.data(), betas.data() + s);
    m.betas = at::tensor(b, at::kFloat).reshape({s});
    m.rotations = at::from_blob(rot6d.data(), {frames, body::kNumModelledJoints, 6}, at::kFloat).clone();
    m.translation = at::from_blob(gamma.data(), {frames, 3}, at::kFloat).clone();
    m.timestamps = at::from_blob(times.data(), {frames}, at::kFloat).clone();
    m.fps = fps;
    m.name = src;
    MP_RETURN_IF_ERROR(ValidateBodyMotion(m));
    return m;
  });
}

absl::StatusOr<BodyMotion> ReadAmass(const std::string& path, const RetargetTarget& target,
                                     const AmassImportOptions& options) {
  MP_ASSIGN_OR_RETURN(io::NpzArchive archive, io::ReadNpz(path));
  return ParseAmass(archive, target, options);
}

}  // namespace motionprior::motion
