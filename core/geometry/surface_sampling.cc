#include "core/geometry/surface_sampling.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::geometry {
namespace {

// SplitMix64 (Steele et al.): a small, well-mixed generator. We use our own
// generator and distributions instead of <random>'s, whose distributions are
// implementation-defined, so a seed gives the same clouds on every platform.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t state) : state_(state) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  // Standard normal by Box-Muller; the second value of each pair is kept.
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - Uniform();  // (0, 1]: log stays finite
    const double u2 = Uniform();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    constexpr double kTwoPi = 6.283185307179586476925;
    spare_ = radius * std::sin(kTwoPi * u2);
    has_spare_ = true;
    return radius * std::cos(kTwoPi * u2);
  }

 private:
  uint64_t state_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// The stream of frame f: mixing the seed first keeps (seed, f) and (seed + 1, f - 1)
// apart.
uint64_t FrameStreamSeed(uint64_t seed, int64_t frame) {
  SplitMix64 mix(seed);
  return mix.Next() ^ (static_cast<uint64_t>(frame) * 0xD1B54A32D192ED03ull);
}

absl::Status ValidateArguments(const at::Tensor& vertices, const at::Tensor& faces,
                               const SurfaceSamplingOptions& options) {
  if (!vertices.defined() || vertices.dim() != 3 || vertices.size(2) != 3) {
    return absl::InvalidArgumentError(absl::StrCat(
        "SampleSurface: vertices must be [F, V, 3], got ",
        vertices.defined() ? c10::str(vertices.sizes()) : std::string("an undefined tensor")));
  }
  if (vertices.scalar_type() != at::kFloat && vertices.scalar_type() != at::kDouble) {
    return absl::InvalidArgumentError(
        absl::StrCat("SampleSurface: vertices must be float32 or float64, got ", c10::toString(vertices.scalar_type())));
  }
  if (vertices.size(0) < 1) return absl::InvalidArgumentError("SampleSurface: vertices has no frames");
  if (!faces.defined() || faces.dim() != 2 || faces.size(1) != 3 || faces.size(0) < 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "SampleSurface: faces must be [T, 3] with T >= 1, got ",
        faces.defined() ? c10::str(faces.sizes()) : std::string("an undefined tensor")));
  }
  if (faces.scalar_type() != at::kLong) {
    return absl::InvalidArgumentError(
        absl::StrCat("SampleSurface: faces must be int64, got ", c10::toString(faces.scalar_type())));
  }
  if (options.points_per_frame < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("SampleSurface: points_per_frame must be >= 1, got ", options.points_per_frame));
  }
  if (!std::isfinite(options.noise_std) || options.noise_std < 0.0) {
    return absl::InvalidArgumentError(
        absl::StrCat("SampleSurface: noise_std must be finite and >= 0, got ", options.noise_std));
  }
  const int64_t num_vertices = vertices.size(1);
  const int64_t min_index = faces.min().item<int64_t>();
  const int64_t max_index = faces.max().item<int64_t>();
  if (min_index < 0 || max_index >= num_vertices) {
    return absl::InvalidArgumentError(absl::StrCat("SampleSurface: face indices must be in [0, ", num_vertices,
                                                   "), found ", min_index < 0 ? min_index : max_index));
  }
  return absl::OkStatus();
}

// Twice the area of every triangle of one frame, and the running sum (the
// inverse-CDF table for choosing a triangle).
void TriangleAreaCdf(const double* v, const int64_t* faces, int64_t num_faces, std::vector<double>& cdf) {
  double total = 0.0;
  for (int64_t t = 0; t < num_faces; ++t) {
    const double* a = v + 3 * faces[3 * t];
    const double* b = v + 3 * faces[3 * t + 1];
    const double* c = v + 3 * faces[3 * t + 2];
    const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                         e1[0] * e2[1] - e1[1] * e2[0]};
    total += std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    cdf[t] = total;
  }
}

}  // namespace

absl::StatusOr<at::Tensor> SampleSurface(const at::Tensor& vertices, const at::Tensor& faces,
                                         const SurfaceSamplingOptions& options) {
  return CatchTorchErrors("SampleSurface", [&]() -> absl::StatusOr<at::Tensor> {
    MP_RETURN_IF_ERROR(ValidateArguments(vertices, faces, options));
    const at::Tensor v = vertices.detach().to(at::kDouble).contiguous();
    const at::Tensor f = faces.contiguous();
    const int64_t num_frames = v.size(0);
    const int64_t num_vertices = v.size(1);
    const int64_t num_faces = f.size(0);
    const int64_t num_points = options.points_per_frame;
    at::Tensor out = at::empty({num_frames, num_points, 3}, v.options());
    std::vector<int64_t> bad_area_frames(num_frames, 0);

    const double* v_data = v.data_ptr<double>();
    const int64_t* f_data = f.data_ptr<int64_t>();
    double* out_data = out.data_ptr<double>();
    // Each frame draws from its own stream, so the split into threads does not
    // change the result.
    at::parallel_for(0, num_frames, 1, [&](int64_t first, int64_t last) {
      std::vector<double> cdf(num_faces);
      for (int64_t frame = first; frame < last; ++frame) {
        const double* fv = v_data + frame * num_vertices * 3;
        TriangleAreaCdf(fv, f_data, num_faces, cdf);
        const double total = cdf.back();
        if (!(total > 0.0) || !std::isfinite(total)) {
          bad_area_frames[frame] = 1;
          continue;
        }
        SplitMix64 rng(FrameStreamSeed(options.seed, frame));
        double* fo = out_data + frame * num_points * 3;
        for (int64_t p = 0; p < num_points; ++p) {
          // First triangle whose running area exceeds u * total; zero-area
          // triangles never satisfy it. min() guards u * total rounding up to total.
          const double target = rng.Uniform() * total;
          const int64_t t = std::min<int64_t>(
              std::upper_bound(cdf.begin(), cdf.end(), target) - cdf.begin(), num_faces - 1);
          const double* a = fv + 3 * f_data[3 * t];
          const double* b = fv + 3 * f_data[3 * t + 1];
          const double* c = fv + 3 * f_data[3 * t + 2];
          // Uniform in the triangle: s = sqrt(r1) spreads the points evenly over
          // the area instead of piling them up at vertex a.
          const double s = std::sqrt(rng.Uniform());
          const double r2 = rng.Uniform();
          const double wa = 1.0 - s, wb = s * (1.0 - r2), wc = s * r2;
          for (int k = 0; k < 3; ++k) fo[3 * p + k] = wa * a[k] + wb * b[k] + wc * c[k];
          if (options.noise_std > 0.0) {
            for (int k = 0; k < 3; ++k) fo[3 * p + k] += options.noise_std * rng.Normal();
          }
        }
      }
    });
    for (int64_t frame = 0; frame < num_frames; ++frame) {
      if (bad_area_frames[frame]) {
        return absl::InvalidArgumentError(absl::StrCat(
            "SampleSurface: frame ", frame, " has a total surface area that is zero or not finite"));
      }
    }
    return out.to(vertices.scalar_type());
  });
}

}  // namespace motionprior::geometry
