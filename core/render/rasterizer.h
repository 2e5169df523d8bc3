// File: rasterizer.h
//
// A small CPU rasterizer for looking at body meshes: orthographic camera,
// z-buffer, flat Lambert shading (two-sided, so a flipped triangle still
// shows), optional per-face colours. The camera looks along `forward`; the
// view is fitted to the mesh's bounds with a margin.
//
//   render::Camera camera = render::FrontCamera();  // looks along -Z (at the body's face)
//   MP_ASSIGN_OR_RETURN(render::Image image, render::RenderMesh(vertices, faces, camera, {}));
#ifndef MOTIONPRIOR_CORE_RENDER_RASTERIZER_H_
#define MOTIONPRIOR_CORE_RENDER_RASTERIZER_H_

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "core/render/png.h"

namespace motionprior::render {

using Vec3 = std::array<double, 3>;

struct Camera {
  Vec3 right{1, 0, 0};     // image +x in the world
  Vec3 up{0, 1, 0};        // image +y (up) in the world
  Vec3 forward{0, 0, -1};  // viewing direction (away from the viewer)
};
// Looking at the front of a body that faces +Z (its left on the image's right).
Camera FrontCamera();
// Looking at the body's left side (from +X).
Camera SideCamera();

struct RenderOptions {
  int width = 600;    // pixels
  int height = 900;   // pixels
  double margin = 0.05;  // fraction of the image kept free around the mesh
  std::array<uint8_t, 3> background{255, 255, 255};
  std::array<uint8_t, 3> colour{200, 170, 150};  // default face colour
  double ambient = 0.25;  // light added to every face, 0..1
  // Fit this world-space box (lowest and highest corner) into the image
  // instead of the mesh's own bounds: the same framing in every frame of an
  // animation, or for a skeleton drawn beside its body.
  std::optional<std::array<Vec3, 2>> frame_box;
  absl::Status Validate() const;
};

// vertices: V x 3 (flat, x y z); faces: F x 3 (flat). face_colours, when not
// empty, gives one RGB per face.
absl::StatusOr<Image> RenderMesh(const std::vector<double>& vertices, const std::vector<int64_t>& faces,
                                 const Camera& camera, const RenderOptions& options,
                                 const std::vector<std::array<uint8_t, 3>>& face_colours = {});

}  // namespace motionprior::render

#endif  // MOTIONPRIOR_CORE_RENDER_RASTERIZER_H_
