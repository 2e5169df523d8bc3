#include "tests/core/motion/synthetic_rig.h"

#include <ATen/ATen.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"

namespace motionprior::motion::synthetic {
namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

// Where the floor root stands (metres): beside the hips, on the floor.
const Vec3 kFloorRoot(-3.0, 0.0, 0.0);

struct RigJoint {
  std::string name;
  int parent = -1;                // in the rig's list
  int64_t body = -1;              // the body joint it follows; -1 for the floor root
  bool twist = false;             // halfway along the forearm
  Mat3 frame = Mat3::Identity();  // A_r
  std::vector<int> children;
};

bool Missing(const SyntheticRig& rig, int64_t body_joint) {
  for (const std::string& name : rig.missing) {
    if (body::SmplJointNames()[body_joint] == name) return true;
  }
  return false;
}

// The rig's joints, parents before children (the order BVH writes them).
std::vector<RigJoint> BuildJoints(const SyntheticRig& rig) {
  std::vector<RigJoint> joints;
  auto joint = [](std::string name, int parent, int64_t body, bool twist) {
    RigJoint j;
    j.name = std::move(name);
    j.parent = parent;
    j.body = body;
    j.twist = twist;
    return j;
  };
  if (rig.floor_root) joints.push_back(joint("rig_root", -1, -1, false));
  const auto& parents = body::SmplParents();
  auto add = [&](auto&& self, int64_t j, int parent) -> void {
    int children_parent = parent;
    if (!Missing(rig, j)) {
      joints.push_back(joint(absl::StrCat("rig_", body::SmplJointNames()[j]), parent, j, false));
      children_parent = static_cast<int>(joints.size()) - 1;
      if (rig.forearm_twist_joints && (j == body::kLeftElbow || j == body::kRightElbow)) {
        const char* side = j == body::kLeftElbow ? "left" : "right";
        joints.push_back(joint(absl::StrCat("rig_", side, "_forearm_twist"), children_parent, j, /*twist=*/true));
        children_parent = static_cast<int>(joints.size()) - 1;
      }
    }
    for (int64_t c = 0; c < body::kSmplNumJoints; ++c) {
      if (parents[c] == j) self(self, c, children_parent);
    }
  };
  add(add, 0, rig.floor_root ? 0 : -1);
  for (size_t r = 0; r < joints.size(); ++r) {
    if (joints[r].parent >= 0) joints[joints[r].parent].children.push_back(static_cast<int>(r));
    if (rig.numbered_names) joints[r].name = absl::StrFormat("j%02d", r);
  }
  return joints;
}

Vec3 RestPosition(const RigJoint& joint, const std::vector<Vec3>& rest) {
  if (joint.body < 0) return kFloorRoot;
  if (joint.twist) return 0.5 * (rest[joint.body] + rest[joint.body + 2]);  // elbow -> wrist is +2 in SMPL
  return rest[joint.body];
}

Mat3 FrameWithXAlong(const Vec3& bone) {
  const Vec3 x = bone.normalized();
  Vec3 up = Vec3::UnitZ();
  if (std::abs(x.dot(up)) > 0.9) up = Vec3::UnitY();
  const Vec3 y = (up - up.dot(x) * x).normalized();
  Mat3 frame;
  frame.col(0) = x;
  frame.col(1) = y;
  frame.col(2) = x.cross(y);
  return frame;
}

bool IsArm(int64_t j, int side) {
  const int64_t left[] = {body::kLeftShoulder, body::kLeftElbow, body::kLeftWrist, body::kLeftHand};
  const int64_t right[] = {body::kRightShoulder, body::kRightElbow, body::kRightWrist, body::kRightHand};
  for (int64_t k : side > 0 ? left : right) {
    if (j == k) return true;
  }
  return false;
}

void ChooseFrames(const SyntheticRig& rig, const std::vector<Vec3>& rest, std::vector<RigJoint>* joints) {
  std::mt19937_64 rng(rig.seed);
  std::normal_distribution<double> gaussian(0.0, 1.0);
  std::uniform_real_distribution<double> angle(0.0, M_PI);
  for (RigJoint& joint : *joints) {
    if (joint.body < 0) continue;
    switch (rig.frames) {
      case RigFrames::kBody:
        break;
      case RigFrames::kBonesAlongX: {
        if (joint.children.empty()) {
          joint.frame = (*joints)[joint.parent].frame;  // a leaf continues its parent's bone
          break;
        }
        int aim = joint.children[0];  // the chain's continuation where it branches
        for (int c : joint.children) {
          const std::string& name = (*joints)[c].name;
          if (name.find("spine") != std::string::npos || name.find("neck") != std::string::npos) aim = c;
        }
        joint.frame = FrameWithXAlong(RestPosition((*joints)[aim], rest) - RestPosition(joint, rest));
        break;
      }
      case RigFrames::kArmsDown:
        if (IsArm(joint.body, +1)) joint.frame = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
        if (IsArm(joint.body, -1)) joint.frame = Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
        break;
      case RigFrames::kRandom: {
        const Vec3 axis = Vec3(gaussian(rng), gaussian(rng), gaussian(rng)).normalized();
        joint.frame = Eigen::AngleAxisd(angle(rng), axis).toRotationMatrix();
        break;
      }
    }
  }
}

// The body's world rotations and positions, [frame][joint], from its rest
// joints and local rotations (the T-pose frame first when asked for).
struct BodyPoses {
  std::vector<std::array<Mat3, body::kSmplNumJoints>> rotations;
  std::vector<std::array<Vec3, body::kSmplNumJoints>> positions;
};

BodyPoses PoseBody(const BodyMotion& motion, const std::vector<Vec3>& rest, bool tpose_first_frame) {
  const at::Tensor local = ModelledToSmplRotations(motion.rotations.to(at::kDouble)).contiguous();  // [T, 24, 3, 3]
  const at::Tensor gamma = motion.translation.to(at::kDouble).contiguous();
  const auto& parents = body::SmplParents();
  BodyPoses poses;
  const int64_t frames = motion.num_frames();
  for (int64_t f = tpose_first_frame ? -1 : 0; f < frames; ++f) {
    const int64_t source = std::max<int64_t>(f, 0);
    std::array<Mat3, body::kSmplNumJoints> g;
    std::array<Vec3, body::kSmplNumJoints> p;
    for (int64_t j = 0; j < body::kSmplNumJoints; ++j) {
      Mat3 l = Mat3::Identity();
      if (f >= 0) {
        const double* v = local[source][j].data_ptr<double>();
        l = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(v);
      }
      if (parents[j] < 0) {
        g[j] = l;
        const double* t = gamma[source].data_ptr<double>();
        p[j] = rest[j] + Vec3(t[0], t[1], t[2]);
      } else {
        g[j] = g[parents[j]] * l;
        p[j] = p[parents[j]] + g[parents[j]] * (rest[j] - rest[parents[j]]);
      }
    }
    poses.rotations.push_back(g);
    poses.positions.push_back(p);
  }
  return poses;
}

std::string Channels(bool position, const std::string& order) {
  std::vector<std::string> names;
  if (position) names = {"Xposition", "Yposition", "Zposition"};
  for (char axis : order) names.push_back(absl::StrCat(std::string(1, axis), "rotation"));
  return absl::StrCat("CHANNELS ", names.size(), " ", absl::StrJoin(names, " "));
}

}  // namespace

BodyMotion HoldAtRest(const BodyMotion& motion, const std::vector<std::string>& joints) {
  BodyMotion out = motion;
  out.rotations = motion.rotations.clone();
  const at::Tensor identity = geometry::MatrixToSixD(at::eye(3, motion.rotations.options()));
  const auto& modelled = body::ModelledJoints();
  for (const std::string& name : joints) {
    for (size_t i = 0; i < modelled.size(); ++i) {
      if (body::SmplJointNames()[modelled[i]] == name) out.rotations.select(1, static_cast<int64_t>(i)).copy_(identity);
    }
  }
  return out;
}

std::string SyntheticRigBvh(const BodyMotion& motion, const body::BodyModel& model, const SyntheticRig& rig) {
  const at::Tensor rest_tensor =
      model.RestJoints(model.ShapedVertices(motion.betas.to(at::kDouble).unsqueeze(0)))[0].to(at::kDouble).contiguous();
  std::vector<Vec3> rest(body::kSmplNumJoints);
  for (int64_t j = 0; j < body::kSmplNumJoints; ++j) {
    rest[j] =
        Vec3(rest_tensor[j][0].item<double>(), rest_tensor[j][1].item<double>(), rest_tensor[j][2].item<double>());
  }
  std::vector<RigJoint> joints = BuildJoints(rig);
  ChooseFrames(rig, rest, &joints);
  const BodyPoses body_poses = PoseBody(motion, rest, rig.tpose_first_frame);
  const size_t frames = body_poses.rotations.size();
  const double u = rig.units_per_metre;

  // Per frame and rig joint: world rotation W_r = G_a A_r and world position.
  auto world = [&](size_t f, const RigJoint& joint, Mat3* w, Vec3* p) {
    if (joint.body < 0) {
      *w = joint.frame;
      *p = kFloorRoot;
      return;
    }
    const Mat3& g = body_poses.rotations[f][joint.body];
    *w = g * joint.frame;
    *p = joint.twist ? Vec3(body_poses.positions[f][joint.body] + 0.5 * g * (rest[joint.body + 2] - rest[joint.body]))
                     : body_poses.positions[f][joint.body];
  };
  // Per frame and joint: the local rotation's Euler angles (degrees) and the
  // offset from the parent in the parent's frame (file units).
  std::vector<std::vector<Vec3>> offsets(frames, std::vector<Vec3>(joints.size()));
  std::vector<Mat3> locals;  // [frame * joints + r]
  for (size_t f = 0; f < frames; ++f) {
    for (size_t r = 0; r < joints.size(); ++r) {
      Mat3 w, pw;
      Vec3 p, pp;
      world(f, joints[r], &w, &p);
      if (joints[r].parent < 0) {
        locals.push_back(w);
        offsets[f][r] = u * p;
      } else {
        world(f, joints[joints[r].parent], &pw, &pp);
        locals.push_back(pw.transpose() * w);
        offsets[f][r] = u * (pw.transpose() * (p - pp));
      }
    }
  }
  at::Tensor matrices = at::empty({static_cast<int64_t>(locals.size()), 3, 3}, at::kDouble);
  for (size_t i = 0; i < locals.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) matrices[i][a][b] = locals[i](a, b);
    }
  }
  const at::Tensor euler = (geometry::MatrixToEuler(matrices, rig.channel_order) * (180.0 / M_PI)).contiguous();
  const double* degrees = euler.data_ptr<double>();

  auto has_position = [&](const RigJoint& joint) {
    return joint.parent < 0 || rig.position_channels_everywhere || (rig.floor_root && joint.body == 0);
  };
  std::string text = "HIERARCHY\n";
  auto write = [&](auto&& self, int r, int depth) -> void {
    const std::string indent(2 * depth, ' ');
    const RigJoint& joint = joints[r];
    const Vec3& o = offsets[0][r];
    absl::StrAppend(&text, indent, joint.parent < 0 ? "ROOT " : "JOINT ", joint.name, "\n", indent, "{\n");
    absl::StrAppendFormat(&text, "%s  OFFSET %.9f %.9f %.9f\n", indent, o.x(), o.y(), o.z());
    absl::StrAppend(&text, indent, "  ", Channels(has_position(joint), rig.channel_order), "\n");
    for (int c : joint.children) self(self, c, depth + 1);
    if (joint.children.empty()) {
      absl::StrAppendFormat(&text, "%s  End Site\n%s  {\n%s    OFFSET %.6f 0 0\n%s  }\n", indent, indent, indent,
                            0.05 * u, indent);
    }
    absl::StrAppend(&text, indent, "}\n");
  };
  write(write, 0, 0);
  const double fps = motion.fps > 0 ? motion.fps : 30.0;
  absl::StrAppendFormat(&text, "MOTION\nFrames: %d\nFrame Time: %.9f\n", frames, 1.0 / fps);
  for (size_t f = 0; f < frames; ++f) {
    std::vector<std::string> values;
    for (size_t r = 0; r < joints.size(); ++r) {
      if (has_position(joints[r])) {
        const Vec3 d = offsets[f][r] - offsets[0][r];
        for (int a = 0; a < 3; ++a) values.push_back(absl::StrFormat("%.9f", d[a]));
      }
      const double* e = degrees + 3 * (f * joints.size() + r);
      for (int a = 0; a < 3; ++a) values.push_back(absl::StrFormat("%.9f", e[a]));
    }
    absl::StrAppend(&text, absl::StrJoin(values, " "), "\n");
  }
  return text;
}

std::string SyntheticRigMapJson(const SyntheticRig& rig, bool with_unit, bool calibrate_on_tpose) {
  std::vector<std::string> entries;
  for (const RigJoint& joint : BuildJoints(rig)) {
    if (joint.body < 0 || joint.twist) continue;
    entries.push_back(absl::StrCat("\"", body::SmplJointNames()[joint.body], "\": \"", joint.name, "\""));
  }
  std::string json = "{\"rig\": \"synthetic\", ";
  if (with_unit) absl::StrAppendFormat(&json, "\"units_to_metres\": %.12g, ", 1.0 / rig.units_per_metre);
  if (rig.tpose_first_frame) {
    absl::StrAppend(&json, "\"trim_start_frames\": 1, ");
    if (calibrate_on_tpose) absl::StrAppend(&json, "\"tpose_frame\": 0, ");
  }
  absl::StrAppend(&json, "\"joints\": {", absl::StrJoin(entries, ", "), "}}");
  return json;
}

}  // namespace motionprior::motion::synthetic
