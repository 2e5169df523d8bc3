// File: kinematics.h
//
// Forward kinematics over a kinematic tree given as a parent array.
//
// Joint j's local transform parent_from_joint = [R_j | t_j]: R_j its local
// rotation, t_j its origin in the parent's frame (for the root: in the world).
// world_from_joint(j) = world_from_joint(parent(j)) * parent_from_joint(j).
// Parents must precede children (parents[j] < j), with parents[0] = -1;
// ValidateParents checks this once where a skeleton enters the program.
#ifndef MOTIONPRIOR_CORE_GEOMETRY_KINEMATICS_H_
#define MOTIONPRIOR_CORE_GEOMETRY_KINEMATICS_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <vector>

#include "absl/status/status.h"

namespace motionprior::geometry {

// OK when `parents` describes a tree with joint 0 as the only root and every
// parent before its child.
absl::Status ValidateParents(const std::vector<int64_t>& parents);

struct WorldTransforms {
  at::Tensor rotations;     // world_from_joint rotations, [..., J, 3, 3].
  at::Tensor translations;  // joint origins in the world, [..., J, 3].
};

// local_rotations [..., J, 3, 3] and local_translations [..., J, 3] (broadcast
// against each other) -> world transforms of every joint.
WorldTransforms ForwardKinematics(const at::Tensor& local_rotations, const at::Tensor& local_translations,
                                  const std::vector<int64_t>& parents);

// Rest-pose joint positions [..., J, 3] -> local translations [..., J, 3]:
// the root keeps its position, every other joint its offset from its parent.
at::Tensor RestJointsToLocalTranslations(const at::Tensor& rest_joints, const std::vector<int64_t>& parents);

}  // namespace motionprior::geometry

#endif  // MOTIONPRIOR_CORE_GEOMETRY_KINEMATICS_H_
