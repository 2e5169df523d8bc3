#include "core/body/makehuman/t_pose.h"

#include <cmath>

namespace motionprior::body::makehuman {
namespace {

Eigen::Matrix3d MinimalRotation(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  return Eigen::Quaterniond::FromTwoVectors(from, to).toRotationMatrix();
}

}  // namespace

PosedMesh SkinWithWorldRotations(const Positions& vertices, const Joints& rest_joints, const Weights& weights,
                                 const std::array<Eigen::Matrix3d, kSmplNumJoints>& world_rotations) {
  const auto& parents = SmplParents();
  PosedMesh out;
  out.joints.row(0) = rest_joints.row(0);
  for (int64_t j = 1; j < kSmplNumJoints; ++j) {
    const int64_t p = parents[j];
    out.joints.row(j) =
        out.joints.row(p) + (world_rotations[p] * (rest_joints.row(j) - rest_joints.row(p)).transpose()).transpose();
  }
  // v' = sum_j w_j (R_j (v - J_j) + J'_j) = (sum_j w_j R_j) v + sum_j w_j (J'_j - R_j J_j).
  std::array<Eigen::Vector3d, kSmplNumJoints> offset;
  for (int64_t j = 0; j < kSmplNumJoints; ++j) {
    offset[j] = out.joints.row(j).transpose() - world_rotations[j] * rest_joints.row(j).transpose();
  }
  out.vertices.resize(vertices.rows(), 3);
  for (int64_t v = 0; v < vertices.rows(); ++v) {
    Eigen::Matrix3d r = Eigen::Matrix3d::Zero();
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    for (int64_t j = 0; j < kSmplNumJoints; ++j) {
      const double w = weights(v, j);
      if (w == 0.0) continue;
      r += w * world_rotations[j];
      t += w * offset[j];
    }
    out.vertices.row(v) = (r * vertices.row(v).transpose() + t).transpose();
  }
  return out;
}

std::array<Eigen::Matrix3d, kSmplNumJoints> TPoseRotations(const Joints& j) {
  std::array<Eigen::Matrix3d, kSmplNumJoints> world;
  world.fill(Eigen::Matrix3d::Identity());
  struct Chain {
    int shoulder, elbow, wrist, hand;
    double direction;
  };
  for (const Chain& c : {Chain{kLeftShoulder, kLeftElbow, kLeftWrist, kLeftHand, +1.0},
                         Chain{kRightShoulder, kRightElbow, kRightWrist, kRightHand, -1.0}}) {
    const Eigen::Vector3d x(c.direction, 0.0, 0.0);
    const Eigen::Vector3d upper = (j.row(c.elbow) - j.row(c.shoulder)).transpose();
    const Eigen::Vector3d lower = (j.row(c.wrist) - j.row(c.elbow)).transpose();
    const Eigen::Vector3d hand = (j.row(c.hand) - j.row(c.wrist)).transpose();
    world[c.shoulder] = MinimalRotation(upper, x);
    world[c.elbow] = MinimalRotation(world[c.shoulder] * lower, x) * world[c.shoulder];
    world[c.wrist] = MinimalRotation(world[c.elbow] * hand, x) * world[c.elbow];
    world[c.hand] = world[c.wrist];
  }
  return world;
}

PosedMesh ReposeToTPose(const Positions& vertices, const Joints& a_pose_joints, const Weights& weights) {
  return SkinWithWorldRotations(vertices, a_pose_joints, weights, TPoseRotations(a_pose_joints));
}

double ElevationDegrees(const Joints& joints, int a, int b) {
  const Eigen::Vector3d d = (joints.row(b) - joints.row(a)).transpose();
  return std::atan2(d.y(), std::hypot(d.x(), d.z())) * 180.0 / M_PI;
}

}  // namespace motionprior::body::makehuman
