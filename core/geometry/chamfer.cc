#include "core/geometry/chamfer.h"

#include <ATen/ATen.h>
#include <ATen/Parallel.h>
#include <c10/util/Exception.h>
#include <torch/csrc/autograd/custom_function.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/geometry/nearest_neighbors.h"
#include "core/util/torch_boundary.h"

namespace motionprior::geometry {
namespace {

// |d| is smoothed to sqrt(|d|^2 + eps^2) - eps: exactly 0 at d = 0 like the
// norm, but with a finite gradient there (the plain norm's is 0/0 = NaN, and a
// vertex that lands exactly on an observed point is common: clouds sampled
// from the mesh itself). The bias is below eps = 1 micrometre everywhere.
constexpr double kSmoothingEps = 1e-6;

// The indexes store positions and cell ids (up to ~4 per point) as uint32.
constexpr int64_t kMaxSetSize = std::numeric_limits<uint32_t>::max() / 8;

at::Tensor SmoothNorm(const at::Tensor& diff) {
  return (diff.square().sum(-1) + kSmoothingEps * kSmoothingEps).sqrt() - kSmoothingEps;
}

bool AllFinite(const double* data, int64_t count) {
  for (int64_t i = 0; i < count; ++i) {
    if (!std::isfinite(data[i])) return false;
  }
  return true;
}

// The distance terms of all frames in one pass, with a hand-written backward:
// ATen ops would make ~10 passes over [F * V, 3] tensors and a graph of ~15
// nodes per call. Inputs: vertices [F, V, 3], points [N, 3] (every frame's
// cloud, concatenated), offsets [F + 1] into points, point_to_vertex [N] into
// the flattened vertices, vertex_to_point [F * V] into points. Outputs [F]:
// mean over each cloud of its points' distances to their nearest vertices, and
// mean over each mesh of its vertices' distances to their nearest points.
template <typename S>
std::vector<at::Tensor> MatchedDistances(const at::Tensor& vertices, const at::Tensor& points,
                                         const at::Tensor& offsets, const at::Tensor& point_to_vertex,
                                         const at::Tensor& vertex_to_point) {
  const int64_t num_frames = vertices.size(0), num_vertices = vertices.size(1);
  const S* v = vertices.data_ptr<S>();
  const S* p = points.data_ptr<S>();
  const int64_t* off = offsets.data_ptr<int64_t>();
  const int64_t* pv = point_to_vertex.data_ptr<int64_t>();
  const int64_t* vp = vertex_to_point.data_ptr<int64_t>();
  at::Tensor points_to_mesh = at::empty({num_frames}, vertices.options());
  at::Tensor mesh_to_points = at::empty({num_frames}, vertices.options());
  S* a = points_to_mesh.data_ptr<S>();
  S* b = mesh_to_points.data_ptr<S>();
  const S eps = static_cast<S>(kSmoothingEps);
  auto smooth = [eps](const S* x, const S* y) {
    const S dx = x[0] - y[0], dy = x[1] - y[1], dz = x[2] - y[2];
    return std::sqrt(dx * dx + dy * dy + dz * dz + eps * eps) - eps;
  };
  at::parallel_for(0, num_frames, 1, [&](int64_t first, int64_t last) {
    for (int64_t f = first; f < last; ++f) {
      double sum = 0.0;  // double accumulators: 10,000 float terms lose ~3 digits otherwise
      for (int64_t i = off[f]; i < off[f + 1]; ++i) sum += smooth(v + 3 * pv[i], p + 3 * i);
      a[f] = static_cast<S>(sum / static_cast<double>(off[f + 1] - off[f]));
      sum = 0.0;
      for (int64_t k = f * num_vertices; k < (f + 1) * num_vertices; ++k) sum += smooth(v + 3 * k, p + 3 * vp[k]);
      b[f] = static_cast<S>(sum / static_cast<double>(num_vertices));
    }
  });
  return {points_to_mesh, mesh_to_points};
}

// d/dv of the two terms: each matched pair contributes (v - p) / sqrt(|v - p|^2 + eps^2)
// times the frame's upstream gradient over the term's count.
template <typename S>
at::Tensor MatchedDistancesBackward(const at::Tensor& grad_points_to_mesh, const at::Tensor& grad_mesh_to_points,
                                    const at::Tensor& vertices, const at::Tensor& points, const at::Tensor& offsets,
                                    const at::Tensor& point_to_vertex, const at::Tensor& vertex_to_point) {
  const int64_t num_frames = vertices.size(0), num_vertices = vertices.size(1);
  at::Tensor grad = at::zeros_like(vertices);
  const S* v = vertices.data_ptr<S>();
  const S* p = points.data_ptr<S>();
  const int64_t* off = offsets.data_ptr<int64_t>();
  const int64_t* pv = point_to_vertex.data_ptr<int64_t>();
  const int64_t* vp = vertex_to_point.data_ptr<int64_t>();
  const S* ga = grad_points_to_mesh.defined() ? grad_points_to_mesh.data_ptr<S>() : nullptr;
  const S* gb = grad_mesh_to_points.defined() ? grad_mesh_to_points.data_ptr<S>() : nullptr;
  S* g = grad.data_ptr<S>();
  const S eps2 = static_cast<S>(kSmoothingEps * kSmoothingEps);
  // Adds scale * (x - y) / sqrt(|x - y|^2 + eps^2) to out.
  auto add_direction = [eps2](const S* x, const S* y, S scale, S* out) {
    const S d[3] = {x[0] - y[0], x[1] - y[1], x[2] - y[2]};
    const S w = scale / std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + eps2);
    for (int c = 0; c < 3; ++c) out[c] += w * d[c];
  };
  // A frame's points only match that frame's vertices, so frames write
  // disjoint rows and can run in parallel.
  at::parallel_for(0, num_frames, 1, [&](int64_t first, int64_t last) {
    for (int64_t f = first; f < last; ++f) {
      if (gb != nullptr) {
        const S scale = gb[f] / static_cast<S>(num_vertices);
        for (int64_t k = f * num_vertices; k < (f + 1) * num_vertices; ++k) {
          add_direction(v + 3 * k, p + 3 * vp[k], scale, g + 3 * k);
        }
      }
      if (ga != nullptr) {
        const S scale = ga[f] / static_cast<S>(off[f + 1] - off[f]);
        for (int64_t i = off[f]; i < off[f + 1]; ++i) add_direction(v + 3 * pv[i], p + 3 * i, scale, g + 3 * pv[i]);
      }
    }
  });
  return grad;
}

class MatchedDistancesFunction : public torch::autograd::Function<MatchedDistancesFunction> {
 public:
  static torch::autograd::variable_list forward(torch::autograd::AutogradContext* ctx, const at::Tensor& vertices,
                                                const at::Tensor& points, const at::Tensor& offsets,
                                                const at::Tensor& point_to_vertex,
                                                const at::Tensor& vertex_to_point) {
    ctx->save_for_backward({vertices, points, offsets, point_to_vertex, vertex_to_point});
    return vertices.scalar_type() == at::kDouble
               ? MatchedDistances<double>(vertices, points, offsets, point_to_vertex, vertex_to_point)
               : MatchedDistances<float>(vertices, points, offsets, point_to_vertex, vertex_to_point);
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    const at::ScalarType dtype = saved[0].scalar_type();
    auto prepare = [dtype](const at::Tensor& g) { return g.defined() ? g.to(dtype).contiguous() : g; };
    const at::Tensor ga = prepare(grad_outputs[0]), gb = prepare(grad_outputs[1]);
    at::Tensor grad;
    if (ga.defined() || gb.defined()) {
      grad = dtype == at::kDouble
                 ? MatchedDistancesBackward<double>(ga, gb, saved[0], saved[1], saved[2], saved[3], saved[4])
                 : MatchedDistancesBackward<float>(ga, gb, saved[0], saved[1], saved[2], saved[3], saved[4]);
    }
    return {grad, at::Tensor(), at::Tensor(), at::Tensor(), at::Tensor()};
  }
};

}  // namespace

struct PointCloudChamfer::Trees {
  int64_t num_points = 0;
  at::Tensor offsets;        // [F + 1] int64 row offsets into `points`
  at::Tensor points;         // [sum P_f, 3] float64, every frame's cloud in order
  at::Tensor points_float;   // the same in float32, for float vertices
  std::vector<std::unique_ptr<KdTreeIndex>> trees;  // one per frame, over its rows of `points`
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
    std::vector<int64_t> offsets = {0};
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
      if (cloud.size(0) > kMaxSetSize) {
        return absl::InvalidArgumentError(
            absl::StrCat("PointCloudChamfer: the cloud of frame ", f, " has too many points: ", cloud.size(0)));
      }
      at::Tensor d = cloud.detach().to(at::kDouble).contiguous();
      if (!AllFinite(d.data_ptr<double>(), d.numel())) {
        return absl::InvalidArgumentError(
            absl::StrCat("PointCloudChamfer: the cloud of frame ", f, " contains NaN or infinite coordinates"));
      }
      offsets.push_back(offsets.back() + d.size(0));
      doubles.push_back(std::move(d));
    }
    trees->num_points = offsets.back();
    trees->offsets = at::tensor(offsets, at::kLong);
    trees->points = at::cat(doubles, 0).contiguous();
    trees->points_float = trees->points.to(at::kFloat);

    const double* xyz = trees->points.data_ptr<double>();
    trees->trees.resize(num_frames);
    at::parallel_for(0, num_frames, 1, [&](int64_t first, int64_t last) {
      for (int64_t f = first; f < last; ++f) {
        trees->trees[f] = std::make_unique<KdTreeIndex>(xyz + 3 * offsets[f], offsets[f + 1] - offsets[f]);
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
  TORCH_CHECK_VALUE(num_vertices <= kMaxSetSize, "PointCloudChamfer: too many vertices per frame: ", num_vertices);
  const Trees& t = *trees_;

  // Nearest neighbours, without gradient, in float64 whatever the vertices'
  // dtype: the matches are then exact for double callers too.
  at::Tensor point_to_vertex = at::empty({t.num_points}, at::kLong);              // into vertices.view(F*V, 3)
  at::Tensor vertex_to_point = at::empty({num_frames * num_vertices}, at::kLong);  // into t.points
  {
    const at::Tensor v = vertices.detach().to(at::kDouble).contiguous();
    const double* v_data = v.data_ptr<double>();
    const double* p_data = t.points.data_ptr<double>();
    const int64_t* offsets = t.offsets.data_ptr<int64_t>();
    int64_t* pv = point_to_vertex.data_ptr<int64_t>();
    int64_t* vp = vertex_to_point.data_ptr<int64_t>();
    std::atomic<int64_t> non_finite_frame{-1};
    at::parallel_for(0, num_frames, 1, [&](int64_t first, int64_t last) {
      // One grid per worker thread, reused across frames and calls.
      thread_local GridIndex mesh_index;
      for (int64_t f = first; f < last; ++f) {
        const double* fv = v_data + f * num_vertices * 3;
        // The searches' comparisons are meaningless with NaN: reject the frame.
        if (!AllFinite(fv, num_vertices * 3)) {
          non_finite_frame = f;
          continue;
        }
        mesh_index.Rebuild(fv, num_vertices);
        const int64_t begin = offsets[f];
        mesh_index.FindNearest(p_data + 3 * begin, offsets[f + 1] - begin, f * num_vertices, pv + begin);
        t.trees[f]->FindNearest(fv, num_vertices, begin, vp + f * num_vertices);
      }
    });
    TORCH_CHECK_VALUE(non_finite_frame.load() < 0, "PointCloudChamfer: the vertices of frame ",
                      non_finite_frame.load(), " contain NaN or infinite coordinates");
  }

  const at::Tensor points = vertices.scalar_type() == at::kFloat ? t.points_float : t.points;
  const torch::autograd::variable_list terms = MatchedDistancesFunction::apply(
      vertices.contiguous(), points, t.offsets, point_to_vertex, vertex_to_point);
  return {terms[0], terms[1]};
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
