#include "core/motion/bvh_export.h"

#include <ATen/ATen.h>

#include <Eigen/Geometry>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/body/smpl_skeleton.h"
#include "core/io/plain_files.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::motion {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

void WriteJoint(int64_t joint, int depth, const std::vector<std::vector<int64_t>>& children,
                const std::vector<Eigen::Vector3d>& rest, double scale, std::string* out) {
  const std::string indent(depth * 2, ' ');
  const auto& parents = body::SmplParents();
  const int64_t parent = parents[joint];
  const Eigen::Vector3d offset = (parent < 0 ? rest[joint] : Eigen::Vector3d(rest[joint] - rest[parent])) * scale;
  absl::StrAppend(out, indent, parent < 0 ? "ROOT " : "JOINT ", body::SmplJointNames()[joint], "\n", indent, "{\n");
  absl::StrAppendFormat(out, "%s  OFFSET %.6f %.6f %.6f\n", indent, offset.x(), offset.y(), offset.z());
  absl::StrAppend(out, indent, parent < 0 ? "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                                          : "  CHANNELS 3 Zrotation Xrotation Yrotation\n");
  if (children[joint].empty()) {
    // End Site: the bone continued by half its length (head: 10 cm up).
    Eigen::Vector3d end = parent < 0 ? Eigen::Vector3d(0, 0.1, 0) : Eigen::Vector3d(0.5 * (rest[joint] - rest[parent]));
    if (joint == body::kHead) end = Eigen::Vector3d(0, 0.1, 0);
    end *= scale;
    absl::StrAppendFormat(out, "%s  End Site\n%s  {\n%s    OFFSET %.6f %.6f %.6f\n%s  }\n", indent, indent, indent,
                          end.x(), end.y(), end.z(), indent);
  }
  for (int64_t c : children[joint]) WriteJoint(c, depth + 1, children, rest, scale, out);
  absl::StrAppend(out, indent, "}\n");
}

}  // namespace

absl::Status BvhExportOptions::Validate() const {
  if (!(unit_scale > 0)) return absl::InvalidArgumentError("BvhExportOptions.unit_scale must be > 0");
  if (!(fallback_fps > 0)) return absl::InvalidArgumentError("BvhExportOptions.fallback_fps must be > 0");
  return absl::OkStatus();
}

absl::StatusOr<std::string> BodyMotionToBvh(const BodyMotion& motion, const body::BodyModel& model,
                                            const BvhExportOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
  if (motion.betas.size(0) > model.num_betas()) {
    return absl::InvalidArgumentError(absl::StrCat(motion.name, ": ", motion.betas.size(0), " betas, the model ",
                                                   model.name(), " has ", model.num_betas()));
  }
  return CatchTorchErrors("BodyMotionToBvh", [&]() -> absl::StatusOr<std::string> {
    const at::Tensor joints = model.RestJoints(model.ShapedVertices(motion.betas.to(at::kDouble))).contiguous();
    std::vector<Eigen::Vector3d> rest(body::kSmplNumJoints);
    for (int64_t j = 0; j < body::kSmplNumJoints; ++j) {
      // SMPL-H models: joints 22/23 (hands) are not in the tree; put them at the wrists' offsets.
      const int64_t src = j < model.num_joints() && model.num_joints() == body::kSmplNumJoints ? j
                          : j < body::kSmplNumBodyJoints                                    ? j
                                                                                           : j - 2;
      const double* p = joints.data_ptr<double>() + src * 3;
      rest[j] = Eigen::Vector3d(p[0], p[1], p[2]);
    }
    std::vector<std::vector<int64_t>> children(body::kSmplNumJoints);
    for (int64_t j = 1; j < body::kSmplNumJoints; ++j) children[body::SmplParents()[j]].push_back(j);
    std::string out = "HIERARCHY\n";
    WriteJoint(0, 0, children, rest, options.unit_scale, &out);
    const int64_t frames = motion.num_frames();
    double fps = motion.fps;
    if (!(fps > 0)) fps = frames > 1 ? (frames - 1) / motion.duration() : options.fallback_fps;
    absl::StrAppendFormat(&out, "MOTION\nFrames: %d\nFrame Time: %.9f\n", frames, 1.0 / fps);
    const at::Tensor local = ModelledToSmplRotations(motion.rotations.to(at::kDouble)).contiguous();  // [T,24,3,3]
    const at::Tensor gamma = motion.translation.to(at::kDouble).contiguous();
    const double* r = local.data_ptr<double>();
    const double* g = gamma.data_ptr<double>();
    // Tree order of the BVH (depth first) differs from SMPL order.
    std::vector<int64_t> order;
    std::vector<int64_t> stack = {0};
    while (!stack.empty()) {
      const int64_t j = stack.back();
      stack.pop_back();
      order.push_back(j);
      for (auto it = children[j].rbegin(); it != children[j].rend(); ++it) stack.push_back(*it);
    }
    for (int64_t f = 0; f < frames; ++f) {
      absl::StrAppendFormat(&out, "%.6f %.6f %.6f", g[f * 3] * options.unit_scale, g[f * 3 + 1] * options.unit_scale,
                            g[f * 3 + 2] * options.unit_scale);
      for (int64_t j : order) {
        Eigen::Matrix3d m;
        for (int a = 0; a < 3; ++a) {
          for (int b = 0; b < 3; ++b) m(a, b) = r[((f * body::kSmplNumJoints + j) * 3 + a) * 3 + b];
        }
        const Eigen::Vector3d zxy = m.eulerAngles(2, 0, 1) * kRadToDeg;
        absl::StrAppendFormat(&out, " %.6f %.6f %.6f", zxy[0], zxy[1], zxy[2]);
      }
      out += "\n";
    }
    return out;
  });
}

absl::Status WriteBodyMotionBvh(const std::string& path, const BodyMotion& motion, const body::BodyModel& model,
                                const BvhExportOptions& options) {
  MP_ASSIGN_OR_RETURN(const std::string text, BodyMotionToBvh(motion, model, options));
  return io::WriteTextFile(path, text);
}

absl::StatusOr<BodyMotion> SmplBvhToBodyMotion(const SkeletonMotion& skeleton, const at::Tensor& betas,
                                               double unit_scale) {
  MP_RETURN_IF_ERROR(ValidateSkeletonMotion(skeleton));
  if (!(unit_scale > 0)) return absl::InvalidArgumentError("SmplBvhToBodyMotion: unit_scale must be > 0");
  const auto& modelled = body::ModelledJoints();
  std::vector<int64_t> index;
  for (int64_t k : modelled) {
    const auto j = skeleton.FindJoint(body::SmplJointNames()[k]);
    if (!j) {
      return absl::InvalidArgumentError(absl::StrCat(skeleton.source, ": no joint named '", body::SmplJointNames()[k],
                                                     "' (not a BVH in the body skeleton)"));
    }
    index.push_back(*j);
  }
  const int64_t frames = skeleton.num_frames;
  return CatchTorchErrors("SmplBvhToBodyMotion", [&]() -> absl::StatusOr<BodyMotion> {
    std::vector<float> rot6d(frames * body::kNumModelledJoints * 6), gamma(frames * 3), times(frames);
    for (int64_t f = 0; f < frames; ++f) {
      for (int64_t i = 0; i < body::kNumModelledJoints; ++i) {
        const Eigen::Matrix3d& r = skeleton.rotation(f, index[i]);
        for (int a = 0; a < 3; ++a) {
          rot6d[(f * body::kNumModelledJoints + i) * 6 + a] = static_cast<float>(r(a, 0));
          rot6d[(f * body::kNumModelledJoints + i) * 6 + 3 + a] = static_cast<float>(r(a, 1));
        }
      }
      const Eigen::Vector3d g = (skeleton.root_positions[f] - skeleton.offsets[0]) / unit_scale;
      for (int a = 0; a < 3; ++a) gamma[f * 3 + a] = static_cast<float>(g[a]);
      times[f] = static_cast<float>(f / skeleton.fps);
    }
    BodyMotion m;
    m.betas = betas.to(at::kFloat).reshape({-1}).clone();
    m.rotations = at::from_blob(rot6d.data(), {frames, body::kNumModelledJoints, 6}, at::kFloat).clone();
    m.translation = at::from_blob(gamma.data(), {frames, 3}, at::kFloat).clone();
    m.timestamps = at::from_blob(times.data(), {frames}, at::kFloat).clone();
    m.fps = skeleton.fps;
    m.name = skeleton.source;
    MP_RETURN_IF_ERROR(ValidateBodyMotion(m));
    return m;
  });
}

}  // namespace motionprior::motion
