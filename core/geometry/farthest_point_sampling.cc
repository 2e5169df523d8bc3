#include "core/geometry/farthest_point_sampling.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"

namespace motionprior::geometry {

absl::StatusOr<at::Tensor> FarthestPointSubset(const at::Tensor& points, int64_t count) {
  if (!points.defined() || points.dim() != 2 || points.size(1) != 3) {
    return absl::InvalidArgumentError(absl::StrCat("points: expected [N, 3], got ",
                                                   points.defined() ? c10::str(points.sizes()) : "nothing"));
  }
  if (count < 1) return absl::InvalidArgumentError(absl::StrCat("count: must be >= 1, got ", count));
  const int64_t n = points.size(0);
  if (n == 0) return absl::InvalidArgumentError("points: empty");
  if (count >= n) return at::arange(n, at::kLong);
  const at::Tensor p = points.to(at::kDouble).contiguous();
  const double* xyz = p.data_ptr<double>();
  double centroid[3] = {0, 0, 0};
  for (int64_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(xyz[3 * i + a])) {
        return absl::InvalidArgumentError(absl::StrCat("points[", i, "] is not finite"));
      }
      centroid[a] += xyz[3 * i + a] / n;
    }
  }
  auto squared_distance = [&](int64_t i, const double* q) {
    double d = 0;
    for (int a = 0; a < 3; ++a) d += (xyz[3 * i + a] - q[a]) * (xyz[3 * i + a] - q[a]);
    return d;
  };
  // nearest[i]: squared distance from point i to the chosen subset so far.
  std::vector<double> nearest(n);
  int64_t next = 0;
  for (int64_t i = 0; i < n; ++i) {
    nearest[i] = squared_distance(i, centroid);
    if (nearest[i] > nearest[next]) next = i;
  }
  // Taken points are skipped explicitly, so duplicates never repeat an index.
  std::vector<char> taken(n, 0);
  at::Tensor chosen = at::empty({count}, at::kLong);
  int64_t* out = chosen.data_ptr<int64_t>();
  for (int64_t k = 0; k < count; ++k) {
    out[k] = next;
    taken[next] = 1;
    const double* q = xyz + 3 * next;
    int64_t farthest = -1;
    for (int64_t i = 0; i < n; ++i) {
      nearest[i] = k == 0 ? squared_distance(i, q) : std::min(nearest[i], squared_distance(i, q));
      if (!taken[i] && (farthest < 0 || nearest[i] > nearest[farthest])) farthest = i;
    }
    next = farthest;
  }
  return chosen;
}

}  // namespace motionprior::geometry
