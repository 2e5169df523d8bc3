#include "core/motion/mesh_export.h"

#include <ATen/ATen.h>

#include <filesystem>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/body/mesh_io.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::motion {

absl::Status MeshSequenceOptions::Validate() const {
  if (every_nth < 1) return absl::InvalidArgumentError("MeshSequenceOptions.every_nth must be >= 1");
  if (batch_frames < 1) return absl::InvalidArgumentError("MeshSequenceOptions.batch_frames must be >= 1");
  if (extension != ".obj" && extension != ".ply") {
    return absl::InvalidArgumentError("MeshSequenceOptions.extension must be .obj or .ply");
  }
  return absl::OkStatus();
}

absl::StatusOr<int64_t> WriteMeshSequence(const std::string& dir, const BodyMotion& motion,
                                          const body::BodyModel& model, const MeshSequenceOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) return absl::PermissionDeniedError(absl::StrCat(dir, ": cannot create (", error.message(), ")"));
  const at::Tensor frames = at::arange(0, motion.num_frames(), options.every_nth, at::kLong);
  int64_t written = 0;
  for (int64_t begin = 0; begin < frames.size(0); begin += options.batch_frames) {
    const int64_t count = std::min<int64_t>(options.batch_frames, frames.size(0) - begin);
    const at::Tensor index = frames.narrow(0, begin, count);
    absl::StatusOr<body::PosedBody> posed = CatchTorchErrors("WriteMeshSequence", [&]() {
      const at::Tensor rotations = ModelledToSmplRotations(motion.rotations.index_select(0, index)).unsqueeze(0);
      return model.Pose(motion.betas.unsqueeze(0), rotations, motion.translation.index_select(0, index).unsqueeze(0));
    });
    if (!posed.ok()) return posed.status();
    for (int64_t i = 0; i < count; ++i) {
      const int64_t frame = index[i].item<int64_t>();
      const std::string path = absl::StrFormat("%s/%s_%05d%s", dir, options.prefix, frame, options.extension);
      MP_RETURN_IF_ERROR(body::WriteMesh(path, posed->vertices[0][i], model.data().faces));
      ++written;
    }
  }
  return written;
}

}  // namespace motionprior::motion
