// File: t_pose.h
//
// Re-poses MakeHuman's A-pose (upper arms ~50 degrees below horizontal,
// elbows bent, hands forward) into SMPL's T-pose by linear blend skinning
// with the SMPL-24 weights. Per side, in world terms (left arm -> +X, right
// arm -> -X), each a minimal rotation:
//   shoulder: (elbow - shoulder) onto the X axis,
//   elbow:    the re-posed (wrist - elbow) onto the X axis,
//   wrist:    the re-posed (hand - wrist) onto the X axis.
// The same procedure runs on every shape sample, so every sample's arms are
// horizontal and straight and the shape space holds no pose.
#ifndef MOTIONPRIOR_CORE_BODY_MAKEHUMAN_T_POSE_H_
#define MOTIONPRIOR_CORE_BODY_MAKEHUMAN_T_POSE_H_

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <vector>

#include "core/body/makehuman/source_data.h"

namespace motionprior::body::makehuman {

using Joints = Eigen::Matrix<double, kSmplNumJoints, 3, Eigen::RowMajor>;

// Linear blend skinning with world rotations per joint: joint j's points
// rotate by world_rotations[j] about rest joint j, which moves to posed_joints
// (FK of the rest joints under these rotations).
struct PosedMesh {
  Positions vertices;
  Joints joints;
};
PosedMesh SkinWithWorldRotations(const Positions& vertices, const Joints& rest_joints, const Weights& weights,
                                 const std::array<Eigen::Matrix3d, kSmplNumJoints>& world_rotations);

// The world rotations that bring the arms of `a_pose_joints` into the T-pose.
std::array<Eigen::Matrix3d, kSmplNumJoints> TPoseRotations(const Joints& a_pose_joints);

// Both steps. `vertices` are body vertices (rows of `weights`).
PosedMesh ReposeToTPose(const Positions& vertices, const Joints& a_pose_joints, const Weights& weights);

// Angle (degrees) of the vector from joint a to joint b above the horizontal
// plane (negative: below).
double ElevationDegrees(const Joints& joints, int a, int b);

}  // namespace motionprior::body::makehuman

#endif  // MOTIONPRIOR_CORE_BODY_MAKEHUMAN_T_POSE_H_
