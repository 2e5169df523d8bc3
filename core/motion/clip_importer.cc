#include "core/motion/clip_importer.h"

#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"

namespace motionprior::motion {

absl::StatusOr<SkeletonMotion> ClipImporter::ReadSkeleton(const ClipRequest& request) {
  return reader_.Read(request.path, request.format, request.asf_path, request.fps);
}

absl::StatusOr<BodyMotion> ClipImporter::Import(const ClipRequest& request, RetargetSummary* summary,
                                                RetargetTrace* trace) {
  const MotionFormat format = request.format == MotionFormat::kAuto ? FormatFromPath(request.path) : request.format;
  if (format == MotionFormat::kAmass) {
    AmassImportOptions options = amass_;
    if (request.fps > 0) options.fps = request.fps;
    MP_ASSIGN_OR_RETURN(BodyMotion motion, ReadAmass(request.path, *target_, options));
    if (summary != nullptr) {
      *summary = RetargetSummary{};
      summary->source = request.path;
      summary->rig = "amass";
      summary->frames = motion.num_frames();
      summary->fps = motion.fps;
    }
    return motion;
  }
  MP_ASSIGN_OR_RETURN(const JointMap* map, maps_->Find(request.rig));
  MP_ASSIGN_OR_RETURN(SkeletonMotion skeleton, ReadSkeleton(request));
  RetargetOptions options = retarget_;
  if (request.fps > 0) options.fps = request.fps;
  return Retarget(skeleton, *map, *target_, options, summary, trace);
}

}  // namespace motionprior::motion
