// File: motion_import.h
//
// One entry point from a capture file to a SkeletonMotion, whatever its
// format: BVH (.bvh, .bvh.gz) or Acclaim AMC (.amc, .amc.gz, with its ASF
// skeleton found beside it or in ../asf when not given). Used by the import
// tool, the corpus builder and the benchmark.
#ifndef MOTIONPRIOR_CORE_MOTION_MOTION_IMPORT_H_
#define MOTIONPRIOR_CORE_MOTION_MOTION_IMPORT_H_

#include <map>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "core/motion/asf_amc_import.h"
#include "core/motion/skeleton_motion.h"

namespace motionprior::motion {

enum class MotionFormat { kAuto, kBvh, kAmc, kAmass };

// "bvh", "amc", "npz"/"amass" or "" (auto); InvalidArgument otherwise.
absl::StatusOr<MotionFormat> ParseMotionFormat(absl::string_view name);
// From the file name (".bvh[.gz]", ".amc[.gz]", ".npz").
MotionFormat FormatFromPath(const std::string& path);

// The ASF skeleton of an AMC file: the .asf (in the AMC's folder or ../asf)
// whose name is the longest prefix of the AMC's name ("HDM_bd.asf" for
// "HDM_bd_kick_001_120.amc.gz", "02.asf" for "02_01.amc").
absl::StatusOr<std::string> FindAsfForAmc(const std::string& amc_path);

// Reads BVH or AMC files; caches parsed ASF skeletons across calls.
class SkeletonMotionReader {
 public:
  // `asf_path` empty: FindAsfForAmc. `fps` > 0 overrides the file's rate
  // (AMC files have none: 120 unless given).
  absl::StatusOr<SkeletonMotion> Read(const std::string& path, MotionFormat format = MotionFormat::kAuto,
                                      const std::string& asf_path = "", double fps = 0.0);

 private:
  std::map<std::string, std::shared_ptr<const AsfSkeleton>> asf_cache_;
};

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_MOTION_IMPORT_H_
