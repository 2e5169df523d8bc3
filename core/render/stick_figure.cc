#include "core/render/stick_figure.h"

#include <cmath>

namespace motionprior::render {
namespace {

Vec3 Sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double Norm(const Vec3& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
Vec3 Scale(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }

// A box spanning `from` -> `to` with a square cross-section of half width
// `h` about the axis (a cube when the two are the same point and `u`, `v`
// span the other two axes).
void AddBox(const Vec3& from, const Vec3& to, const Vec3& u, const Vec3& v, double h,
            const std::array<uint8_t, 3>& colour, ColouredMesh* mesh) {
  const int64_t base = static_cast<int64_t>(mesh->vertices.size() / 3);
  for (const Vec3& end : {from, to}) {
    for (const auto& [a, b] : {std::pair{-1.0, -1.0}, {1.0, -1.0}, {1.0, 1.0}, {-1.0, 1.0}}) {
      for (int k = 0; k < 3; ++k) mesh->vertices.push_back(end[k] + h * (a * u[k] + b * v[k]));
    }
  }
  // Corners 0-3 at `from`, 4-7 at `to`: two caps and four sides.
  constexpr int kQuads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  for (const auto& q : kQuads) {
    for (const auto& tri : {std::array<int, 3>{q[0], q[1], q[2]}, std::array<int, 3>{q[0], q[2], q[3]}}) {
      for (int i : tri) mesh->faces.push_back(base + i);
      mesh->face_colours.push_back(colour);
    }
  }
}

}  // namespace

ColouredMesh StickFigureMesh(const StickFigure& figure, const StickFigureStyle& style) {
  ColouredMesh mesh;
  const int64_t n = static_cast<int64_t>(figure.joints.size());
  for (int64_t j = 0; j < n; ++j) {
    const int64_t p = j < static_cast<int64_t>(figure.parents.size()) ? figure.parents[j] : -1;
    if (p < 0 || p >= n) continue;
    const Vec3 axis = Sub(figure.joints[j], figure.joints[p]);
    const double length = Norm(axis);
    if (length < 1e-9) continue;
    const Vec3 d = Scale(axis, 1.0 / length);
    // Any direction not along the bone gives the cross-section's axes.
    const Vec3 helper = std::abs(d[1]) < 0.9 ? Vec3{0, 1, 0} : Vec3{1, 0, 0};
    const Vec3 u = Scale(Cross(d, helper), 1.0 / Norm(Cross(d, helper)));
    const Vec3 v = Cross(d, u);
    AddBox(figure.joints[p], figure.joints[j], u, v, style.bone_half_width, style.bone_colour, &mesh);
  }
  for (int64_t j = 0; j < n; ++j) {
    const auto& colour = j < static_cast<int64_t>(figure.joint_colours.size()) ? figure.joint_colours[j]
                                                                                : style.joint_colour;
    const Vec3& c = figure.joints[j];
    const double h = style.joint_half_width;
    AddBox({c[0], c[1], c[2] - h}, {c[0], c[1], c[2] + h}, {1, 0, 0}, {0, 1, 0}, h, colour, &mesh);
  }
  return mesh;
}

}  // namespace motionprior::render
