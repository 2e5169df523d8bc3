#include "core/geometry/kinematics.h"

#include <ATen/ATen.h>
#include <c10/util/Exception.h>

#include "absl/strings/str_cat.h"

namespace motionprior::geometry {

absl::Status ValidateParents(const std::vector<int64_t>& parents) {
  if (parents.empty()) return absl::InvalidArgumentError("skeleton has no joints");
  if (parents[0] != -1) {
    return absl::InvalidArgumentError(absl::StrCat("joint 0 must be the root (parent -1), has parent ", parents[0]));
  }
  for (size_t j = 1; j < parents.size(); ++j) {
    if (parents[j] < 0 || parents[j] >= static_cast<int64_t>(j)) {
      return absl::InvalidArgumentError(
          absl::StrCat("joint ", j, " has parent ", parents[j], "; parents must come before their children"));
    }
  }
  return absl::OkStatus();
}

WorldTransforms ForwardKinematics(const at::Tensor& local_rotations, const at::Tensor& local_translations,
                                  const std::vector<int64_t>& parents) {
  const int64_t num_joints = static_cast<int64_t>(parents.size());
  TORCH_CHECK_VALUE(local_rotations.dim() >= 3 && local_rotations.size(-3) == num_joints &&
                        local_rotations.size(-1) == 3 && local_rotations.size(-2) == 3,
                    "local rotations must be [..., ", num_joints, ", 3, 3], got ", local_rotations.sizes());
  TORCH_CHECK_VALUE(local_translations.dim() >= 2 && local_translations.size(-2) == num_joints &&
                        local_translations.size(-1) == 3,
                    "local translations must be [..., ", num_joints, ", 3], got ", local_translations.sizes());
  // Broadcast the batch shapes once so every per-joint tensor has the same shape.
  std::vector<int64_t> batch_r(local_rotations.sizes().begin(), local_rotations.sizes().end() - 3);
  std::vector<int64_t> batch_t(local_translations.sizes().begin(), local_translations.sizes().end() - 2);
  const std::vector<int64_t> batch = at::infer_size(batch_r, batch_t);
  std::vector<int64_t> r_shape = batch, t_shape = batch;
  r_shape.insert(r_shape.end(), {num_joints, 3, 3});
  t_shape.insert(t_shape.end(), {num_joints, 3});
  const at::Tensor rotations = local_rotations.expand(r_shape);
  const at::Tensor translations = local_translations.expand(t_shape);

  std::vector<at::Tensor> world_r(num_joints), world_t(num_joints);
  for (int64_t j = 0; j < num_joints; ++j) {
    const at::Tensor r = rotations.select(-3, j);
    const at::Tensor t = translations.select(-2, j);
    const int64_t p = parents[j];
    if (p < 0) {
      world_r[j] = r;
      world_t[j] = t;
    } else {
      world_r[j] = at::matmul(world_r[p], r);
      world_t[j] = world_t[p] + at::matmul(world_r[p], t.unsqueeze(-1)).squeeze(-1);
    }
  }
  return {at::stack(world_r, -3), at::stack(world_t, -2)};
}

at::Tensor RestJointsToLocalTranslations(const at::Tensor& rest_joints, const std::vector<int64_t>& parents) {
  const int64_t num_joints = static_cast<int64_t>(parents.size());
  TORCH_CHECK_VALUE(rest_joints.dim() >= 2 && rest_joints.size(-2) == num_joints && rest_joints.size(-1) == 3,
                    "rest joints must be [..., ", num_joints, ", 3], got ", rest_joints.sizes());
  std::vector<int64_t> parent_index(parents.begin(), parents.end());
  parent_index[0] = 0;
  const at::Tensor index = at::tensor(parent_index, at::TensorOptions().dtype(at::kLong));
  at::Tensor parent_positions = rest_joints.index_select(-2, index);
  // The root's "parent position" is the origin.
  const at::Tensor is_root = at::zeros({num_joints, 1}, rest_joints.options().dtype(at::kBool));
  is_root[0] = true;
  parent_positions = at::where(is_root, at::zeros_like(parent_positions), parent_positions);
  return rest_joints - parent_positions;
}

}  // namespace motionprior::geometry
