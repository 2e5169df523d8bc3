// File: stick_figure.h
//
// A skeleton as a mesh the rasterizer draws (rasterizer.h): a square beam per
// bone and a cube per joint, so a source rig can be drawn beside the body it
// was retargeted onto, or its rest pose with the mapped joints marked.
#ifndef MOTIONPRIOR_CORE_RENDER_STICK_FIGURE_H_
#define MOTIONPRIOR_CORE_RENDER_STICK_FIGURE_H_

#include <array>
#include <cstdint>
#include <vector>

#include "core/render/rasterizer.h"

namespace motionprior::render {

struct StickFigure {
  std::vector<Vec3> joints;      // world positions
  std::vector<int64_t> parents;  // [joints]; -1: no bone to a parent
  // One colour per joint cube; empty: every joint `joint_colour`.
  std::vector<std::array<uint8_t, 3>> joint_colours;
};

struct StickFigureStyle {
  double bone_half_width = 0.012;  // metres
  double joint_half_width = 0.022;
  std::array<uint8_t, 3> bone_colour{150, 150, 150};
  std::array<uint8_t, 3> joint_colour{90, 90, 90};
};

struct ColouredMesh {
  std::vector<double> vertices;  // V x 3, flat
  std::vector<int64_t> faces;    // F x 3, flat
  std::vector<std::array<uint8_t, 3>> face_colours;  // [F]
};

// Bones of zero length get no beam; joints with a parent index out of range
// are drawn without a bone.
ColouredMesh StickFigureMesh(const StickFigure& figure, const StickFigureStyle& style = {});

}  // namespace motionprior::render

#endif  // MOTIONPRIOR_CORE_RENDER_STICK_FIGURE_H_
