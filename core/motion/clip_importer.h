// File: clip_importer.h
//
// One clip from a file to a BodyMotion on a body model: read (BVH, AMC or
// AMASS), look up the rig's joint map, retarget (or take AMASS poses
// directly). Shared by motionprior-import, the corpus builder and the
// benchmark.
#ifndef MOTIONPRIOR_CORE_MOTION_CLIP_IMPORTER_H_
#define MOTIONPRIOR_CORE_MOTION_CLIP_IMPORTER_H_

#include <string>

#include "absl/status/statusor.h"
#include "core/motion/amass_import.h"
#include "core/motion/joint_map.h"
#include "core/motion/motion_import.h"
#include "core/motion/retarget.h"

namespace motionprior::motion {

struct ClipRequest {
  std::string path;
  MotionFormat format = MotionFormat::kAuto;
  std::string rig;       // Joint map name; unused for AMASS.
  double fps = 0.0;      // > 0 overrides the file's rate (the manifest's true fps).
  std::string asf_path;  // AMC only; empty: found beside the file.
};

class ClipImporter {
 public:
  // `maps` and `target` must outlive the importer (not owned).
  ClipImporter(const JointMapLibrary* maps, const RetargetTarget* target, RetargetOptions retarget = {},
               AmassImportOptions amass = {})
      : maps_(maps), target_(target), retarget_(retarget), amass_(amass) {}

  // `summary` (optional) receives the retargeting report (empty for AMASS),
  // `trace` (optional) the source as retargeted (Retarget; untouched for
  // AMASS, which is not retargeted).
  absl::StatusOr<BodyMotion> Import(const ClipRequest& request, RetargetSummary* summary = nullptr,
                                    RetargetTrace* trace = nullptr);
  // The source skeleton motion only (BVH / AMC).
  absl::StatusOr<SkeletonMotion> ReadSkeleton(const ClipRequest& request);

 private:
  const JointMapLibrary* maps_;
  const RetargetTarget* target_;
  RetargetOptions retarget_;
  AmassImportOptions amass_;
  SkeletonMotionReader reader_;
};

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_CLIP_IMPORTER_H_
