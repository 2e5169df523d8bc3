// File: skeleton_motion.h
//
// SkeletonMotion: a motion on the source skeleton of a capture file, exactly as
// the file states it, before retargeting (importers produce it, retarget.h
// consumes it).
//
// Conventions:
// - Joints in tree order (parents[j] < j, parents[0] = -1). End Sites of BVH
//   files and the far ends of leaf ASF bones are joints too, named
//   "<parent>_end", with no channels, so every bone has a direction.
// - offsets[j]: joint j's origin in its parent's frame at zero rotation, in
//   file units (metres_per_unit converts; 0 when the file does not say).
// - Frame f, joint j: local rotation parent_from_joint (v' = R v). The root's
//   world position is root_positions[f] (offset already added).
// - Optional per-joint translation channels of non-root joints are added to
//   the offset (joint_translations, T*J entries, or empty).
// - fps is the rate the motion was sampled at (a manifest may override the
//   file's header).
//
// Plain Eigen (no tensors): importers and the retargeting solver run per frame
// and per joint, where small fixed-size matrices are far faster than tensors.
#ifndef MOTIONPRIOR_CORE_MOTION_SKELETON_MOTION_H_
#define MOTIONPRIOR_CORE_MOTION_SKELETON_MOTION_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/string_view.h"

namespace motionprior::motion {

struct SkeletonMotion {
  std::string source;               // File name, for messages.
  std::vector<std::string> names;   // [J]
  std::vector<int64_t> parents;     // [J]
  std::vector<Eigen::Vector3d> offsets;  // [J], file units.
  double fps = 0.0;
  double metres_per_unit = 0.0;     // 0: unknown (the joint map supplies it).
  int64_t num_frames = 0;
  // [T * J], frame-major: local_rotations[f * J + j].
  std::vector<Eigen::Matrix3d> local_rotations;
  std::vector<Eigen::Vector3d> root_positions;       // [T], file units.
  std::vector<Eigen::Vector3d> joint_translations;   // [T * J] or empty.

  int64_t num_joints() const { return static_cast<int64_t>(names.size()); }
  const Eigen::Matrix3d& rotation(int64_t frame, int64_t joint) const {
    return local_rotations[frame * num_joints() + joint];
  }
  std::optional<int64_t> FindJoint(absl::string_view name) const;
};

// World transforms of every joint at one frame.
struct SkeletonPose {
  std::vector<Eigen::Matrix3d> rotations;  // world_from_joint, [J].
  std::vector<Eigen::Vector3d> positions;  // joint origins, [J], file units.
};

// Checks sizes, the parent order and finiteness; errors name the source.
absl::Status ValidateSkeletonMotion(const SkeletonMotion& motion);

// Forward kinematics of one frame.
void ComputePose(const SkeletonMotion& motion, int64_t frame, SkeletonPose* pose);
// Forward kinematics with given local rotations (e.g. the zero pose) and the
// root at `root_position`.
void ComputePoseWith(const SkeletonMotion& motion, const std::vector<Eigen::Matrix3d>& local_rotations,
                     const Eigen::Vector3d& root_position, SkeletonPose* pose);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_SKELETON_MOTION_H_
