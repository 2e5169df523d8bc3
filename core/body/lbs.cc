#include "core/body/lbs.h"

#include <ATen/ATen.h>


namespace motionprior::body {
namespace {

struct Transforms {
  at::Tensor world_rotations;  // G_R, world_from_joint rotations [B, T, J, 3, 3].
  at::Tensor skinning;         // A_j = G_j * [I | -J_rest_j], [B, T, J, 3, 4].
};

// The skinning transforms by the recursion
//   A_R_j = A_R_p * R_j,   A_t_j = A_t_p + A_R_p * (J_j - R_j * J_j),
// rather than G_j composed with a translation by -J_j: at rest (R = I) every
// A_t_j is then exactly zero, so the rest pose reproduces the template to the
// last bit, and round-off does not grow with the depth of the tree.
Transforms SkinningTransforms(const at::Tensor& local_rotations, const at::Tensor& rest_joints,
                              const std::vector<int64_t>& parents) {
  const int64_t num_joints = static_cast<int64_t>(parents.size());
  const int64_t frames = local_rotations.size(1);
  std::vector<at::Tensor> rotations(num_joints), translations(num_joints);
  // unbind, not select per joint: the backward of J selects zero-fills and
  // adds J gradients the size of the whole input (9 % of a training step).
  const std::vector<at::Tensor> local = local_rotations.unbind(2);  // J x [B, T, 3, 3]
  const std::vector<at::Tensor> rest = rest_joints.unbind(1);       // J x [B, 3]
  for (int64_t j = 0; j < num_joints; ++j) {
    const at::Tensor& r = local[j];
    const at::Tensor joint = rest[j].unsqueeze(1).expand({-1, frames, -1});  // [B, T, 3]
    const at::Tensor about_joint = joint - at::matmul(r, joint.unsqueeze(-1)).squeeze(-1);
    const int64_t p = parents[j];
    if (p < 0) {
      rotations[j] = r;
      translations[j] = about_joint;
    } else {
      rotations[j] = at::matmul(rotations[p], r);
      translations[j] = translations[p] + at::matmul(rotations[p], about_joint.unsqueeze(-1)).squeeze(-1);
    }
  }
  Transforms out;
  out.world_rotations = at::stack(rotations, 2);
  out.skinning = at::cat({out.world_rotations, at::stack(translations, 2).unsqueeze(-1)}, -1);
  return out;
}

// Without pose offsets every frame of a sequence skins the same rest vertices,
// so the blend folds into one matrix product per sequence:
//   v[t, v, a] = sum_{j,c} (w_vj * vh_vc) * A[t, j, a, c]
// with vh the homogeneous vertex. This avoids materializing per-vertex
// transforms ([B*T, V, 12], ~0.5 GB for 16 x 100 frames), which dominated time.
at::Tensor SkinSharedRestPose(const at::Tensor& shaped_vertices, const at::Tensor& weights,
                              const at::Tensor& transforms) {
  const int64_t batch = transforms.size(0), frames = transforms.size(1), joints = transforms.size(2);
  const int64_t num_vertices = shaped_vertices.size(1);
  const at::Tensor homogeneous = at::cat({shaped_vertices, at::ones_like(shaped_vertices.narrow(-1, 0, 1))}, -1);
  // phi[b, v, j*4 + c] = w_vj * vh_vc                                  [B, V, 4J]
  const at::Tensor phi =
      (weights.unsqueeze(0).unsqueeze(-1) * homogeneous.unsqueeze(2)).reshape({batch, num_vertices, joints * 4});
  // a[b, j*4 + c, t*3 + a] = A[b, t, j, a, c]                           [B, 4J, 3T]
  const at::Tensor a = transforms.permute({0, 2, 4, 1, 3}).reshape({batch, joints * 4, frames * 3});
  return at::bmm(phi, a).view({batch, num_vertices, frames, 3}).permute({0, 2, 1, 3});
}

at::Tensor SkinPerFrame(const at::Tensor& posed_vertices, const at::Tensor& weights, const at::Tensor& transforms) {
  const int64_t batch = transforms.size(0), frames = transforms.size(1), joints = transforms.size(2);
  const int64_t num_vertices = posed_vertices.size(2);
  // Per-vertex transforms [B*T, V, 3, 4].
  const at::Tensor per_vertex =
      at::matmul(weights, transforms.reshape({batch * frames, joints, 12})).view({batch, frames, num_vertices, 3, 4});
  const at::Tensor rotation = per_vertex.narrow(-1, 0, 3);
  const at::Tensor offset = per_vertex.select(-1, 3);
  return at::matmul(rotation, posed_vertices.unsqueeze(-1)).squeeze(-1) + offset;
}

// Posed joint j = A_j applied to its rest position = A_t_j + A_R_j * J_j.
at::Tensor PosedJoints(const Transforms& transforms, const SkinningInputs& inputs) {
  const at::Tensor rest = inputs.rest_joints.unsqueeze(1).unsqueeze(-1);  // [B, 1, J, 3, 1]
  return transforms.skinning.select(-1, 3) + at::matmul(transforms.world_rotations, rest).squeeze(-1) +
         inputs.translation.unsqueeze(-2);
}

}  // namespace

SkinnedBody LinearBlendSkinning(const SkinningInputs& inputs, const std::vector<int64_t>& parents,
                                bool compute_vertices) {
  const Transforms transforms = SkinningTransforms(inputs.local_rotations, inputs.rest_joints, parents);
  SkinnedBody out;
  out.joints = PosedJoints(transforms, inputs);
  if (!compute_vertices) return out;
  const SparseSkinningWeights sparse = inputs.sparse_weights.defined()
                                           ? inputs.sparse_weights
                                           : SparseSkinningWeights::FromDense(inputs.weights);
  const at::Tensor rest = inputs.pose_offsets.defined() ? inputs.shaped_vertices.unsqueeze(1) + inputs.pose_offsets
                                                        : inputs.shaped_vertices.unsqueeze(1);
  out.vertices = SkinVertices(rest, transforms.skinning, inputs.translation, sparse);
  return out;
}

SkinnedBody LinearBlendSkinningReference(const SkinningInputs& inputs, const std::vector<int64_t>& parents,
                                         bool compute_vertices) {
  const Transforms transforms = SkinningTransforms(inputs.local_rotations, inputs.rest_joints, parents);
  SkinnedBody out;
  out.joints = PosedJoints(transforms, inputs);
  if (!compute_vertices) return out;

  at::Tensor vertices;
  if (inputs.pose_offsets.defined()) {
    vertices = SkinPerFrame(inputs.shaped_vertices.unsqueeze(1) + inputs.pose_offsets, inputs.weights,
                            transforms.skinning);
  } else {
    vertices = SkinSharedRestPose(inputs.shaped_vertices, inputs.weights, transforms.skinning);
  }
  out.vertices = vertices + inputs.translation.unsqueeze(-2);
  return out;
}

}  // namespace motionprior::body
