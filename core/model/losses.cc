#include "core/model/losses.h"

#include <torch/torch.h>

#include "core/body/lbs.h"
#include "core/body/smpl_skeleton.h"
#include "core/model/motion_prior.h"
#include "core/motion/body_motion.h"

namespace motionprior::model {
namespace {

// Mean over valid frames of a per-frame quantity [B, n].
torch::Tensor MaskedMean(const torch::Tensor& per_frame, const torch::Tensor& valid) {
  return (per_frame * valid).sum() / valid.sum().clamp_min(1.0);
}

}  // namespace

at::Tensor BodyJoints(const body::BodyModel& body, const at::Tensor& betas, const at::Tensor& rotations,
                      const at::Tensor& translation) {
  // Only the joints are needed, and the model's rest joints are linear in
  // beta (J(beta) = R (T + S beta) = R T + (R S) beta): posing the 22 body
  // joints from that joint-space basis is BodyModel::Forward's joint output
  // to round-off without shaping a mesh, and runs on whatever device the
  // rotations are on (the body model's arrays stay on the CPU in float64).
  constexpr int64_t kJoints = body::kSmplNumBodyJoints;
  const body::BodyModelData& d = body.data();
  const at::ScalarType dtype = rotations.scalar_type();
  const at::TensorOptions options = rotations.options();
  const at::Tensor regressor = d.j_regressor.narrow(0, 0, kJoints);  // [22, V]
  const int64_t s = std::min<int64_t>(betas.size(-1), body.num_betas());
  at::Tensor rest = at::matmul(regressor, d.v_template).to(options).expand({betas.size(0), kJoints, 3});
  if (s > 0) {
    const at::Tensor dirs =
        at::matmul(regressor, d.shapedirs.narrow(2, 0, s).reshape({body.num_vertices(), 3 * s})).to(options);
    rest = rest + at::matmul(betas.narrow(-1, 0, s).to(dtype), dirs.view({kJoints * 3, s}).t()).view({-1, kJoints, 3});
  }
  body::SkinningInputs inputs;
  inputs.rest_joints = rest;
  inputs.local_rotations = motion::ModelledToSmplRotations(rotations).narrow(2, 0, kJoints);  // [B, n, 22, 3, 3]
  inputs.translation = translation.to(dtype);
  const std::vector<int64_t> parents(d.parents.begin(), d.parents.begin() + kJoints);
  return body::LinearBlendSkinning(inputs, parents, /*compute_vertices=*/false).joints;
}

LossTerms ComputeLosses(const MotionPriorImpl& model, const MotionBatch& target, const EncoderOutput& encoded,
                        const DecoderOutput& decoded, const LossWeights& weights, const body::BodyModel* body) {
  const torch::Tensor valid = target.valid();
  LossTerms terms;
  terms.rotation = MaskedMean((decoded.rotations - target.rotations).square().sum({-1, -2}), valid);
  terms.translation = MaskedMean((decoded.translation - target.translation).square().sum(-1), valid);

  // Per primitive, weighted by its own Gaussian mask.
  const torch::Tensor rot_err =
      (decoded.primitive_rotations - target.rotations.unsqueeze(1)).square().sum({-1, -2});  // [B, m, n]
  const torch::Tensor trans_err =
      weights.translation * (decoded.primitive_translation - target.translation.unsqueeze(1)).square().sum(-1);
  terms.segment = MaskedMean((decoded.gaussians * (rot_err + trans_err)).mean(1), valid);

  const torch::Tensor log_var = 2.0 * encoded.log_sigma;
  terms.kl = (0.5 * (encoded.mu.square() + log_var.exp() - 1.0 - log_var)).sum(-1).mean();
  const double m = static_cast<double>(model.options.num_primitives);
  terms.reg = (decoded.durations - 1.0 / m).square().sum(-1).mean();

  terms.total = terms.rotation + weights.translation * terms.translation + weights.segment * terms.segment + weights.kl * terms.kl +
                weights.reg * terms.reg;
  if (body != nullptr) {
    const torch::Tensor predicted = BodyJoints(*body, target.betas, decoded.rotations, decoded.translation);
    const torch::Tensor truth = BodyJoints(*body, target.betas, target.rotations, target.translation).detach();
    terms.joints = MaskedMean((predicted - truth).square().sum({-1, -2}), valid);
    if (weights.joints_3d > 0) terms.total = terms.total + weights.joints_3d * terms.joints;
  }
  return terms;
}

}  // namespace motionprior::model
