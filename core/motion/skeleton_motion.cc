#include "core/motion/skeleton_motion.h"

#include <cmath>

#include "absl/strings/str_cat.h"

namespace motionprior::motion {

std::optional<int64_t> SkeletonMotion::FindJoint(absl::string_view name) const {
  for (int64_t j = 0; j < num_joints(); ++j) {
    if (names[j] == name) return j;
  }
  return std::nullopt;
}

absl::Status ValidateSkeletonMotion(const SkeletonMotion& m) {
  const int64_t joints = m.num_joints();
  if (joints == 0) return absl::InvalidArgumentError(absl::StrCat(m.source, ": the skeleton has no joints"));
  if (static_cast<int64_t>(m.parents.size()) != joints || static_cast<int64_t>(m.offsets.size()) != joints) {
    return absl::InvalidArgumentError(absl::StrCat(m.source, ": names, parents and offsets differ in size"));
  }
  if (m.parents[0] != -1) return absl::InvalidArgumentError(absl::StrCat(m.source, ": joint 0 must be the root"));
  for (int64_t j = 1; j < joints; ++j) {
    if (m.parents[j] < 0 || m.parents[j] >= j) {
      return absl::InvalidArgumentError(absl::StrCat(m.source, ": joint '", m.names[j], "' has parent ", m.parents[j],
                                                     ", expected one in [0, ", j, ")"));
    }
  }
  if (m.num_frames <= 0) return absl::InvalidArgumentError(absl::StrCat(m.source, ": the motion has no frames"));
  if (static_cast<int64_t>(m.local_rotations.size()) != m.num_frames * joints ||
      static_cast<int64_t>(m.root_positions.size()) != m.num_frames ||
      (!m.joint_translations.empty() && static_cast<int64_t>(m.joint_translations.size()) != m.num_frames * joints)) {
    return absl::InvalidArgumentError(
        absl::StrCat(m.source, ": per-frame arrays do not match ", m.num_frames, " frames x ", joints, " joints"));
  }
  if (!(m.fps > 0.0) || !std::isfinite(m.fps)) {
    return absl::InvalidArgumentError(absl::StrCat(m.source, ": frame rate ", m.fps, " is not positive"));
  }
  for (int64_t f = 0; f < m.num_frames; ++f) {
    if (!m.root_positions[f].allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(m.source, ": frame ", f, ": root position is not finite"));
    }
    for (int64_t j = 0; j < joints; ++j) {
      if (!m.rotation(f, j).allFinite()) {
        return absl::InvalidArgumentError(
            absl::StrCat(m.source, ": frame ", f, ", joint '", m.names[j], "': rotation is not finite"));
      }
    }
  }
  return absl::OkStatus();
}

void ComputePoseWith(const SkeletonMotion& m, const std::vector<Eigen::Matrix3d>& local_rotations,
                     const Eigen::Vector3d& root_position, SkeletonPose* pose) {
  const int64_t joints = m.num_joints();
  pose->rotations.resize(joints);
  pose->positions.resize(joints);
  pose->rotations[0] = local_rotations[0];
  pose->positions[0] = root_position;
  for (int64_t j = 1; j < joints; ++j) {
    const int64_t p = m.parents[j];
    pose->rotations[j] = pose->rotations[p] * local_rotations[j];
    pose->positions[j] = pose->positions[p] + pose->rotations[p] * m.offsets[j];
  }
}

void ComputePose(const SkeletonMotion& m, int64_t frame, SkeletonPose* pose) {
  const int64_t joints = m.num_joints();
  pose->rotations.resize(joints);
  pose->positions.resize(joints);
  const Eigen::Matrix3d* local = &m.local_rotations[frame * joints];
  const Eigen::Vector3d* extra = m.joint_translations.empty() ? nullptr : &m.joint_translations[frame * joints];
  pose->rotations[0] = local[0];
  pose->positions[0] = m.root_positions[frame];
  for (int64_t j = 1; j < joints; ++j) {
    const int64_t p = m.parents[j];
    pose->rotations[j] = pose->rotations[p] * local[j];
    const Eigen::Vector3d offset = extra ? Eigen::Vector3d(m.offsets[j] + extra[j]) : m.offsets[j];
    pose->positions[j] = pose->positions[p] + pose->rotations[p] * offset;
  }
}

}  // namespace motionprior::motion
