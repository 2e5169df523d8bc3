#include "core/geometry/chamfer.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <vector>

namespace motionprior::geometry {
namespace {

// Random clouds of unequal sizes (1 point included) and meshes of V vertices
// spread over a similar region, so nearest neighbours are not trivial.
struct Problem {
  std::vector<at::Tensor> clouds;
  at::Tensor vertices;  // [F, V, 3]
};

Problem RandomProblem(const std::vector<int64_t>& point_counts, int64_t num_vertices, at::ScalarType dtype,
                      uint64_t seed) {
  torch::manual_seed(seed);
  Problem problem;
  for (int64_t count : point_counts) problem.clouds.push_back(torch::rand({count, 3}, dtype));
  problem.vertices =
      0.5 + 0.3 * torch::randn({static_cast<int64_t>(point_counts.size()), num_vertices, 3}, dtype);
  return problem;
}

PointCloudChamfer CreateOrDie(const std::vector<at::Tensor>& clouds) {
  auto chamfer = PointCloudChamfer::Create(clouds);
  EXPECT_TRUE(chamfer.ok()) << chamfer.status();
  return *std::move(chamfer);
}

void ExpectAgreesWithBruteForce(at::ScalarType dtype, double tolerance) {
  const Problem problem = RandomProblem({1, 37, 500, 1300}, 900, dtype, 1);
  const PointCloudChamfer chamfer = CreateOrDie(problem.clouds);
  ASSERT_EQ(chamfer.num_frames(), 4);
  const at::Tensor distance = chamfer.Distance(problem.vertices);
  ASSERT_EQ(distance.sizes(), (std::vector<int64_t>{4}));
  ASSERT_EQ(distance.scalar_type(), dtype);
  for (int64_t f = 0; f < 4; ++f) {
    const double expected = ChamferBruteForce(problem.clouds[f], problem.vertices[f]).item<double>();
    EXPECT_NEAR(distance[f].item<double>(), expected, tolerance * expected) << "frame " << f;
    EXPECT_GT(expected, 0.01);
  }
}

TEST(ChamferTest, AgreesWithBruteForceInDouble) { ExpectAgreesWithBruteForce(at::kDouble, 1e-12); }

TEST(ChamferTest, AgreesWithBruteForceInFloat) { ExpectAgreesWithBruteForce(at::kFloat, 2e-6); }

TEST(ChamferTest, AgreesWithBruteForceForMeshesFarFromTheClouds) {
  // A poor initial guess: meshes 1.5 m away and shrunk, so most searches run
  // far outside the observed clouds (and the mesh index's KD-tree fallback).
  Problem problem = RandomProblem({300, 80}, 700, at::kDouble, 6);
  problem.vertices = 0.2 * problem.vertices + torch::tensor({1.5, -0.3, 0.2}, torch::kDouble);
  const PointCloudChamfer chamfer = CreateOrDie(problem.clouds);
  const at::Tensor distance = chamfer.Distance(problem.vertices);
  for (int64_t f = 0; f < 2; ++f) {
    const double expected = ChamferBruteForce(problem.clouds[f], problem.vertices[f]).item<double>();
    EXPECT_GT(expected, 0.8);
    EXPECT_NEAR(distance[f].item<double>(), expected, 1e-12 * expected) << "frame " << f;
  }
}

TEST(ChamferTest, GradientMatchesBruteForce) {
  const Problem problem = RandomProblem({20, 300, 64}, 250, at::kDouble, 2);
  const PointCloudChamfer chamfer = CreateOrDie(problem.clouds);
  const at::Tensor weights = torch::tensor({1.0, -2.0, 0.5}, torch::kDouble);

  const at::Tensor v = problem.vertices.clone().requires_grad_(true);
  (chamfer.Distance(v) * weights).sum().backward();

  const at::Tensor v_ref = problem.vertices.clone().requires_grad_(true);
  at::Tensor loss = torch::zeros({}, torch::kDouble);
  for (int64_t f = 0; f < 3; ++f) loss = loss + weights[f] * ChamferBruteForce(problem.clouds[f], v_ref[f]);
  loss.backward();
  EXPECT_LT((v.grad() - v_ref.grad()).abs().max().item<double>(), 1e-13);
  EXPECT_GT(v.grad().abs().max().item<double>(), 1e-4);
}

TEST(ChamferTest, GradientMatchesFiniteDifferences) {
  const Problem problem = RandomProblem({7, 12}, 9, at::kDouble, 3);
  const PointCloudChamfer chamfer = CreateOrDie(problem.clouds);
  const at::Tensor weights = torch::tensor({1.0, 0.7}, torch::kDouble);
  auto loss = [&](const at::Tensor& v) { return (chamfer.Distance(v) * weights).sum(); };

  const at::Tensor v = problem.vertices.clone().requires_grad_(true);
  loss(v).backward();
  const at::Tensor analytic = v.grad();

  at::Tensor numeric = torch::zeros_like(problem.vertices);
  const double h = 1e-6;
  for (int64_t i = 0; i < problem.vertices.numel(); ++i) {
    at::Tensor plus = problem.vertices.clone(), minus = problem.vertices.clone();
    plus.view(-1)[i] += h;
    minus.view(-1)[i] -= h;
    numeric.view(-1)[i] = (loss(plus).item<double>() - loss(minus).item<double>()) / (2 * h);
  }
  EXPECT_LT((analytic - numeric).abs().max().item<double>(), 1e-7) << analytic << numeric;
  EXPECT_GT(analytic.abs().max().item<double>(), 1e-3);
}

TEST(ChamferTest, IdenticalSetsGiveZeroWithFiniteGradient) {
  torch::manual_seed(4);
  const at::Tensor vertices = torch::rand({3, 50, 3}, torch::kDouble);
  std::vector<at::Tensor> clouds;
  for (int64_t f = 0; f < 3; ++f) clouds.push_back(vertices[f].clone());
  const PointCloudChamfer chamfer = CreateOrDie(clouds);
  const at::Tensor v = vertices.clone().requires_grad_(true);
  const at::Tensor distance = chamfer.Distance(v);
  EXPECT_EQ(distance.abs().max().item<double>(), 0.0) << distance;
  distance.sum().backward();
  EXPECT_TRUE(v.grad().isfinite().all().item<bool>());
  EXPECT_EQ(v.grad().abs().max().item<double>(), 0.0);
}

TEST(ChamferTest, HandComputedSymmetricDefinition) {
  // Points P = {(0,0,0), (2,0,0)}, vertices V = {(0,0,0), (0,1,0), (3,0,0)}.
  // P -> V: 0 and 1 (2,0,0 is closest to 3,0,0), mean 1/2.
  // V -> P: 0, 1, 1, mean 2/3. Chamfer = (1/2 + 2/3) / 2 = 7/12.
  const at::Tensor points = torch::tensor({0.0, 0.0, 0.0, 2.0, 0.0, 0.0}, torch::kDouble).view({2, 3});
  const at::Tensor vertices =
      torch::tensor({0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 3.0, 0.0, 0.0}, torch::kDouble).view({3, 3});
  const PointCloudChamfer chamfer = CreateOrDie({points});
  const auto [points_to_mesh, mesh_to_points] = chamfer.OneSided(vertices.unsqueeze(0));
  EXPECT_NEAR(points_to_mesh.item<double>(), 0.5, 2e-6);
  EXPECT_NEAR(mesh_to_points.item<double>(), 2.0 / 3.0, 2e-6);
  EXPECT_NEAR(chamfer.Distance(vertices.unsqueeze(0)).item<double>(), 7.0 / 12.0, 2e-6);
  EXPECT_NEAR(ChamferBruteForce(points, vertices).item<double>(), 7.0 / 12.0, 2e-6);

  // Symmetric: exchanging the roles of the two sets gives the same value.
  const PointCloudChamfer swapped = CreateOrDie({vertices});
  EXPECT_NEAR(swapped.Distance(points.unsqueeze(0)).item<double>(), 7.0 / 12.0, 2e-6);
}

TEST(ChamferTest, ResultDoesNotDependOnThreadCount) {
  const Problem problem = RandomProblem({100, 200, 300, 400, 500}, 400, at::kFloat, 5);
  const PointCloudChamfer chamfer = CreateOrDie(problem.clouds);
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const at::Tensor one = chamfer.Distance(problem.vertices);
  at::set_num_threads(3);
  const at::Tensor three = chamfer.Distance(problem.vertices);
  at::set_num_threads(threads);
  EXPECT_TRUE(torch::equal(one, three));
}

TEST(ChamferTest, RejectsBadClouds) {
  EXPECT_FALSE(PointCloudChamfer::Create({}).ok());

  const at::Tensor good = torch::rand({10, 3});
  auto empty = PointCloudChamfer::Create({good, torch::zeros({0, 3})});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(empty.status().message().find("frame 1 is empty"), absl::string_view::npos) << empty.status();

  at::Tensor with_nan = torch::rand({10, 3});
  with_nan[4][1] = std::nan("");
  auto nan = PointCloudChamfer::Create({good, good, with_nan});
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.status().message().find("frame 2"), absl::string_view::npos) << nan.status();
  EXPECT_NE(nan.status().message().find("NaN"), absl::string_view::npos) << nan.status();

  auto shape = PointCloudChamfer::Create({torch::rand({10, 2})});
  ASSERT_FALSE(shape.ok());
  EXPECT_NE(shape.status().message().find("[P, 3]"), absl::string_view::npos) << shape.status();

  EXPECT_FALSE(PointCloudChamfer::Create({torch::ones({10, 3}, torch::kLong)}).ok());
}

TEST(ChamferTest, DistanceRejectsMismatchedOrNonFiniteVertices) {
  const PointCloudChamfer chamfer = CreateOrDie({torch::rand({10, 3}), torch::rand({20, 3})});
  EXPECT_THROW(chamfer.Distance(torch::rand({3, 50, 3})), c10::Error);  // 3 meshes for 2 clouds
  EXPECT_THROW(chamfer.Distance(torch::rand({2, 50, 2})), c10::Error);
  EXPECT_THROW(chamfer.Distance(torch::rand({2, 0, 3})), c10::Error);
  at::Tensor vertices = torch::rand({2, 50, 3});
  vertices[1][7][0] = std::nan("");
  try {
    chamfer.Distance(vertices);
    ADD_FAILURE() << "NaN vertices accepted";
  } catch (const c10::Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ChamferBruteForce(torch::zeros({0, 3}), torch::rand({5, 3})), c10::Error);
}

}  // namespace
}  // namespace motionprior::geometry
