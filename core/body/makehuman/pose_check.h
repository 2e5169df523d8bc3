// File: pose_check.h
//
// Checks a body model under a large pose: a triangle is "flipped" when its
// posed normal points against its rest normal carried by the blended
// rotation of its vertices' joints (what LBS would do to a rigid patch).
// Flips right at a strongly bent joint are expected from LBS (candy-wrapper,
// interpenetration in a deep knee bend); flips away from the bent joints mean
// broken weights.
#ifndef MOTIONPRIOR_CORE_BODY_MAKEHUMAN_POSE_CHECK_H_
#define MOTIONPRIOR_CORE_BODY_MAKEHUMAN_POSE_CHECK_H_

#include <Eigen/Core>

#include <array>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/body_model.h"
#include "core/body/smpl_skeleton.h"

namespace motionprior::body::makehuman {

using LocalRotations = std::array<Eigen::Matrix3d, kSmplNumJoints>;

// Deep knee bend (hips flexed 100 deg, knees 130 deg, ankles 20 deg) with
// both arms raised 80 deg above the T-pose (arms up) and elbows bent 30 deg.
LocalRotations LargeTestPose();

struct FlipReport {
  int64_t faces = 0;
  int64_t flipped = 0;
  int64_t flipped_away_from_joints = 0;  // no vertex within joint_radius_m of a bent joint (rest pose)
  double joint_radius_m = 0.0;
  std::vector<char> face_flipped;        // [F]
  // Flips away from the bent joints, by the joint with the largest weight on the triangle.
  std::array<int64_t, kSmplNumJoints> away_by_joint{};
  std::string BriefReport() const;
};

// betas: up to num_betas() coefficients. 
absl::StatusOr<FlipReport> CountFlippedTriangles(const BodyModel& model, const std::vector<double>& betas,
                                                 const LocalRotations& rotations, double joint_radius_m = 0.10);

// Posed vertices [V*3] and the face list [F*3] of `model` for betas and
// rotations (translation 0).
struct PosedVertices {
  std::vector<double> vertices;
  std::vector<int64_t> faces;
  std::vector<double> joints;  // [24*3]
};
absl::StatusOr<PosedVertices> PoseModel(const BodyModel& model, const std::vector<double>& betas,
                                        const LocalRotations& rotations);

}  // namespace motionprior::body::makehuman

#endif  // MOTIONPRIOR_CORE_BODY_MAKEHUMAN_POSE_CHECK_H_
