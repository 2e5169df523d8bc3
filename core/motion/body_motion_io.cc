#include "core/motion/body_motion_io.h"

#include <ATen/ATen.h>

#include "absl/strings/str_cat.h"
#include "core/io/npy_tensor.h"
#include "core/io/npz.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::motion {

absl::Status WriteBodyMotionNpz(const std::string& path, const BodyMotion& motion) {
  MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
  return CatchTorchErrors("WriteBodyMotionNpz", [&]() -> absl::Status {
    std::map<std::string, io::NpyArray> arrays;
    arrays["betas"] = io::TensorToNpy(motion.betas.to(at::kFloat));
    arrays["rotations"] = io::TensorToNpy(motion.rotations.to(at::kFloat));
    arrays["translation"] = io::TensorToNpy(motion.translation.to(at::kFloat));
    arrays["timestamps"] = io::TensorToNpy(motion.timestamps.to(at::kFloat));
    arrays["fps"] = io::NpyArray::FromFloat64({1}, &motion.fps);
    arrays["name"] = io::NpyArray::FromString(motion.name);
    return io::WriteNpz(path, arrays, /*compress=*/true);
  });
}

absl::StatusOr<BodyMotion> ReadBodyMotionNpz(const std::string& path) {
  MP_ASSIGN_OR_RETURN(io::NpzArchive archive, io::ReadNpz(path));
  BodyMotion m;
  for (auto [key, field] : {std::pair{"betas", &m.betas}, std::pair{"rotations", &m.rotations},
                            std::pair{"translation", &m.translation}, std::pair{"timestamps", &m.timestamps}}) {
    MP_ASSIGN_OR_RETURN(const io::NpyArray* a, archive.Get(key));
    MP_ASSIGN_OR_RETURN(at::Tensor t, io::NpyToFloat64(*a, absl::StrCat(path, ":", key)));
    *field = t.to(at::kFloat);
  }
  if (const io::NpyArray* fps = archive.Find("fps")) {
    MP_ASSIGN_OR_RETURN(at::Tensor t, io::NpyToFloat64(*fps, path + ":fps"));
    if (t.numel() == 1) m.fps = t.item<double>();
  }
  if (const io::NpyArray* name = archive.Find("name")) m.name = name->StringAt(0);
  MP_RETURN_IF_ERROR(ValidateBodyMotion(m));
  return m;
}

}  // namespace motionprior::motion
