// motionprior-render-body: renders a body model to PNG with the project's CPU
// rasterizer (front or side; T-pose or the large test pose; one body per
// --betas, side by side).
//
//   motionprior-render-body --model models/open_body.npz --view front --out body.png
//   motionprior-render-body --betas=-2 --betas=0 --betas=2 --out betas.png
//   motionprior-render-body --pose large --mark-flipped --out pose.png
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "core/body/body_model.h"
#include "core/body/makehuman/pose_check.h"
#include "core/render/png.h"
#include "core/render/rasterizer.h"
#include "tools/support/program.h"

namespace {

namespace program = motionprior::program;
constexpr char kProgram[] = "motionprior-render-body";

}  // namespace

int main(int argc, char** argv) {
  namespace mh = motionprior::body::makehuman;
  namespace render = motionprior::render;
  std::string model_path = "models/open_body.npz", out = "body.png", view = "front", pose = "tpose";
  std::vector<std::string> betas_list;
  bool mark_flipped = false;
  double joint_radius = 0.10;
  render::RenderOptions options;
  CLI::App app{"Renders a body model to PNG."};
  app.add_option("--model", model_path, "SMPL-layout .npz")->capture_default_str();
  app.add_option("--out", out, "output PNG")->capture_default_str();
  app.add_option("--view", view, "front, side, back or below")->capture_default_str();
  app.add_option("--pose", pose, "tpose or large (deep knee bend, arms up)")->capture_default_str();
  app.add_option("--betas", betas_list, "comma-separated betas of one body; repeat for a row of bodies");
  app.add_option("--width", options.width, "pixels per body")->capture_default_str();
  app.add_option("--height", options.height, "pixels")->capture_default_str();
  app.add_flag("--mark-flipped", mark_flipped, "colour flipped triangles red and print how many");
  app.add_option("--joint-radius", joint_radius, "metres: flips closer than this to a bent joint count as at the joint")
      ->capture_default_str();
  if (std::optional<int> exit = motionprior::program::ParseCommandLine(app, argc, argv)) return *exit;
  if (view != "front" && view != "side" && view != "back" && view != "below") {
    return program::Fail(kProgram, absl::InvalidArgumentError("--view must be front, side, back or below"));
  }
  if (pose != "tpose" && pose != "large") {
    return program::Fail(kProgram, absl::InvalidArgumentError("--pose must be tpose or large"));
  }
  if (betas_list.empty()) betas_list.push_back("");

  absl::StatusOr<motionprior::body::BodyModel> model = motionprior::body::BodyModel::Load(model_path);
  if (!model.ok()) return program::Fail(kProgram, model.status());
  render::Camera camera = view == "front" ? render::FrontCamera() : render::SideCamera();
  if (view == "back") camera = render::Camera{{-1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  if (view == "below") camera = render::Camera{{1, 0, 0}, {0, 0, 1}, {0, 1, 0}};
  mh::LocalRotations rotations;
  rotations.fill(Eigen::Matrix3d::Identity());
  if (pose == "large") rotations = mh::LargeTestPose();

  std::vector<double> vertices;
  std::vector<int64_t> faces;
  std::vector<std::array<uint8_t, 3>> colours;
  double offset = 0.0;
  for (const std::string& text : betas_list) {
    std::vector<double> betas;
    for (absl::string_view part : absl::StrSplit(text, ',', absl::SkipEmpty())) {
      double b = 0;
      if (!absl::SimpleAtod(part, &b)) {
        return program::Fail(kProgram, absl::InvalidArgumentError("--betas: not a number list: " + text));
      }
      betas.push_back(b);
    }
    absl::StatusOr<mh::PosedVertices> posed = mh::PoseModel(*model, betas, rotations);
    if (!posed.ok()) return program::Fail(kProgram, posed.status());
    std::vector<char> flipped(posed->faces.size() / 3, 0);
    if (mark_flipped) {
      absl::StatusOr<mh::FlipReport> report = mh::CountFlippedTriangles(*model, betas, rotations, joint_radius);
      if (!report.ok()) return program::Fail(kProgram, report.status());
      std::printf("betas [%s]: %s\n", text.c_str(), report->BriefReport().c_str());
      flipped = report->face_flipped;
    }
    // Place the bodies side by side along the image's x axis.
    double lo = 1e9, hi = -1e9;
    for (size_t v = 0; v < posed->vertices.size() / 3; ++v) {
      const double x = camera.right[0] * posed->vertices[3 * v] + camera.right[1] * posed->vertices[3 * v + 1] +
                       camera.right[2] * posed->vertices[3 * v + 2];
      lo = std::min(lo, x), hi = std::max(hi, x);
    }
    const double shift = vertices.empty() ? 0.0 : offset - lo;
    const int64_t base = static_cast<int64_t>(vertices.size() / 3);
    for (size_t v = 0; v < posed->vertices.size() / 3; ++v) {
      for (int k = 0; k < 3; ++k) vertices.push_back(posed->vertices[3 * v + k] + shift * camera.right[k]);
    }
    for (int64_t f : posed->faces) faces.push_back(f + base);
    for (char c : flipped) colours.push_back(c ? std::array<uint8_t, 3>{220, 30, 30} : options.colour);
    offset = hi + shift + 0.15 * (hi - lo) + 0.05;
  }
  options.width *= static_cast<int>(betas_list.size());
  absl::StatusOr<render::Image> image = render::RenderMesh(vertices, faces, camera, options, colours);
  if (!image.ok()) return program::Fail(kProgram, image.status());
  if (absl::Status s = render::WritePng(out, *image); !s.ok()) return program::Fail(kProgram, s);
  std::printf("wrote %s (%dx%d)\n", out.c_str(), image->width, image->height);
  return 0;
}
