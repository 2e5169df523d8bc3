// File: mesh_export.h
//
// A BodyMotion as a mesh sequence for viewing: one OBJ (or PLY) file per
// frame, <dir>/<prefix>_00000.obj ..., posed with the body model (LBS).
#ifndef MOTIONPRIOR_CORE_MOTION_MESH_EXPORT_H_
#define MOTIONPRIOR_CORE_MOTION_MESH_EXPORT_H_

#include <string>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/motion/body_motion.h"

namespace motionprior::motion {

struct MeshSequenceOptions {
  std::string prefix = "frame";
  std::string extension = ".obj";  // ".obj" or ".ply"
  int every_nth = 1;               // Write every n-th frame.
  int batch_frames = 64;           // Frames posed per LBS call (memory bound).
  absl::Status Validate() const;
};

// Writes the frames; returns how many files were written.
absl::StatusOr<int64_t> WriteMeshSequence(const std::string& dir, const BodyMotion& motion,
                                          const body::BodyModel& model, const MeshSequenceOptions& options = {});

}  // namespace motionprior::motion

#endif  // MOTIONPRIOR_CORE_MOTION_MESH_EXPORT_H_
