#include "core/geometry/farthest_point_sampling.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <set>

namespace motionprior::geometry {
namespace {

// A dense cluster and a few far points: the subset takes the far points before
// it takes more than one point of the cluster.
TEST(FarthestPointSubsetTest, SpreadsOverThePointsInsteadOfFollowingTheirDensity) {
  torch::manual_seed(0);
  const at::Tensor cluster = 0.01 * torch::randn({500, 3}, torch::kDouble);
  const at::Tensor far = torch::tensor({3.0, 0.0, 0.0, -3.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, -3.0}, torch::kDouble)
                             .view({4, 3});
  const at::Tensor points = torch::cat({cluster, far});
  absl::StatusOr<at::Tensor> subset = FarthestPointSubset(points, 6);
  ASSERT_TRUE(subset.ok()) << subset.status();
  ASSERT_EQ(subset->size(0), 6);
  std::set<int64_t> chosen;
  for (int64_t k = 0; k < 6; ++k) chosen.insert(subset->data_ptr<int64_t>()[k]);
  EXPECT_EQ(chosen.size(), 6u);
  for (int64_t far_index = 500; far_index < 504; ++far_index) EXPECT_EQ(chosen.count(far_index), 1u) << far_index;

  // Every point is within the covering radius the greedy order promises: the
  // distance of the last chosen point to the others.
  const at::Tensor picked = points.index_select(0, *subset);
  const double radius = torch::cdist(picked.narrow(0, 5, 1), picked.narrow(0, 0, 5)).min().item<double>();
  const double farthest_left = torch::cdist(points, picked).amin(1).max().item<double>();
  EXPECT_LE(farthest_left, radius + 1e-12);
}

TEST(FarthestPointSubsetTest, IsDeterministicAndHandlesDuplicatesAndSmallSets) {
  const at::Tensor same = torch::zeros({5, 3}, torch::kFloat);
  absl::StatusOr<at::Tensor> subset = FarthestPointSubset(same, 3);
  ASSERT_TRUE(subset.ok());
  EXPECT_EQ(std::set<int64_t>(subset->data_ptr<int64_t>(), subset->data_ptr<int64_t>() + 3).size(), 3u);
  absl::StatusOr<at::Tensor> all = FarthestPointSubset(same, 9);
  ASSERT_TRUE(all.ok());
  EXPECT_TRUE(torch::equal(*all, torch::arange(5, torch::kLong)));
  const at::Tensor random = torch::rand({200, 3});
  EXPECT_TRUE(torch::equal(*FarthestPointSubset(random, 20), *FarthestPointSubset(random, 20)));
}

TEST(FarthestPointSubsetTest, RefusesBadInput) {
  EXPECT_EQ(FarthestPointSubset(torch::zeros({4, 2}), 2).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FarthestPointSubset(torch::zeros({0, 3}), 2).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(FarthestPointSubset(torch::zeros({4, 3}), 0).status().code(), absl::StatusCode::kInvalidArgument);
  at::Tensor nan = torch::zeros({4, 3});
  nan[2][1] = std::nan("");
  const absl::Status status = FarthestPointSubset(nan, 2).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("points[2]"), std::string::npos) << status;
}

}  // namespace
}  // namespace motionprior::geometry
