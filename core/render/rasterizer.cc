#include "core/render/rasterizer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"

namespace motionprior::render {
namespace {

double Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 Sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

}  // namespace

Camera FrontCamera() { return Camera{{1, 0, 0}, {0, 1, 0}, {0, 0, -1}}; }
Camera SideCamera() { return Camera{{0, 0, -1}, {0, 1, 0}, {-1, 0, 0}}; }

absl::Status RenderOptions::Validate() const {
  if (width < 8 || height < 8 || width > 8192 || height > 8192) {
    return absl::InvalidArgumentError("RenderOptions: width and height must be in [8, 8192]");
  }
  if (!(margin >= 0 && margin < 0.5)) return absl::InvalidArgumentError("RenderOptions.margin must be in [0, 0.5)");
  if (!(ambient >= 0 && ambient <= 1)) return absl::InvalidArgumentError("RenderOptions.ambient must be in [0, 1]");
  if (frame_box) {
    for (int k = 0; k < 3; ++k) {
      const double lo = (*frame_box)[0][k], hi = (*frame_box)[1][k];
      if (!std::isfinite(lo) || !std::isfinite(hi) || lo > hi) {
        return absl::InvalidArgumentError("RenderOptions.frame_box must be finite with its first corner the lowest");
      }
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<Image> RenderMesh(const std::vector<double>& vertices, const std::vector<int64_t>& faces,
                                 const Camera& camera, const RenderOptions& options,
                                 const std::vector<std::array<uint8_t, 3>>& face_colours) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  const int64_t nv = static_cast<int64_t>(vertices.size() / 3);
  const int64_t nf = static_cast<int64_t>(faces.size() / 3);
  if (vertices.size() % 3 != 0 || faces.size() % 3 != 0 || nv == 0) {
    return absl::InvalidArgumentError("RenderMesh: vertices and faces must be non-empty lists of triples");
  }
  if (!face_colours.empty() && static_cast<int64_t>(face_colours.size()) != nf) {
    return absl::InvalidArgumentError(absl::StrCat("RenderMesh: ", face_colours.size(), " face colours for ", nf,
                                                   " faces"));
  }
  for (int64_t i : faces) {
    if (i < 0 || i >= nv) return absl::InvalidArgumentError(absl::StrCat("RenderMesh: face index ", i, " out of range"));
  }
  // Project to camera coordinates (x right, y up, depth along forward).
  std::vector<Vec3> cam(nv);
  double lo_x = INFINITY, hi_x = -INFINITY, lo_y = INFINITY, hi_y = -INFINITY;
  for (int64_t v = 0; v < nv; ++v) {
    const Vec3 p{vertices[3 * v], vertices[3 * v + 1], vertices[3 * v + 2]};
    cam[v] = {Dot(p, camera.right), Dot(p, camera.up), Dot(p, camera.forward)};
    lo_x = std::min(lo_x, cam[v][0]), hi_x = std::max(hi_x, cam[v][0]);
    lo_y = std::min(lo_y, cam[v][1]), hi_y = std::max(hi_y, cam[v][1]);
  }
  if (options.frame_box) {
    const auto& [lo, hi] = *options.frame_box;
    lo_x = lo_y = INFINITY;
    hi_x = hi_y = -INFINITY;
    for (int corner = 0; corner < 8; ++corner) {
      const Vec3 p{corner & 1 ? hi[0] : lo[0], corner & 2 ? hi[1] : lo[1], corner & 4 ? hi[2] : lo[2]};
      const double x = Dot(p, camera.right), y = Dot(p, camera.up);
      lo_x = std::min(lo_x, x), hi_x = std::max(hi_x, x);
      lo_y = std::min(lo_y, y), hi_y = std::max(hi_y, y);
    }
  }
  const double usable_w = options.width * (1 - 2 * options.margin);
  const double usable_h = options.height * (1 - 2 * options.margin);
  const double scale = std::min(usable_w / std::max(hi_x - lo_x, 1e-9), usable_h / std::max(hi_y - lo_y, 1e-9));
  const double cx = 0.5 * (lo_x + hi_x), cy = 0.5 * (lo_y + hi_y);
  std::vector<Vec3> screen(nv);
  for (int64_t v = 0; v < nv; ++v) {
    screen[v] = {0.5 * options.width + scale * (cam[v][0] - cx), 0.5 * options.height - scale * (cam[v][1] - cy),
                 cam[v][2]};
  }

  Image image;
  image.width = options.width;
  image.height = options.height;
  image.rgb.resize(static_cast<size_t>(options.width) * options.height * 3);
  for (size_t i = 0; i < image.rgb.size(); i += 3) {
    for (int c = 0; c < 3; ++c) image.rgb[i + c] = options.background[c];
  }
  std::vector<double> depth(static_cast<size_t>(options.width) * options.height,
                            std::numeric_limits<double>::infinity());
  // Light from the viewer, a little from above and the right.
  Vec3 light{0.3, 0.45, -1.0};
  const double ln = std::sqrt(Dot(light, light));
  for (double& x : light) x /= ln;

  for (int64_t f = 0; f < nf; ++f) {
    const Vec3& a = cam[faces[3 * f]];
    const Vec3& b = cam[faces[3 * f + 1]];
    const Vec3& c = cam[faces[3 * f + 2]];
    Vec3 n = Cross(Sub(b, a), Sub(c, a));
    const double nn = std::sqrt(Dot(n, n));
    if (nn <= 0) continue;
    const double lambert = std::abs(Dot(n, light)) / nn;
    const double shade = options.ambient + (1 - options.ambient) * lambert;
    const auto& base = face_colours.empty() ? options.colour : face_colours[f];
    std::array<uint8_t, 3> rgb;
    for (int k = 0; k < 3; ++k) rgb[k] = static_cast<uint8_t>(std::clamp(base[k] * shade, 0.0, 255.0));

    const Vec3& s0 = screen[faces[3 * f]];
    const Vec3& s1 = screen[faces[3 * f + 1]];
    const Vec3& s2 = screen[faces[3 * f + 2]];
    const double area = (s1[0] - s0[0]) * (s2[1] - s0[1]) - (s2[0] - s0[0]) * (s1[1] - s0[1]);
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({s0[0], s1[0], s2[0]}))));
    const int x1 = std::min(options.width - 1, static_cast<int>(std::ceil(std::max({s0[0], s1[0], s2[0]}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({s0[1], s1[1], s2[1]}))));
    const int y1 = std::min(options.height - 1, static_cast<int>(std::ceil(std::max({s0[1], s1[1], s2[1]}))));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double w0 = ((s1[0] - px) * (s2[1] - py) - (s2[0] - px) * (s1[1] - py)) / area;
        const double w1 = ((s2[0] - px) * (s0[1] - py) - (s0[0] - px) * (s2[1] - py)) / area;
        const double w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const double z = w0 * s0[2] + w1 * s1[2] + w2 * s2[2];
        const size_t at = static_cast<size_t>(y) * options.width + x;
        if (z >= depth[at]) continue;
        depth[at] = z;
        for (int k = 0; k < 3; ++k) image.rgb[3 * at + k] = rgb[k];
      }
    }
  }
  return image;
}

}  // namespace motionprior::render
