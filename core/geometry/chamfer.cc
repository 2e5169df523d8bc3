#include "core/geometry/chamfer.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <c10/util/Exception.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/util/torch_boundary.h"

namespace motionprior::geometry {
namespace {

// |d| is smoothed to sqrt(|d|^2 + eps^2) - eps: exactly 0 at d = 0 like the
// norm, but with a finite gradient there (the plain norm's is 0/0 = NaN, and a
// vertex that lands exactly on an observed point is common: clouds sampled
// from the mesh itself). The bias is below eps = 1 micrometre everywhere.
constexpr double kSmoothingEps = 1e-6;

at::Tensor SmoothNorm(const at::Tensor& diff) {
  return (diff.square().sum(-1) + kSmoothingEps * kSmoothingEps).sqrt() - kSmoothingEps;
}

// n points [n, 3] (row-major doubles) seen by nanoflann.
struct PointArray {
  const double* xyz = nullptr;
  size_t n = 0;
  size_t kdtree_get_point_count() const { return n; }
  double kdtree_get_pt(size_t i, size_t dim) const { return xyz[3 * i + dim]; }
  template <class BoundingBox>
  bool kdtree_get_bbox(BoundingBox&) const {
    return false;
  }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointArray>, PointArray,
                                                   3, uint32_t>;
// Small leaves: the trees are queried far more often than built.
constexpr size_t kLeafSize = 12;

// nanoflann result set for the single nearest neighbour, seeded with a
// candidate: the search then only visits cells closer than that candidate.
// Still exact (a closer point always replaces it), and much faster when the
// candidate is good, as it is for consecutive queries that lie near each other.
class NearestResult {
 public:
  NearestResult(uint32_t candidate, double candidate_d2) : index_(candidate), d2_(candidate_d2) {}
  bool addPoint(double d2, uint32_t index) {
    if (d2 < d2_) {
      d2_ = d2;
      index_ = index;
    }
    return true;
  }
  double worstDist() const { return d2_; }
  bool full() const { return true; }
  uint32_t index() const { return index_; }

 private:
  uint32_t index_;
  double d2_;
};

double SquaredDistance(const double* a, const double* b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

// For each of `num_queries` queries (row-major [n, 3]) the index of its nearest
// point in `tree` (over `targets`), plus `offset`, written to out[q].
void NearestIndices(const KdTree& tree, const double* targets, const double* queries, int64_t num_queries,
                    int64_t offset, int64_t* out) {
  const nanoflann::SearchParams params;
  uint32_t previous = 0;
  for (int64_t q = 0; q < num_queries; ++q) {
    const double* query = queries + 3 * q;
    NearestResult result(previous, SquaredDistance(query, targets + 3 * static_cast<int64_t>(previous)));
    tree.findNeighbors(result, query, params);
    previous = result.index();
    out[q] = offset + previous;
  }
}

bool AllFinite(const double* data, int64_t count) {
  for (int64_t i = 0; i < count; ++i) {
    if (!std::isfinite(data[i])) return false;
  }
  return true;
}

}  // namespace

struct PointCloudChamfer::Trees {
  int64_t num_points = 0;
  std::vector<int64_t> offsets;  // F + 1 row offsets into `points`
  at::Tensor points;             // [sum P_f, 3] float64, every frame's cloud in order
  at::Tensor points_float;       // the same in float32, for float vertices
  at::Tensor frame_of_point;     // [sum P_f] int64
  at::Tensor inverse_counts;     // [F] float64, 1 / P_f
  std::vector<PointArray> arrays;  // views into `points`; the trees keep references to them
  std::vector<std::unique_ptr<KdTree>> trees;
};

PointCloudChamfer::PointCloudChamfer(std::unique_ptr<Trees> trees) : trees_(std::move(trees)) {}
PointCloudChamfer::PointCloudChamfer(PointCloudChamfer&&) noexcept = default;
PointCloudChamfer& PointCloudChamfer::operator=(PointCloudChamfer&&) noexcept = default;
PointCloudChamfer::~PointCloudChamfer() = default;

int64_t PointCloudChamfer::num_frames() const { return static_cast<int64_t>(trees_->trees.size()); }

absl::StatusOr<PointCloudChamfer> PointCloudChamfer::Create(const std::vector<at::Tensor>& clouds) {
  return CatchTorchErrors("PointCloudChamfer::Create", [&]() -> absl::StatusOr<PointCloudChamfer> {
    if (clouds.empty()) return absl::InvalidArgumentError("PointCloudChamfer: no point clouds (0 frames)");
    auto trees = std::make_unique<Trees>();
    const int64_t num_frames = static_cast<int64_t>(clouds.size());
    std::vector<at::Tensor> doubles;
    doubles.reserve(clouds.size());
    trees->offsets.push_back(0);
    for (int64_t f = 0; f < num_frames; ++f) {
      const at::Tensor& cloud = clouds[f];
      if (!cloud.defined() || cloud.dim() != 2 || cloud.size(1) != 3) {
        return absl::InvalidArgumentError(
            absl::StrCat("PointCloudChamfer: the cloud of frame ", f, " must be [P, 3], got ",
                         cloud.defined() ? c10::str(cloud.sizes()) : std::string("an undefined tensor")));
      }
      if (cloud.scalar_type() != at::kFloat && cloud.scalar_type() != at::kDouble) {
        return absl::InvalidArgumentError(absl::StrCat("PointCloudChamfer: the cloud of frame ", f,
                                                       " must be float32 or float64, got ",
                                                       c10::toString(cloud.scalar_type())));
      }
      if (cloud.size(0) < 1) {
        return absl::InvalidArgumentError(absl::StrCat("PointCloudChamfer: the cloud of frame ", f, " is empty"));
      }
      if (cloud.size(0) > std::numeric_limits<uint32_t>::max()) {
        return absl::InvalidArgumentError(
            absl::StrCat("PointCloudChamfer: the cloud of frame ", f, " has too many points: ", cloud.size(0)));
      }
      at::Tensor d = cloud.detach().to(at::kDouble).contiguous();
      if (!AllFinite(d.data_ptr<double>(), d.numel())) {
        return absl::InvalidArgumentError(
            absl::StrCat("PointCloudChamfer: the cloud of frame ", f, " contains NaN or infinite coordinates"));
      }
      trees->offsets.push_back(trees->offsets.back() + d.size(0));
      doubles.push_back(std::move(d));
    }
    trees->num_points = trees->offsets.back();
    trees->points = at::cat(doubles, 0).contiguous();
    trees->points_float = trees->points.to(at::kFloat);
    std::vector<int64_t> point_counts(num_frames);
    for (int64_t f = 0; f < num_frames; ++f) point_counts[f] = trees->offsets[f + 1] - trees->offsets[f];
    const at::Tensor counts = at::tensor(point_counts, at::kLong);
    trees->frame_of_point = at::repeat_interleave(at::arange(num_frames, at::kLong), counts);
    trees->inverse_counts = counts.to(at::kDouble).reciprocal();

    const double* xyz = trees->points.data_ptr<double>();
    trees->arrays.resize(num_frames);
    for (int64_t f = 0; f < num_frames; ++f) {
      trees->arrays[f] = PointArray{xyz + 3 * trees->offsets[f],
                                    static_cast<size_t>(trees->offsets[f + 1] - trees->offsets[f])};
    }
    trees->trees.resize(num_frames);
    at::parallel_for(0, num_frames, 1, [&](int64_t first, int64_t last) {
      for (int64_t f = first; f < last; ++f) {
        trees->trees[f] =
            std::make_unique<KdTree>(3, trees->arrays[f], nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize));
      }
    });
    return PointCloudChamfer(std::move(trees));
  });
}

std::pair<at::Tensor, at::Tensor> PointCloudChamfer::OneSided(const at::Tensor& vertices) const {
  const int64_t num_frames = this->num_frames();
  TORCH_CHECK_VALUE(vertices.defined() && vertices.dim() == 3 && vertices.size(0) == num_frames &&
                        vertices.size(1) >= 1 && vertices.size(2) == 3,
                    "PointCloudChamfer: vertices must be [", num_frames, ", V >= 1, 3] (one mesh per cloud), got ",
                    vertices.defined() ? c10::str(vertices.sizes()) : std::string("an undefined tensor"));
  TORCH_CHECK_VALUE(vertices.scalar_type() == at::kFloat || vertices.scalar_type() == at::kDouble,
                    "PointCloudChamfer: vertices must be float32 or float64, got ", vertices.scalar_type());
  const int64_t num_vertices = vertices.size(1);
  TORCH_CHECK_VALUE(num_vertices <= std::numeric_limits<uint32_t>::max(), "PointCloudChamfer: too many vertices");
  const Trees& t = *trees_;

  // Nearest neighbours, without gradient, in float64 whatever the vertices'
  // dtype: the matches are then exact for double callers too.
  at::Tensor point_to_vertex = at::empty({t.num_points}, at::kLong);              // into vertices.view(F*V, 3)
  at::Tensor vertex_to_point = at::empty({num_frames * num_vertices}, at::kLong);  // into t.points
  {
    const at::Tensor v = vertices.detach().to(at::kDouble).contiguous();
    const double* v_data = v.data_ptr<double>();
    const double* p_data = t.points.data_ptr<double>();
    int64_t* pv = point_to_vertex.data_ptr<int64_t>();
    int64_t* vp = vertex_to_point.data_ptr<int64_t>();
    std::atomic<int64_t> non_finite_frame{-1};
    at::parallel_for(0, num_frames, 1, [&](int64_t first, int64_t last) {
      for (int64_t f = first; f < last; ++f) {
        const double* fv = v_data + f * num_vertices * 3;
        // nanoflann's comparisons are meaningless with NaN: reject the frame.
        if (!AllFinite(fv, num_vertices * 3)) {
          non_finite_frame = f;
          continue;
        }
        const PointArray mesh{fv, static_cast<size_t>(num_vertices)};
        const KdTree mesh_tree(3, mesh, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize));
        const int64_t begin = t.offsets[f];
        NearestIndices(mesh_tree, fv, p_data + 3 * begin, t.offsets[f + 1] - begin, f * num_vertices, pv + begin);
        NearestIndices(*t.trees[f], p_data + 3 * begin, fv, num_vertices, begin, vp + f * num_vertices);
      }
    });
    TORCH_CHECK_VALUE(non_finite_frame.load() < 0, "PointCloudChamfer: the vertices of frame ",
                      non_finite_frame.load(), " contain NaN or infinite coordinates");
  }

  // Distances with autograd: a few ops over all frames at once.
  const at::Tensor flat = vertices.reshape({num_frames * num_vertices, 3});
  const at::Tensor points = vertices.scalar_type() == at::kFloat ? t.points_float : t.points;
  const at::Tensor point_distance = SmoothNorm(flat.index_select(0, point_to_vertex) - points);
  const at::Tensor mesh_distance = SmoothNorm(flat - points.index_select(0, vertex_to_point));
  const at::Tensor points_to_mesh = at::zeros({num_frames}, vertices.options())
                                        .index_add(0, t.frame_of_point, point_distance) *
                                    t.inverse_counts.to(vertices.scalar_type());
  const at::Tensor mesh_to_points = mesh_distance.view({num_frames, num_vertices}).mean(1);
  return {points_to_mesh, mesh_to_points};
}

at::Tensor PointCloudChamfer::Distance(const at::Tensor& vertices) const {
  auto [points_to_mesh, mesh_to_points] = OneSided(vertices);
  return 0.5 * (points_to_mesh + mesh_to_points);
}

namespace {

// Index of each query's nearest target, by blocks of queries against all
// targets (exact in the inputs' dtype; memory bounded by the block).
at::Tensor NearestBruteForce(const at::Tensor& queries, const at::Tensor& targets) {
  const int64_t block = std::max<int64_t>(1, (int64_t{1} << 22) / (3 * targets.size(0)));
  std::vector<at::Tensor> indices;
  for (int64_t start = 0; start < queries.size(0); start += block) {
    const at::Tensor q = queries.slice(0, start, std::min(start + block, queries.size(0)));
    indices.push_back((q.unsqueeze(1) - targets.unsqueeze(0)).square().sum(-1).argmin(1));
  }
  return at::cat(indices);
}

}  // namespace

at::Tensor ChamferBruteForce(const at::Tensor& points, const at::Tensor& vertices) {
  TORCH_CHECK_VALUE(points.dim() == 2 && points.size(1) == 3 && points.size(0) >= 1,
                    "ChamferBruteForce: points must be [P >= 1, 3], got ", points.sizes());
  TORCH_CHECK_VALUE(vertices.dim() == 2 && vertices.size(1) == 3 && vertices.size(0) >= 1,
                    "ChamferBruteForce: vertices must be [V >= 1, 3], got ", vertices.sizes());
  TORCH_CHECK_VALUE(vertices.scalar_type() == at::kFloat || vertices.scalar_type() == at::kDouble,
                    "ChamferBruteForce: vertices must be float32 or float64, got ", vertices.scalar_type());
  const at::Tensor p = points.detach().to(vertices.scalar_type());
  at::Tensor point_to_vertex, vertex_to_point;
  {
    at::NoGradGuard no_grad;
    const at::Tensor v = vertices.detach();
    point_to_vertex = NearestBruteForce(p, v);
    vertex_to_point = NearestBruteForce(v, p);
  }
  const at::Tensor points_to_mesh = SmoothNorm(vertices.index_select(0, point_to_vertex) - p).mean();
  const at::Tensor mesh_to_points = SmoothNorm(vertices - p.index_select(0, vertex_to_point)).mean();
  return 0.5 * (points_to_mesh + mesh_to_points);
}

}  // namespace motionprior::geometry
