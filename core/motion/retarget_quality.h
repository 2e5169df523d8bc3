// File: retarget_quality.h
//
// What a retargeted clip is worth, per clip, beyond its bone directions
// (RetargetSummary): the result judged against the source's own motion
// (issue 19's quality report).
//
// - Feet. A source foot is in contact where it is near its lowest height in
//   the clip and nearly still (foot_contacts.h). During those frames
//   the result's foot should be as still as the source's (scaled by the
//   displacement scale): "skating" is the result's horizontal foot speed
//   there. The result's floor is y = 0 (the body model's convention): its
//   lowest mesh vertex below it is floor penetration, above it during
//   contacts the feet float.
// - Joint limits of the result's local rotations: each joint's angle from
//   rest against a generous anatomical bound, and knees and elbows bent the
//   wrong way (hyperextension about their hinge axis).
// - Rotation jumps: a joint turning more than `jump_degrees` in 1/30 s (the
//   corpus's 30 fps step) is a target no smooth decoder can follow. Each is
//   traced to the source when the source joint's own rotation jumps too;
//   otherwise the retargeting made it.
//
//   RetargetSummary summary;
//   RetargetTrace trace;
//   MP_ASSIGN_OR_RETURN(BodyMotion motion, Retarget(source, map, target, {}, &summary, &trace));
//   MP_ASSIGN_OR_RETURN(RetargetQuality quality, AssessRetargetQuality(trace, motion, model));
//   std::cout << quality.Report();
#ifndef MOTIONPRIOR_CORE_MOTION_RETARGET_QUALITY_H_
#define MOTIONPRIOR_CORE_MOTION_RETARGET_QUALITY_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/motion/body_motion.h"
#include "core/motion/foot_contacts.h"
#include "core/motion/retarget.h"

namespace motionprior::motion {

struct RetargetQualityOptions {
  // When a source foot is on the ground (foot_contacts.h).
  FootContactOptions contacts;
  // The result's lowest vertex below y = -penetration_tolerance (metres) is
  // a frame of floor penetration.
  double penetration_tolerance = 0.01;
  // A joint turning more than this in 1/30 s is a jump (a flip).
  double jump_degrees = 60.0;
  // At most this many jumps are listed (all are counted).
  int64_t max_listed_jumps = 200;
  absl::Status Validate() const;
};

struct JointLimitViolation {
  int64_t joint = 0;      // SMPL index
  std::string what;       // "beyond 70°" or "hyperextended"
  int64_t frames = 0;     // frames in violation
  int64_t first_frame = 0;
  double worst_degrees = 0.0;  // the largest angle (from rest, or bent backwards)
};

struct RotationJump {
  int64_t frame = 0;  // between this frame and the next
  int64_t joint = 0;  // SMPL index
  double degrees_per_30th = 0.0;
  bool in_source = false;  // the source joint's rotation jumps there too
};

struct RetargetQuality {
  int64_t frames = 0;
  double fps = 0.0;
  // Feet: foot-frames in contact in the source (left and right feet summed).
  int64_t contact_foot_frames = 0;
  // Mean horizontal speed of the feet during those contacts (m/s): the
  // source's times the displacement scale, and the result's.
  double source_contact_speed = 0.0;
  double result_contact_speed = 0.0;
  // The result's lowest vertex during source contacts, mean height (metres).
  double contact_sole_height = 0.0;
  int64_t penetration_frames = 0;
  double max_penetration = 0.0;  // metres below the floor, deepest frame
  std::vector<JointLimitViolation> limits;
  double jump_degrees = 0.0;  // the options' threshold
  int64_t jump_count = 0;
  int64_t jumps_in_source = 0;
  std::vector<RotationJump> jumps;  // the first max_listed_jumps, in frame order

  // Lines for a person: feet, limits, jumps (a few listed).
  std::string Report() const;
};

// `trace` and `result` from the same Retarget call; `model` the body model
// retargeted onto (it skins the result for the floor).
absl::StatusOr<RetargetQuality> AssessRetargetQuality(const RetargetTrace& trace, const BodyMotion& result,
                                                      const body::BodyModel& model,
                                                      const RetargetQualityOptions& options = {});

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_RETARGET_QUALITY_H_
