#include "core/body/makehuman/pose_check.h"

#include <ATen/ATen.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::body::makehuman {
namespace {

Eigen::Matrix3d Rot(const Eigen::Vector3d& axis, double degrees) {
  return Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
}

bool IsIdentity(const Eigen::Matrix3d& r) { return (r - Eigen::Matrix3d::Identity()).norm() < 1e-9; }

}  // namespace

LocalRotations LargeTestPose() {
  LocalRotations r;
  r.fill(Eigen::Matrix3d::Identity());
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), z = Eigen::Vector3d::UnitZ();
  // Y up, face +Z: a negative rotation about X swings a downward limb forward.
  r[kLeftHip] = r[kRightHip] = Rot(x, -100);
  r[kLeftKnee] = r[kRightKnee] = Rot(x, 130);
  r[kLeftAnkle] = r[kRightAnkle] = Rot(x, -20);
  // Left arm lies along +X: +Z rotation raises it; the right arm mirrors.
  r[kLeftShoulder] = Rot(z, 80);
  r[kRightShoulder] = Rot(z, -80);
  r[kLeftElbow] = Rot(Eigen::Vector3d::UnitY(), 30);
  r[kRightElbow] = Rot(Eigen::Vector3d::UnitY(), -30);
  return r;
}

std::string FlipReport::BriefReport() const {
  std::string out = absl::StrFormat("%d of %d triangles flipped; %d of them farther than %.0f cm from every bent joint",
                                    flipped, faces, flipped_away_from_joints, 100 * joint_radius_m);
  if (flipped_away_from_joints > 0) {
    absl::StrAppend(&out, " (by dominant joint:");
    for (int64_t j = 0; j < kSmplNumJoints; ++j) {
      if (away_by_joint[j] > 0) absl::StrAppend(&out, " ", SmplJointNames()[j], " ", away_by_joint[j]);
    }
    absl::StrAppend(&out, ")");
  }
  return out;
}

absl::StatusOr<PosedVertices> PoseModel(const BodyModel& model, const std::vector<double>& betas,
                                        const LocalRotations& rotations) {
  if (model.num_joints() != kSmplNumJoints) {
    return absl::InvalidArgumentError(absl::StrCat("PoseModel: the model has ", model.num_joints(), " joints, not 24"));
  }
  if (static_cast<int64_t>(betas.size()) > model.num_betas()) {
    return absl::InvalidArgumentError(
        absl::StrCat("PoseModel: ", betas.size(), " betas, the model has ", model.num_betas()));
  }
  at::Tensor rot;
  at::Tensor beta;
  MP_RETURN_IF_ERROR(CatchTorchErrors("PoseModel", [&]() -> absl::Status {
    rot = at::empty({1, 1, kSmplNumJoints, 3, 3}, at::kDouble);
    auto acc = rot.accessor<double, 5>();
    for (int64_t j = 0; j < kSmplNumJoints; ++j) {
      for (int a = 0; a < 3; ++a) {
        for (int b = 0; b < 3; ++b) acc[0][0][j][a][b] = rotations[j](a, b);
      }
    }
    beta = at::tensor(betas.empty() ? std::vector<double>{0.0} : betas, at::kDouble).view({1, -1});
    return absl::OkStatus();
  }));
  MP_ASSIGN_OR_RETURN(PosedBody posed, model.Pose(beta, rot, at::zeros({1, 1, 3}, at::kDouble)));
  PosedVertices out;
  const at::Tensor v = posed.vertices.reshape({-1}).contiguous();
  const at::Tensor j = posed.joints.reshape({-1}).contiguous();
  const at::Tensor f = model.data().faces.reshape({-1}).contiguous();
  out.vertices.assign(v.data_ptr<double>(), v.data_ptr<double>() + v.numel());
  out.joints.assign(j.data_ptr<double>(), j.data_ptr<double>() + j.numel());
  out.faces.assign(f.data_ptr<int64_t>(), f.data_ptr<int64_t>() + f.numel());
  return out;
}

absl::StatusOr<FlipReport> CountFlippedTriangles(const BodyModel& model, const std::vector<double>& betas,
                                                 const LocalRotations& rotations, double joint_radius_m) {
  MP_ASSIGN_OR_RETURN(PosedVertices posed, PoseModel(model, betas, rotations));
  LocalRotations identity;
  identity.fill(Eigen::Matrix3d::Identity());
  MP_ASSIGN_OR_RETURN(PosedVertices rest, PoseModel(model, betas, identity));
  // World rotations by forward kinematics.
  const auto& parents = SmplParents();
  LocalRotations world;
  for (int64_t j = 0; j < kSmplNumJoints; ++j) {
    world[j] = parents[j] < 0 ? rotations[j] : Eigen::Matrix3d(world[parents[j]] * rotations[j]);
  }
  const at::Tensor weights = model.data().weights.contiguous();
  const double* w = weights.data_ptr<double>();
  auto point = [](const std::vector<double>& v, int64_t i) { return Eigen::Vector3d(v[3 * i], v[3 * i + 1], v[3 * i + 2]); };

  FlipReport report;
  report.joint_radius_m = joint_radius_m;
  report.faces = static_cast<int64_t>(posed.faces.size() / 3);
  report.face_flipped.assign(report.faces, 0);
  for (int64_t f = 0; f < report.faces; ++f) {
    const int64_t a = posed.faces[3 * f], b = posed.faces[3 * f + 1], c = posed.faces[3 * f + 2];
    const Eigen::Vector3d n0 = (point(rest.vertices, b) - point(rest.vertices, a))
                                   .cross(point(rest.vertices, c) - point(rest.vertices, a));
    const Eigen::Vector3d n1 = (point(posed.vertices, b) - point(posed.vertices, a))
                                   .cross(point(posed.vertices, c) - point(posed.vertices, a));
    Eigen::Matrix3d blend = Eigen::Matrix3d::Zero();
    for (int64_t v : {a, b, c}) {
      for (int64_t j = 0; j < kSmplNumJoints; ++j) blend += w[v * kSmplNumJoints + j] / 3.0 * world[j];
    }
    if (n1.dot(blend * n0) > 0) continue;
    report.face_flipped[f] = 1;
    ++report.flipped;
    bool near = false;
    for (int64_t j = 0; j < kSmplNumJoints && !near; ++j) {
      if (IsIdentity(rotations[j])) continue;
      for (int64_t v : {a, b, c}) {
        if ((point(rest.vertices, v) - point(rest.joints, j)).norm() < joint_radius_m) near = true;
      }
    }
    if (!near) {
      ++report.flipped_away_from_joints;
      std::array<double, kSmplNumJoints> sum{};
      for (int64_t v : {a, b, c}) {
        for (int64_t j = 0; j < kSmplNumJoints; ++j) sum[j] += w[v * kSmplNumJoints + j];
      }
      ++report.away_by_joint[std::max_element(sum.begin(), sum.end()) - sum.begin()];
    }
  }
  return report;
}

}  // namespace motionprior::body::makehuman
