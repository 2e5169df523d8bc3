// File: bvh_import.h
//
// Biovision BVH import: any hierarchy, any channel order per joint (position
// and rotation channels in any order, any subset), CRLF or LF, tabs, frame
// times without a leading zero (".0083333"), End Sites (kept as "<parent>_end"
// joints), zero-length joints, gzip-compressed files. Rotation channels are
// degrees and compose in channel order: "Zrotation Xrotation Yrotation" is
// R = Rz * Rx * Ry. A joint's position channels are added to its OFFSET.
//
// Errors name the file and line and say what was expected: a wrong number of
// values on a frame line, NaN, a truncated file, a missing brace.
//
//   MP_ASSIGN_OR_RETURN(SkeletonMotion m, ReadBvh("cmu_mb/02_01.bvh.gz"));
#ifndef MOTIONPRIOR_CORE_MOTION_BVH_IMPORT_H_
#define MOTIONPRIOR_CORE_MOTION_BVH_IMPORT_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "core/motion/skeleton_motion.h"

namespace motionprior::motion {

// Parses BVH text; `source` names it in messages.
absl::StatusOr<SkeletonMotion> ParseBvh(absl::string_view text, absl::string_view source);
// Reads a .bvh or .bvh.gz file.
absl::StatusOr<SkeletonMotion> ReadBvh(const std::string& path);

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_BVH_IMPORT_H_
