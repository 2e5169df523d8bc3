#include "core/body/lbs.h"

#include <ATen/ATen.h>

#include "core/geometry/kinematics.h"

namespace motionprior::body {
namespace {

// [B, T, J, 3, 4] skinning transforms G_j * [I | -J_rest_j].
at::Tensor SkinningTransforms(const geometry::WorldTransforms& world, const at::Tensor& rest_joints) {
  const at::Tensor rest = rest_joints.unsqueeze(1).unsqueeze(-1);  // [B, 1, J, 3, 1]
  const at::Tensor t = world.translations.unsqueeze(-1) - at::matmul(world.rotations, rest);
  return at::cat({world.rotations, t}, -1);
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

}  // namespace

SkinnedBody LinearBlendSkinning(const SkinningInputs& inputs, const std::vector<int64_t>& parents,
                                bool compute_vertices) {
  const at::Tensor local_translations = geometry::RestJointsToLocalTranslations(inputs.rest_joints, parents);
  const geometry::WorldTransforms world =
      geometry::ForwardKinematics(inputs.local_rotations, local_translations.unsqueeze(1), parents);
  SkinnedBody out;
  out.joints = world.translations + inputs.translation.unsqueeze(-2);
  if (!compute_vertices) return out;

  const at::Tensor transforms = SkinningTransforms(world, inputs.rest_joints);
  at::Tensor vertices;
  if (inputs.pose_offsets.defined()) {
    vertices = SkinPerFrame(inputs.shaped_vertices.unsqueeze(1) + inputs.pose_offsets, inputs.weights, transforms);
  } else {
    vertices = SkinSharedRestPose(inputs.shaped_vertices, inputs.weights, transforms);
  }
  out.vertices = vertices + inputs.translation.unsqueeze(-2);
  return out;
}

}  // namespace motionprior::body
