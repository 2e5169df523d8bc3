// File: lbs.h
//
// Linear blend skinning in the SMPL formulation, batched over sequences (B)
// and frames (T), differentiable with respect to every input:
//
//   v_shaped = v_template + shapedirs . beta                         [B, V, 3]
//   J_rest   = J_regressor . v_shaped                                [B, J, 3]
//   v_posed  = v_shaped + posedirs . (R_1..J-1 - I)     (if posedirs) [B, T, V, 3]
//   G_j      = FK(R, J_rest)           world_from_joint for joint j
//   v        = sum_j w_vj * G_j * [I | -J_rest_j] * v_posed + gamma
//
// The vertex blend runs in the sparse kernel of lbs_kernel.h; the dense
// formulation (every vertex weighs all J transforms) stays as
// LinearBlendSkinningReference, which tests compare against.
//
// Callers go through BodyModel (body_model.h), which validates inputs.
#ifndef MOTIONPRIOR_CORE_BODY_LBS_H_
#define MOTIONPRIOR_CORE_BODY_LBS_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <vector>

#include "core/body/lbs_kernel.h"

namespace motionprior::body {

struct SkinningInputs {
  at::Tensor shaped_vertices;  // v_shaped, [B, V, 3].
  at::Tensor rest_joints;      // J_rest, [B, J, 3].
  at::Tensor pose_offsets;     // posedirs term [B, T, V, 3], or undefined when the model has none.
  at::Tensor local_rotations;  // [B, T, J, 3, 3].
  at::Tensor translation;      // gamma, [B, T, 3].
  at::Tensor weights;          // [V, J], rows sum to 1.
  // `weights` in sparse form, same dtype (BodyModel caches it). When
  // undefined, LinearBlendSkinning derives it from `weights` on each call.
  SparseSkinningWeights sparse_weights;
};

struct SkinnedBody {
  at::Tensor vertices;  // [B, T, V, 3]; undefined when not requested.
  at::Tensor joints;    // posed joint positions, [B, T, J, 3].
};

// Skins the body. With `compute_vertices` false only the joints are computed
// (forward kinematics), which is what joint-space losses need.
SkinnedBody LinearBlendSkinning(const SkinningInputs& inputs, const std::vector<int64_t>& parents,
                                bool compute_vertices);

// The same with dense weights and ATen operations only: a matrix product
// [V, 4J] x [4J, 3T] per sequence without pose offsets, per-vertex
// transforms with them. Several times slower; the reference for tests.
SkinnedBody LinearBlendSkinningReference(const SkinningInputs& inputs, const std::vector<int64_t>& parents,
                                         bool compute_vertices);

}  // namespace motionprior::body

#endif  // MOTIONPRIOR_CORE_BODY_LBS_H_
