#include "core/motion/gltf_export.h"

#include <ATen/ATen.h>

#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"
#include "core/io/plain_files.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::motion {
namespace {

using Json = nlohmann::ordered_json;

// glTF 2.0 enums.
constexpr int kFloat = 5126, kUnsignedShort = 5123, kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;
constexpr uint32_t kGlbMagic = 0x46546C67, kJsonChunk = 0x4E4F534A, kBinChunk = 0x004E4942;
constexpr int kWeightsPerVertex = 4;

// The binary chunk and the buffer views and accessors that describe it.
class GlbBuffer {
 public:
  // `tensor` (contiguous, float32 / int32 / int16 as `component_type` says)
  // as one accessor of `count` elements of `type`; its index.
  int Add(const at::Tensor& tensor, int component_type, const char* type, std::optional<int> target = std::nullopt,
          bool with_bounds = false) {
    const at::Tensor t = tensor.contiguous();
    while (bin_.size() % 4 != 0) bin_.push_back('\0');
    const size_t offset = bin_.size(), bytes = static_cast<size_t>(t.numel()) * t.element_size();
    bin_.append(static_cast<const char*>(t.data_ptr()), bytes);
    Json view = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}};
    if (target) view["target"] = *target;
    views_.push_back(view);
    const int64_t width = t.dim() >= 2 ? t.numel() / t.size(0) : 1;
    Json accessor = {{"bufferView", views_.size() - 1}, {"componentType", component_type},
                     {"count", t.numel() / width}, {"type", type}};
    if (with_bounds) {
      const at::Tensor rows = t.reshape({-1, width}).to(at::kDouble);
      const at::Tensor lo = std::get<0>(rows.min(0)), hi = std::get<0>(rows.max(0));
      accessor["min"] = std::vector<double>(lo.data_ptr<double>(), lo.data_ptr<double>() + width);
      accessor["max"] = std::vector<double>(hi.data_ptr<double>(), hi.data_ptr<double>() + width);
    }
    accessors_.push_back(accessor);
    return static_cast<int>(accessors_.size()) - 1;
  }

  // The .glb file: header, JSON chunk (space-padded), BIN chunk (zero-padded).
  std::string Finish(Json gltf) {
    while (bin_.size() % 4 != 0) bin_.push_back('\0');
    gltf["buffers"] = Json::array({{{"byteLength", bin_.size()}}});
    gltf["bufferViews"] = views_;
    gltf["accessors"] = accessors_;
    std::string json = gltf.dump();
    while (json.size() % 4 != 0) json.push_back(' ');
    std::string out;
    auto put = [&](uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
    put(kGlbMagic);
    put(2);
    put(static_cast<uint32_t>(12 + 8 + json.size() + 8 + bin_.size()));
    put(static_cast<uint32_t>(json.size()));
    put(kJsonChunk);
    out += json;
    put(static_cast<uint32_t>(bin_.size()));
    put(kBinChunk);
    out += bin_;
    return out;
  }

 private:
  std::string bin_;
  Json views_ = Json::array(), accessors_ = Json::array();
};

// [T, J, 4] glTF quaternions (x, y, z, w), each frame on the hemisphere of
// the one before, so that interpolating between frames takes the short way.
at::Tensor ContinuousQuaternions(const at::Tensor& local_rotations) {
  const at::Tensor wxyz = geometry::MatrixToQuaternion(local_rotations.to(at::kDouble)).contiguous();
  at::Tensor xyzw = at::cat({wxyz.narrow(-1, 1, 3), wxyz.narrow(-1, 0, 1)}, -1).contiguous();
  for (int64_t t = 1; t < xyzw.size(0); ++t) {
    const at::Tensor flip = ((xyzw[t] * xyzw[t - 1]).sum(-1, /*keepdim=*/true) < 0).to(at::kDouble);
    xyzw[t].mul_(1.0 - 2.0 * flip);
  }
  return xyzw.to(at::kFloat);
}

}  // namespace

absl::StatusOr<std::string> BodyMotionToGlb(const BodyMotion& motion, const body::BodyModel& model) {
  MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
  const body::BodyModelData& d = model.data();
  const int64_t joints = static_cast<int64_t>(d.parents.size());
  if (joints != body::kSmplNumJoints) {
    return absl::InvalidArgumentError(
        absl::StrCat("glTF export: the body model has ", joints, " joints; the motion drives ", body::kSmplNumJoints));
  }
  if (!d.faces.defined() || d.faces.numel() == 0) {
    return absl::InvalidArgumentError("glTF export: the body model has no faces");
  }
  return CatchTorchErrors("BodyMotionToGlb", [&]() -> absl::StatusOr<std::string> {
    at::Tensor betas = at::zeros({model.num_betas()}, at::kDouble);
    const int64_t s = std::min<int64_t>(motion.betas.size(0), model.num_betas());
    if (s > 0) betas.narrow(0, 0, s).copy_(motion.betas.narrow(0, 0, s));
    const at::Tensor vertices = model.ShapedVertices(betas);  // [V, 3]
    const at::Tensor rest = model.RestJoints(vertices);       // [J, 3]
    const int64_t frames = motion.num_frames();

    GlbBuffer buffer;
    // The mesh: rest vertices, faces, the four strongest weights per vertex.
    const auto [top_weights, top_joints] = d.weights.to(at::kDouble).topk(kWeightsPerVertex, /*dim=*/1);
    const at::Tensor weights = (top_weights / top_weights.sum(1, /*keepdim=*/true)).to(at::kFloat);
    Json attributes = {{"POSITION", buffer.Add(vertices.to(at::kFloat), kFloat, "VEC3", kArrayBuffer, true)},
                       {"JOINTS_0", buffer.Add(top_joints.to(at::kShort), kUnsignedShort, "VEC4", kArrayBuffer)},
                       {"WEIGHTS_0", buffer.Add(weights, kFloat, "VEC4", kArrayBuffer)}};
    const int indices = buffer.Add(d.faces.to(at::kInt).reshape({-1, 1}), kUnsignedInt, "SCALAR", kElementArrayBuffer);
    // Inverse bind matrices (column-major 4x4): translations by -J_j.
    at::Tensor inverse_bind = at::eye(4, at::kFloat).repeat({joints, 1, 1});
    inverse_bind.select(2, 3).narrow(1, 0, 3).copy_(-rest.to(at::kFloat));  // the translation column
    const int bind_accessor = buffer.Add(inverse_bind.transpose(1, 2).reshape({joints, 16}), kFloat, "MAT4");

    // The joint nodes, then the mesh node.
    Json nodes = Json::array();
    for (int64_t j = 0; j < joints; ++j) {
      const int64_t p = d.parents[j];
      const at::Tensor offset = (p < 0 ? rest[j] : rest[j] - rest[p]).to(at::kDouble).contiguous();
      Json node = {{"name", std::string(body::SmplJointNames()[j])},
                   {"translation", std::vector<double>(offset.data_ptr<double>(), offset.data_ptr<double>() + 3)}};
      Json children = Json::array();
      for (int64_t c = 0; c < joints; ++c) {
        if (d.parents[c] == j) children.push_back(c);
      }
      if (!children.empty()) node["children"] = children;
      nodes.push_back(node);
    }
    nodes.push_back({{"name", "body"}, {"mesh", 0}, {"skin", 0}});

    // The animation: rotations of every joint, the root's translation.
    const at::Tensor times = (motion.timestamps.to(at::kDouble) - motion.timestamps[0].item<double>()).to(at::kFloat);
    const int time_accessor = buffer.Add(times.reshape({frames, 1}), kFloat, "SCALAR", std::nullopt, true);
    const at::Tensor quaternions = ContinuousQuaternions(ModelledToSmplRotations(motion.rotations));  // [T, J, 4]
    Json samplers = Json::array(), channels = Json::array();
    for (int64_t j = 0; j < joints; ++j) {
      const int output = buffer.Add(quaternions.select(1, j), kFloat, "VEC4");
      samplers.push_back({{"input", time_accessor}, {"output", output}, {"interpolation", "LINEAR"}});
      channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", j}, {"path", "rotation"}}}});
    }
    const at::Tensor root = (motion.translation.to(at::kDouble) + rest[0].unsqueeze(0)).to(at::kFloat);
    samplers.push_back({{"input", time_accessor}, {"output", buffer.Add(root, kFloat, "VEC3")}, {"interpolation", "LINEAR"}});
    channels.push_back({{"sampler", samplers.size() - 1}, {"target", {{"node", 0}, {"path", "translation"}}}});

    Json joint_nodes = Json::array();
    for (int64_t j = 0; j < joints; ++j) joint_nodes.push_back(j);
    Json gltf = {
        {"asset", {{"version", "2.0"}, {"generator", "motionprior (core/motion/gltf_export.h)"}}},
        {"scene", 0},
        {"scenes", Json::array({{{"nodes", Json::array({0, joints})}}})},
        {"nodes", nodes},
        {"meshes", Json::array({{{"name", "body"}, {"primitives", Json::array({{{"attributes", attributes},
                                                                                   {"indices", indices}}})}}})},
        {"skins", Json::array({{{"inverseBindMatrices", bind_accessor}, {"joints", joint_nodes}, {"skeleton", 0}}})},
        {"animations", Json::array({{{"name", motion.name.empty() ? "motion" : motion.name},
                                     {"samplers", samplers},
                                     {"channels", channels}}})}};
    return buffer.Finish(gltf);
  });
}

absl::Status WriteBodyMotionGlb(const std::string& path, const BodyMotion& motion, const body::BodyModel& model) {
  MP_ASSIGN_OR_RETURN(const std::string bytes, BodyMotionToGlb(motion, model));
  return io::WriteTextFile(path, bytes);
}

}  // namespace motionprior::motion
