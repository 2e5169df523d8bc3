// File: amass_import.h
//
// AMASS .npz motions (SMPL-H fits of mocap): `poses` [T, 156] (52 joints) or
// [T, 72] / [T, 66] axis-angle, `trans` [T, 3] metres, `betas` [>= S],
// `mocap_framerate` or `mocap_frame_rate`, `gender` (ignored). The first 22
// joints are the SMPL body joints, so the 20 modelled rotations are taken
// directly; no retargeting. AMASS is Z-up: with `z_up` the motion is turned
// to Y-up (x, y, z) -> (x, z, -y), which changes the root orientation and
// gamma' = A (J_pelvis + gamma) - J_pelvis.
#ifndef MOTIONPRIOR_CORE_MOTION_AMASS_IMPORT_H_
#define MOTIONPRIOR_CORE_MOTION_AMASS_IMPORT_H_

#include <string>

#include "absl/status/statusor.h"
#include "core/io/npz.h"
#include "core/motion/body_motion.h"
#include "core/motion/retarget.h"

namespace motionprior::motion {

struct AmassImportOptions {
  // The file is Z-up (as AMASS is); turn it to Y-up.
  bool z_up = true;
  // Shape coefficients kept (at most the target model's).
  int num_betas = 8;
  // Keep the file's betas (meaningful only for a model with the same shape
  // space, e.g. SMPL-H); false sets beta = 0.
  bool use_file_betas = true;
  // Overrides the file's frame rate when > 0.
  double fps = 0.0;
  absl::Status Validate() const;
};

absl::StatusOr<BodyMotion> ParseAmass(const io::NpzArchive& archive, const RetargetTarget& target,
                                      const AmassImportOptions& options = {});
absl::StatusOr<BodyMotion> ReadAmass(const std::string& path, const RetargetTarget& target,
                                     const AmassImportOptions& options = {});

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_AMASS_IMPORT_H_
