#include "core/geometry/nearest_neighbors.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace motionprior::geometry {
namespace {

double SquaredDistance(const double* a, const double* b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

// Checks that out[q] - offset is a nearest target of every query (by
// distance: ties may pick either point).
void ExpectNearest(const std::vector<double>& targets, const std::vector<double>& queries,
                   const std::vector<int64_t>& out, int64_t offset) {
  const int64_t num_targets = static_cast<int64_t>(targets.size() / 3);
  for (size_t q = 0; q < queries.size() / 3; ++q) {
    double best = std::numeric_limits<double>::infinity();
    for (int64_t t = 0; t < num_targets; ++t) best = std::min(best, SquaredDistance(&queries[3 * q], &targets[3 * t]));
    const int64_t found = out[q] - offset;
    ASSERT_GE(found, 0);
    ASSERT_LT(found, num_targets);
    EXPECT_EQ(SquaredDistance(&queries[3 * q], &targets[3 * found]), best) << "query " << q;
  }
}

// Points on a sphere of radius 0.5 (a surface, like a mesh) with some noise.
std::vector<double> SpherePoints(int64_t count, double noise, std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<double> xyz(3 * count);
  for (int64_t i = 0; i < count; ++i) {
    double d[3] = {normal(rng), normal(rng), normal(rng)};
    const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int a = 0; a < 3; ++a) xyz[3 * i + a] = 0.5 * d[a] / n + noise * normal(rng);
  }
  return xyz;
}

TEST(NearestNeighborsTest, GridAndKdTreeAreExactNearAndFarFromTheSet) {
  std::mt19937_64 rng(1);
  const std::vector<double> targets = SpherePoints(3000, 0.01, rng);
  // Queries near the surface (the grid's rings settle them), inside, and far
  // outside the grid (the KD-tree fallback).
  std::vector<double> queries = SpherePoints(2000, 0.03, rng);
  const std::vector<double> far = SpherePoints(200, 0.0, rng);
  for (double x : far) queries.push_back(4.0 * x);
  for (double x : far) queries.push_back(0.1 * x);
  const int64_t num_queries = static_cast<int64_t>(queries.size() / 3);

  GridIndex grid;
  grid.Rebuild(targets.data(), 3000);
  std::vector<int64_t> out(num_queries);
  grid.FindNearest(queries.data(), num_queries, 7, out.data());
  ExpectNearest(targets, queries, out, 7);

  const KdTreeIndex tree(targets.data(), 3000);
  tree.FindNearest(queries.data(), num_queries, 0, out.data());
  ExpectNearest(targets, queries, out, 0);
}

TEST(NearestNeighborsTest, GridHandlesDegenerateSetsAndReuse) {
  std::mt19937_64 rng(2);
  const std::vector<double> queries = SpherePoints(300, 0.2, rng);
  std::vector<int64_t> out(300);
  GridIndex grid;
  // One point; all points equal; points on a line; points on a plane; then a
  // normal set again in the same (reused) grid.
  const std::vector<std::vector<double>> sets = {
      {0.1, 0.2, 0.3},
      std::vector<double>(30, 0.25),
      [] {
        std::vector<double> line;
        for (int i = 0; i < 50; ++i) line.insert(line.end(), {0.02 * i, 0.0, 0.0});
        return line;
      }(),
      [] {
        std::vector<double> plane;
        for (int i = 0; i < 20; ++i) {
          for (int j = 0; j < 20; ++j) plane.insert(plane.end(), {0.05 * i - 0.5, 0.05 * j - 0.5, 0.1});
        }
        return plane;
      }(),
      SpherePoints(500, 0.0, rng),
  };
  for (const std::vector<double>& targets : sets) {
    grid.Rebuild(targets.data(), static_cast<int64_t>(targets.size() / 3));
    grid.FindNearest(queries.data(), 300, 0, out.data());
    ExpectNearest(targets, queries, out, 0);
  }
}

}  // namespace
}  // namespace motionprior::geometry
