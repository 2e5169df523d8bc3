// File: asf_amc_import.h
//
// Acclaim ASF (skeleton) / AMC (motion) import, as written by Vicon for the
// CMU and HDM05 databases.
//
// ASF: `:units` (length scale: metres = value * 0.0254 / length; angle deg or
// rad), `:root` (order of its six dofs, axis order), `:bonedata` (per bone:
// direction in the world rest frame, length, `axis ax ay az ORDER` = the bone
// frame C, dof list) and `:hierarchy`. AMC: an optional header (any bytes,
// e.g. the Latin-1 byte of HDM05 files), `:FULLY-SPECIFIED`, `:DEGREES` /
// `:RADIANS`, then per frame its number and one line per bone with values in
// that bone's dof order. Bones missing from a frame keep zero rotation.
//
// SkeletonMotion mapping: joint 0 is the root; every bone b becomes a joint at
// the bone's start (its parent bone's end), named like the bone, with local
// rotation L = C * M * C^-1, M the dof rotations applied in dof order (first
// dof innermost, i.e. "rx ry rz" gives M = Rz * Ry * Rx); leaf bones get a
// "<bone>_end" joint at their far end. Offsets are in the world rest frame, as
// the ASF states them.
#ifndef MOTIONPRIOR_CORE_MOTION_ASF_AMC_IMPORT_H_
#define MOTIONPRIOR_CORE_MOTION_ASF_AMC_IMPORT_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/motion/skeleton_motion.h"

namespace motionprior::motion {

struct AsfBone {
  std::string name;
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();  // Unit, world rest frame.
  double length = 0.0;                                  // ASF units.
  Eigen::Matrix3d axis = Eigen::Matrix3d::Identity();   // C: world_from_bone frame.
  std::vector<int> dofs;  // Per dof: 0..2 rotation X/Y/Z, 3..5 translation X/Y/Z.
  int64_t parent = -1;    // Index into bones; -1 for the root's children.
};

struct AsfSkeleton {
  std::string source;
  double metres_per_unit = 0.0254 / 0.45;
  bool degrees = true;
  std::vector<int> root_dofs = {3, 4, 5, 0, 1, 2};  // TX TY TZ RX RY RZ
  Eigen::Matrix3d root_axis = Eigen::Matrix3d::Identity();
  Eigen::Vector3d root_position = Eigen::Vector3d::Zero();
  std::vector<AsfBone> bones;  // In hierarchy order (parents first).
};

absl::StatusOr<AsfSkeleton> ParseAsf(absl::string_view text, absl::string_view source);
absl::StatusOr<AsfSkeleton> ReadAsf(const std::string& path);
// Parses AMC text against `skeleton`; `source` names it in messages.
absl::StatusOr<SkeletonMotion> ParseAmc(absl::string_view text, const AsfSkeleton& skeleton,
                                        absl::string_view source, double fps = 120.0);
absl::StatusOr<SkeletonMotion> ReadAmc(const std::string& path, const AsfSkeleton& skeleton, double fps = 120.0);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_ASF_AMC_IMPORT_H_
