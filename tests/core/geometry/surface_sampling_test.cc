#include "core/geometry/surface_sampling.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace motionprior::geometry {
namespace {

// An irregular octahedron (8 triangles of different areas), differently
// scaled and moved in each of three frames.
struct Mesh {
  at::Tensor vertices;  // [F, V, 3] float64
  at::Tensor faces;     // [T, 3] int64
};

Mesh Octahedron() {
  const at::Tensor base = torch::tensor({1.0, 0.0, 0.0, -0.5, 0.1, 0.0, 0.0, 2.0, 0.0,  //
                                         0.1, -0.7, 0.2, 0.0, 0.0, 1.5, 0.2, 0.1, -0.3},
                                        torch::kDouble)
                              .view({6, 3});
  const at::Tensor faces = torch::tensor({0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5},
                                         torch::kLong)
                               .view({8, 3});
  const at::Tensor scale = torch::tensor({1.0, 0.5, 2.0}, torch::kDouble).view({3, 1, 1});
  const at::Tensor shift = torch::tensor({0.0, 0.0, 0.0, 1.0, 2.0, 3.0, -1.0, 0.0, 0.5}, torch::kDouble).view({3, 1, 3});
  return {base.unsqueeze(0) * scale + shift, faces};
}

at::Tensor SampleOrDie(const at::Tensor& vertices, const at::Tensor& faces, const SurfaceSamplingOptions& options) {
  auto points = SampleSurface(vertices, faces, options);
  EXPECT_TRUE(points.ok()) << points.status();
  return points.ok() ? *points : at::Tensor();
}

// Distance from p to triangle abc (Ericson, Real-Time Collision Detection, 5.1.5).
double PointTriangleDistance(const double* p, const double* a, const double* b, const double* c) {
  auto sub = [](const double* x, const double* y, double* out) {
    for (int k = 0; k < 3; ++k) out[k] = x[k] - y[k];
  };
  auto dot = [](const double* x, const double* y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
  double ab[3], ac[3], ap[3], bp[3], cp[3], q[3];
  sub(b, a, ab);
  sub(c, a, ac);
  sub(p, a, ap);
  auto at_weights = [&](double v, double w) {
    for (int k = 0; k < 3; ++k) q[k] = a[k] + v * ab[k] + w * ac[k];
  };
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  sub(p, b, bp);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  sub(p, c, cp);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  const double va = d3 * d6 - d5 * d4, vb = d5 * d2 - d1 * d6, vc = d1 * d4 - d3 * d2;
  if (d1 <= 0 && d2 <= 0) {
    at_weights(0, 0);
  } else if (d3 >= 0 && d4 <= d3) {
    at_weights(1, 0);
  } else if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    at_weights(d1 / (d1 - d3), 0);
  } else if (d6 >= 0 && d5 <= d6) {
    at_weights(0, 1);
  } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    at_weights(0, d2 / (d2 - d6));
  } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    at_weights(1 - w, w);
  } else {
    const double denom = 1.0 / (va + vb + vc);
    at_weights(vb * denom, vc * denom);
  }
  double d[3];
  sub(p, q, d);
  return std::sqrt(dot(d, d));
}

TEST(SurfaceSamplingTest, DeterministicPerSeedAndDifferentPerFrame) {
  const Mesh mesh = Octahedron();
  SurfaceSamplingOptions options;
  options.points_per_frame = 500;
  options.seed = 7;
  const at::Tensor a = SampleOrDie(mesh.vertices, mesh.faces, options);
  const at::Tensor b = SampleOrDie(mesh.vertices, mesh.faces, options);
  ASSERT_EQ(a.sizes(), (std::vector<int64_t>{3, 500, 3}));
  EXPECT_TRUE(torch::equal(a, b));
  options.seed = 8;
  const at::Tensor c = SampleOrDie(mesh.vertices, mesh.faces, options);
  EXPECT_GT((a - c).abs().max().item<double>(), 0.1);

  // Frames of identical meshes still get their own streams.
  const at::Tensor same = mesh.vertices[0].unsqueeze(0).expand({2, 6, 3});
  const at::Tensor two = SampleOrDie(same, mesh.faces, options);
  EXPECT_GT((two[0] - two[1]).abs().max().item<double>(), 0.1);
}

TEST(SurfaceSamplingTest, ResultDoesNotDependOnThreadCount) {
  const Mesh mesh = Octahedron();
  SurfaceSamplingOptions options;
  options.points_per_frame = 300;
  options.noise_std = 0.01;
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const at::Tensor one = SampleOrDie(mesh.vertices, mesh.faces, options);
  at::set_num_threads(3);
  const at::Tensor three = SampleOrDie(mesh.vertices, mesh.faces, options);
  at::set_num_threads(threads);
  EXPECT_TRUE(torch::equal(one, three));
}

TEST(SurfaceSamplingTest, PointsLieOnTheMesh) {
  const Mesh mesh = Octahedron();
  SurfaceSamplingOptions options;
  options.points_per_frame = 2000;
  const at::Tensor points = SampleOrDie(mesh.vertices, mesh.faces, options);
  const at::Tensor v = mesh.vertices.contiguous();
  const auto f = mesh.faces.accessor<int64_t, 2>();
  double worst = 0.0;
  for (int64_t frame = 0; frame < 3; ++frame) {
    const at::Tensor fp = points[frame].contiguous();
    const at::Tensor fv = v[frame].contiguous();
    const double* vd = fv.data_ptr<double>();
    for (int64_t p = 0; p < 2000; ++p) {
      const double* point = fp.data_ptr<double>() + 3 * p;
      double nearest = std::numeric_limits<double>::infinity();
      for (int64_t t = 0; t < f.size(0); ++t) {
        nearest = std::min(nearest, PointTriangleDistance(point, vd + 3 * f[t][0], vd + 3 * f[t][1], vd + 3 * f[t][2]));
      }
      worst = std::max(worst, nearest);
    }
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(SurfaceSamplingTest, FollowsAreaAndIsUniformInsideTriangles) {
  // A triangle of area 4.5 at z = 0 and one of area 0.5 at z = 1 (1/10 of the
  // total), in float32 to check the dtype is kept.
  const at::Tensor vertices = torch::tensor({0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 3.0, 0.0,  //
                                             0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.0, 1.0, 1.0},
                                            torch::kFloat)
                                  .view({1, 6, 3});
  const at::Tensor faces = torch::tensor({0, 1, 2, 3, 4, 5}, torch::kLong).view({2, 3});
  SurfaceSamplingOptions options;
  options.points_per_frame = 20000;
  options.seed = 11;
  const at::Tensor points = SampleOrDie(vertices, faces, options)[0];
  ASSERT_EQ(points.scalar_type(), at::kFloat);
  const at::Tensor on_small = points.select(1, 2) > 0.5;
  const double fraction = on_small.to(torch::kDouble).mean().item<double>();
  // Binomial standard error sqrt(0.1 * 0.9 / 20000) = 0.0021: 5 sigma.
  EXPECT_NEAR(fraction, 0.1, 0.0106);

  // Uniform inside the big triangle: mean at the centroid (1, 1), per-axis
  // standard deviation sqrt(2) / 2 (variance of a uniform right triangle of
  // legs 3: 9 / 18). Standard error of the mean ~0.005.
  const at::Tensor big = points.index({~on_small});
  const at::Tensor mean = big.mean(0);
  EXPECT_NEAR(mean[0].item<double>(), 1.0, 0.03);
  EXPECT_NEAR(mean[1].item<double>(), 1.0, 0.03);
  EXPECT_NEAR(big.select(1, 0).std().item<double>(), std::sqrt(0.5), 0.03);
}

TEST(SurfaceSamplingTest, NoiseHasTheRequestedStandardDeviation) {
  // A flat triangle at z = 0: every point's z is pure noise.
  const at::Tensor vertices =
      torch::tensor({0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0}, torch::kDouble).view({1, 3, 3}).repeat({4, 1, 1});
  const at::Tensor faces = torch::tensor({0, 1, 2}, torch::kLong).view({1, 3});
  SurfaceSamplingOptions options;
  options.points_per_frame = 10000;
  options.noise_std = 0.02;
  const at::Tensor z = SampleOrDie(vertices, faces, options).select(2, 2);
  // 40,000 samples: the relative standard error of the std is ~0.35 %.
  EXPECT_NEAR(z.std().item<double>(), 0.02, 0.02 * 0.02);
  EXPECT_NEAR(z.mean().item<double>(), 0.0, 0.0005);
  // Roughly Gaussian tails: ~4.55 % beyond 2 sigma.
  const double beyond = (z.abs() > 0.04).to(torch::kDouble).mean().item<double>();
  EXPECT_NEAR(beyond, 0.0455, 0.006);
}

TEST(SurfaceSamplingTest, RejectsBadInput) {
  const Mesh mesh = Octahedron();
  const SurfaceSamplingOptions options;
  auto message = [](const absl::StatusOr<at::Tensor>& result) {
    EXPECT_FALSE(result.ok());
    EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
    return std::string(result.status().message());
  };
  EXPECT_NE(message(SampleSurface(mesh.vertices[0], mesh.faces, options)).find("vertices must be [F, V, 3]"),
            std::string::npos);
  EXPECT_NE(message(SampleSurface(mesh.vertices, mesh.faces.t(), options)).find("faces must be [T, 3]"),
            std::string::npos);
  EXPECT_NE(message(SampleSurface(mesh.vertices, mesh.faces.to(torch::kInt), options)).find("int64"),
            std::string::npos);
  EXPECT_NE(message(SampleSurface(mesh.vertices.to(torch::kLong), mesh.faces, options)).find("float32"),
            std::string::npos);

  at::Tensor out_of_range = mesh.faces.clone();
  out_of_range[3][1] = 6;
  EXPECT_NE(message(SampleSurface(mesh.vertices, out_of_range, options)).find("found 6"), std::string::npos);
  out_of_range[3][1] = -1;
  EXPECT_NE(message(SampleSurface(mesh.vertices, out_of_range, options)).find("found -1"), std::string::npos);

  at::Tensor collapsed = mesh.vertices.clone();
  collapsed[1] = 0.0;
  EXPECT_NE(message(SampleSurface(collapsed, mesh.faces, options)).find("frame 1 has a total surface area"),
            std::string::npos);
  at::Tensor with_nan = mesh.vertices.clone();
  with_nan[2][3][0] = std::nan("");
  EXPECT_NE(message(SampleSurface(with_nan, mesh.faces, options)).find("frame 2"), std::string::npos);

  SurfaceSamplingOptions no_points;
  no_points.points_per_frame = 0;
  EXPECT_NE(message(SampleSurface(mesh.vertices, mesh.faces, no_points)).find("points_per_frame"),
            std::string::npos);
  SurfaceSamplingOptions negative_noise;
  negative_noise.noise_std = -0.1;
  EXPECT_NE(message(SampleSurface(mesh.vertices, mesh.faces, negative_noise)).find("noise_std"), std::string::npos);
}

}  // namespace
}  // namespace motionprior::geometry
