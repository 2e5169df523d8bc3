// motionprior-body: loads an SMPL-family body model, poses it and writes a
// mesh (OBJ or PLY) that any viewer opens.
//
//   motionprior-body --out tpose.obj
//   motionprior-body --model smpl.npz --pose pose.json --betas 1.5,-0.5 --out posed.ply
//
// A pose file is JSON {"pose": [[ax, ay, az], ...] (axis-angle per joint,
// radians), "betas": [...], "translation": [x, y, z]} or an .npz with "pose"
// ([J, 3] or [J*3]) or AMASS-style "poses" ([T, 3J]; pick --frame), and
// optionally "betas" and "trans". Flags override the file's betas.
#include <ATen/ATen.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/body/body_model.h"
#include "core/body/mesh_io.h"
#include "core/geometry/rotations.h"
#include "core/io/npy_tensor.h"
#include "core/io/npz.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"
#include "tools/support/program.h"

namespace {

using motionprior::body::BodyModel;

struct PoseSpec {
  at::Tensor axis_angle;   // [J', 3]
  at::Tensor betas;        // [S']
  at::Tensor translation;  // [3]
};

absl::StatusOr<at::Tensor> JsonNumbers(const nlohmann::json& value, const std::string& what) {
  std::vector<double> numbers;
  std::function<absl::Status(const nlohmann::json&)> flatten = [&](const nlohmann::json& v) -> absl::Status {
    if (v.is_number()) {
      numbers.push_back(v.get<double>());
      return absl::OkStatus();
    }
    if (v.is_array()) {
      for (const auto& e : v) MP_RETURN_IF_ERROR(flatten(e));
      return absl::OkStatus();
    }
    return absl::InvalidArgumentError(absl::StrCat(what, ": expected numbers"));
  };
  MP_RETURN_IF_ERROR(flatten(value));
  return at::tensor(numbers, at::kDouble);
}

absl::StatusOr<PoseSpec> ReadPoseJson(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  nlohmann::json json = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": not a JSON object"));
  }
  PoseSpec spec;
  if (json.contains("pose")) {
    MP_ASSIGN_OR_RETURN(spec.axis_angle, JsonNumbers(json["pose"], path + ":pose"));
  }
  if (json.contains("betas")) {
    MP_ASSIGN_OR_RETURN(spec.betas, JsonNumbers(json["betas"], path + ":betas"));
  }
  if (json.contains("translation")) {
    MP_ASSIGN_OR_RETURN(spec.translation, JsonNumbers(json["translation"], path + ":translation"));
  }
  return spec;
}

absl::StatusOr<PoseSpec> ReadPoseNpz(const std::string& path, int64_t frame) {
  MP_ASSIGN_OR_RETURN(motionprior::io::NpzArchive archive, motionprior::io::ReadNpz(path));
  PoseSpec spec;
  if (const auto* pose = archive.Find("pose"); pose != nullptr) {
    MP_ASSIGN_OR_RETURN(spec.axis_angle, motionprior::io::NpyToFloat64(*pose, path + ":pose"));
  } else if (const auto* poses = archive.Find("poses"); poses != nullptr) {
    MP_ASSIGN_OR_RETURN(at::Tensor all, motionprior::io::NpyToFloat64(*poses, path + ":poses"));
    if (all.dim() != 2 || frame < 0 || frame >= all.size(0)) {
      return absl::InvalidArgumentError(
          absl::StrCat(path, ":poses: expected [T, 3J] with frame ", frame, " < T, got ", c10::str(all.sizes())));
    }
    spec.axis_angle = all[frame];
    if (const auto* trans = archive.Find("trans"); trans != nullptr) {
      MP_ASSIGN_OR_RETURN(at::Tensor t, motionprior::io::NpyToFloat64(*trans, path + ":trans", {all.size(0), 3}));
      spec.translation = t[frame];
    }
  }
  if (const auto* betas = archive.Find("betas"); betas != nullptr) {
    MP_ASSIGN_OR_RETURN(spec.betas, motionprior::io::NpyToFloat64(*betas, path + ":betas"));
  }
  return spec;
}

absl::StatusOr<at::Tensor> ParseBetas(const std::string& text) {
  std::vector<double> values;
  for (absl::string_view part : absl::StrSplit(text, ',', absl::SkipWhitespace())) {
    double v;
    if (!absl::SimpleAtod(part, &v) || !std::isfinite(v)) {
      return absl::InvalidArgumentError(absl::StrCat("--betas: '", part, "' is not a number"));
    }
    values.push_back(v);
  }
  return at::tensor(values, at::kDouble);
}

absl::Status Run(const std::string& model_path, const std::string& pose_path, const std::string& betas_text,
                 int64_t frame, const std::string& out_path) {
  MP_ASSIGN_OR_RETURN(BodyModel model, BodyModel::Load(model_path));
  spdlog::info("{}: {} vertices, {} joints ({} body), {} shape components{}", model_path, model.num_vertices(),
               model.num_joints(), model.num_body_joints(), model.num_betas(),
               model.has_posedirs() ? ", pose correctives" : "");
  PoseSpec spec;
  if (!pose_path.empty()) {
    if (absl::EndsWith(pose_path, ".npz")) {
      MP_ASSIGN_OR_RETURN(spec, ReadPoseNpz(pose_path, frame));
    } else {
      MP_ASSIGN_OR_RETURN(spec, ReadPoseJson(pose_path));
    }
  }
  if (!betas_text.empty()) {
    MP_ASSIGN_OR_RETURN(spec.betas, ParseBetas(betas_text));
  }
  return motionprior::CatchTorchErrors("motionprior-body", [&]() -> absl::Status {
    at::Tensor rotations = at::eye(3, at::kDouble).expand({1, 1, model.num_joints(), 3, 3});
    if (spec.axis_angle.defined()) {
      const int64_t n = spec.axis_angle.numel();
      // Accept poses for all joints, the body joints, or a prefix (e.g. SMPL-H
      // poses of 52 joints on a 24-joint model: the hands are dropped).
      if (n % 3 != 0 || n == 0) {
        return absl::InvalidArgumentError(absl::StrCat(pose_path, ": pose has ", n, " numbers, not 3 per joint"));
      }
      const int64_t joints = std::min(n / 3, model.num_joints());
      at::Tensor posed = rotations.clone();
      posed.narrow(2, 0, joints).copy_(
          motionprior::geometry::AxisAngleToMatrix(spec.axis_angle.view({-1, 3}).narrow(0, 0, joints)));
      rotations = posed;
    }
    at::Tensor betas = spec.betas.defined() ? spec.betas : at::zeros({0}, at::kDouble);
    if (betas.numel() > model.num_betas()) {
      spdlog::warn("using the first {} of {} betas (the model has {})", model.num_betas(), betas.numel(),
                   model.num_betas());
      betas = betas.narrow(0, 0, model.num_betas());
    }
    const at::Tensor translation =
        spec.translation.defined() ? spec.translation.view({1, 1, 3}) : at::zeros({1, 1, 3}, at::kDouble);
    MP_ASSIGN_OR_RETURN(auto body, model.Pose(betas.view({1, -1}), rotations, translation));
    MP_RETURN_IF_ERROR(motionprior::body::WriteMesh(out_path, body.vertices[0][0], model.data().faces));
    const at::Tensor v = body.vertices[0][0];
    const double height = (v.select(1, 1).max() - v.select(1, 1).min()).item<double>();
    spdlog::info("wrote {} ({} vertices, {} triangles, height {:.3f} m)", out_path, v.size(0),
                 model.data().faces.size(0), height);
    return absl::OkStatus();
  });
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Poses an SMPL-family body model and writes the mesh as OBJ or PLY."};
  std::string model_path = "models/open_body.npz";
  std::string pose_path, betas_text, out_path = "body.obj";
  int64_t frame = 0;
  app.add_option("--model", model_path, "body model in the SMPL .npz layout")->capture_default_str();
  app.add_option("--pose", pose_path, "pose file (.json or .npz); default: the zero pose (T-pose)");
  app.add_option("--betas", betas_text, "comma-separated shape coefficients, e.g. 1.5,-0.5");
  app.add_option("--frame", frame, "frame of an AMASS-style 'poses' array")->capture_default_str();
  app.add_option("--out", out_path, "output mesh (.obj or .ply)")->capture_default_str();
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  if (const absl::Status status = Run(model_path, pose_path, betas_text, frame, out_path); !status.ok()) {
    return motionprior::program::Fail("motionprior-body", status);
  }
  return 0;
}
