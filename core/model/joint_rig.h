// File: joint_rig.h
//
// JointRig: the 22 body joints of a body model reduced to what posing them
// needs, for serving decoded motions with joint positions:
// - rest positions as an affine function of the betas, J(beta) = J_regressor
//   (v_template + shapedirs beta), folded once into [22 x 3] + [22 x 3, S];
// - the parents, and which of them the prior rotates (the other joints stay
//   at rest, as in motion::ModelledToSmplRotations).
// Posing is then plain forward kinematics, a few thousand flops per frame,
// where BodyJoints (losses.h, the differentiable training path) builds the
// rest mesh for the betas and regresses every joint from all vertices with
// per-joint tensor operations (~0.8 ms for 31 frames). Same positions to
// round-off; computed in double.
#ifndef MOTIONPRIOR_CORE_MODEL_JOINT_RIG_H_
#define MOTIONPRIOR_CORE_MODEL_JOINT_RIG_H_

#include <ATen/core/Tensor.h>

#include <array>
#include <cstdint>
#include <vector>

#include "core/body/body_model.h"
#include "core/body/smpl_skeleton.h"

namespace motionprior::model {

class JointRig {
 public:
  // `body` must have at least the 22 SMPL body joints.
  static JointRig FromBodyModel(const body::BodyModel& body);

  // Posed positions [n, 22, 3] (float, metres) of the modelled-joint
  // rotations [n, 20, 6] (6D, orthonormalized) and root displacement [n, 3]
  // on the body with betas [S] (coefficients beyond the model's are
  // ignored, as in BodyJoints).
  at::Tensor PosedJoints(const at::Tensor& betas, const at::Tensor& rotations, const at::Tensor& translation) const;

 private:
  static constexpr int64_t kJoints = body::kSmplNumBodyJoints;
  std::array<double, kJoints * 3> rest_template_{};
  std::vector<double> shape_dirs_;  // [22 * 3, num_betas_], row-major.
  int64_t num_betas_ = 0;
  std::array<int64_t, kJoints> parents_{};
  std::array<int64_t, kJoints> modelled_slot_{};  // Index into the 20 rotations, or -1 (stays at rest).
};

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_JOINT_RIG_H_
