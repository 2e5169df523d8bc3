#include "core/completion/synthetic_clouds.h"

#include <torch/torch.h>

#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::completion {

absl::StatusOr<at::Tensor> MotionVertices(const body::BodyModel& body, const motion::BodyMotion& motion) {
  MP_RETURN_IF_ERROR(motion::ValidateBodyMotion(motion));
  return CatchTorchErrors("MotionVertices", [&]() -> absl::StatusOr<at::Tensor> {
    torch::NoGradGuard no_grad;
    const at::Tensor smpl = motion::ModelledToSmplRotations(motion.rotations.to(at::kFloat).unsqueeze(0));
    const int64_t s = std::min<int64_t>(motion.betas.size(0), body.num_betas());
    MP_ASSIGN_OR_RETURN(body::PosedBody posed,
                        body.Pose(motion.betas.narrow(0, 0, s).to(at::kFloat).unsqueeze(0),
                                  smpl.narrow(2, 0, std::min<int64_t>(smpl.size(2), body.num_joints())),
                                  motion.translation.to(at::kFloat).unsqueeze(0)));
    return posed.vertices[0].contiguous();
  });
}

absl::StatusOr<PointCloudSequence> SampleMotionClouds(const body::BodyModel& body, const motion::BodyMotion& motion,
                                                      const geometry::SurfaceSamplingOptions& options) {
  MP_ASSIGN_OR_RETURN(at::Tensor vertices, MotionVertices(body, motion));
  MP_ASSIGN_OR_RETURN(at::Tensor points, geometry::SampleSurface(vertices, body.data().faces, options));
  PointCloudSequence clouds;
  const at::Tensor t = motion.timestamps.to(at::kDouble).contiguous();
  for (int64_t f = 0; f < points.size(0); ++f) {
    clouds.points.push_back(points[f].contiguous());
    clouds.timestamps.push_back(t[f].item<double>());
  }
  return clouds;
}

}  // namespace motionprior::completion
