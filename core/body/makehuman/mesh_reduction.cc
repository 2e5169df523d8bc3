#include "core/body/makehuman/mesh_reduction.h"

#include <Eigen/Dense>
#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <random>
#include <set>

#include "absl/strings/str_cat.h"

namespace motionprior::body::makehuman {
namespace {

// Refuse collapses that turn a triangle's normal by more than ~70 degrees.
constexpr double kMinNormalCosine = 0.35;

class Decimator {
 public:
  Decimator(const Positions& p, const Triangles& f, const std::vector<int32_t>& mirror)
      : p_(p), faces_(static_cast<size_t>(f.rows())), mirror_(mirror) {
    const int64_t n = p.rows();
    inc_.resize(n);
    alive_v_.assign(n, 1);
    ver_.assign(n, 0);
    q_.assign(n, Eigen::Matrix4d::Zero());
    alive_f_.assign(faces_.size(), 1);
    for (int64_t i = 0; i < f.rows(); ++i) {
      faces_[i] = {f(i, 0), f(i, 1), f(i, 2)};
      for (int k = 0; k < 3; ++k) inc_[f(i, k)].push_back(static_cast<int32_t>(i));
      const Eigen::Vector3d a = p.row(f(i, 0)), b = p.row(f(i, 1)), c = p.row(f(i, 2));
      Eigen::Vector3d n3 = (b - a).cross(c - a);
      const double area2 = n3.norm();
      if (area2 <= 0) continue;
      n3 /= area2;
      Eigen::Vector4d plane(n3.x(), n3.y(), n3.z(), -n3.dot(a));
      const Eigen::Matrix4d k = 0.5 * area2 * plane * plane.transpose();
      for (int c3 = 0; c3 < 3; ++c3) q_[f(i, c3)] += k;
    }
    alive_count_ = n;
  }

  void Run(int64_t target) {
    for (int64_t u = 0; u < static_cast<int64_t>(inc_.size()); ++u) PushEdgesOf(static_cast<int32_t>(u));
    while (alive_count_ > target && !heap_.empty()) {
      const Entry e = heap_.top();
      heap_.pop();
      if (!alive_v_[e.u] || !alive_v_[e.v] || ver_[e.u] != e.ver_u || ver_[e.v] != e.ver_v) continue;
      TryPair(e.u, e.v);
    }
  }

  ReducedMesh Result() const {
    ReducedMesh out;
    std::vector<int32_t> remap(alive_v_.size(), -1);
    for (size_t v = 0; v < alive_v_.size(); ++v) {
      if (alive_v_[v]) {
        remap[v] = static_cast<int32_t>(out.kept.size());
        out.kept.push_back(static_cast<int32_t>(v));
      }
    }
    std::vector<std::array<int32_t, 3>> tris;
    for (size_t f = 0; f < faces_.size(); ++f) {
      if (alive_f_[f]) tris.push_back({remap[faces_[f][0]], remap[faces_[f][1]], remap[faces_[f][2]]});
    }
    out.faces.resize(static_cast<int64_t>(tris.size()), 3);
    for (size_t i = 0; i < tris.size(); ++i) {
      for (int k = 0; k < 3; ++k) out.faces(static_cast<int64_t>(i), k) = tris[i][k];
    }
    for (int32_t v : out.kept) out.mirror.push_back(remap[mirror_[v]]);
    return out;
  }

 private:
  struct Entry {
    double cost;
    int32_t u, v;
    int64_t ver_u, ver_v;
    bool operator<(const Entry& o) const {  // min-heap on cost, ties by ids (deterministic)
      if (cost != o.cost) return cost > o.cost;
      if (u != o.u) return u > o.u;
      return v > o.v;
    }
  };
  struct Journal {
    int32_t u = -1, v = -1;
    std::vector<std::pair<int32_t, std::array<int32_t, 3>>> faces;
    std::vector<int32_t> killed;
    size_t inc_v_size = 0;
    Eigen::Matrix4d q_v;
  };

  std::set<int32_t> Neighbours(int32_t u) const {
    std::set<int32_t> out;
    for (int32_t f : inc_[u]) {
      if (!alive_f_[f]) continue;
      for (int32_t w : faces_[f]) {
        if (w != u) out.insert(w);
      }
    }
    return out;
  }

  double Cost(int32_t u, int32_t v) const {
    Eigen::Vector4d x(p_(v, 0), p_(v, 1), p_(v, 2), 1.0);
    return x.dot((q_[u] + q_[v]) * x);
  }

  void PushEdgesOf(int32_t u) {
    for (int32_t w : Neighbours(u)) {
      heap_.push({Cost(u, w), u, w, ver_[u], ver_[w]});
      heap_.push({Cost(w, u), w, u, ver_[w], ver_[u]});
    }
  }

  bool Valid(int32_t u, int32_t v) const {
    const std::set<int32_t> nu = Neighbours(u), nv = Neighbours(v);
    if (!nu.count(v)) return false;
    int shared_faces = 0;
    std::set<int32_t> opposite;
    for (int32_t f : inc_[u]) {
      if (!alive_f_[f]) continue;
      const auto& t = faces_[f];
      if (t[0] == v || t[1] == v || t[2] == v) {
        ++shared_faces;
        for (int32_t w : t) {
          if (w != u && w != v) opposite.insert(w);
        }
      }
    }
    if (shared_faces != 2 || opposite.size() != 2) return false;
    // Link condition: the common neighbours are exactly the two opposite vertices.
    int common = 0;
    for (int32_t w : nu) common += nv.count(w);
    if (common != 2 || nu.size() + nv.size() <= 6) return false;
    // No flipped or degenerate triangle.
    for (int32_t f : inc_[u]) {
      if (!alive_f_[f]) continue;
      const auto& t = faces_[f];
      if (t[0] == v || t[1] == v || t[2] == v) continue;
      Eigen::Vector3d before[3], after[3];
      for (int k = 0; k < 3; ++k) {
        before[k] = p_.row(t[k]).transpose();
        after[k] = p_.row(t[k] == u ? v : t[k]).transpose();
      }
      const Eigen::Vector3d n0 = (before[1] - before[0]).cross(before[2] - before[0]);
      const Eigen::Vector3d n1 = (after[1] - after[0]).cross(after[2] - after[0]);
      if (n1.norm() < 1e-14 || n0.dot(n1) < kMinNormalCosine * n0.norm() * n1.norm()) return false;
    }
    return true;
  }

  Journal Collapse(int32_t u, int32_t v) {
    Journal j;
    j.u = u, j.v = v, j.inc_v_size = inc_[v].size(), j.q_v = q_[v];
    for (int32_t f : inc_[u]) {
      if (!alive_f_[f]) continue;
      auto& t = faces_[f];
      j.faces.push_back({f, t});
      if (t[0] == v || t[1] == v || t[2] == v) {
        alive_f_[f] = 0;
        j.killed.push_back(f);
      } else {
        for (auto& w : t) {
          if (w == u) w = v;
        }
        inc_[v].push_back(f);
      }
    }
    q_[v] += q_[u];
    alive_v_[u] = 0;
    --alive_count_;
    return j;
  }

  void Undo(const Journal& j) {
    for (const auto& [f, t] : j.faces) faces_[f] = t;
    for (int32_t f : j.killed) alive_f_[f] = 1;
    inc_[j.v].resize(j.inc_v_size);
    q_[j.v] = j.q_v;
    alive_v_[j.u] = 1;
    ++alive_count_;
  }

  void TryPair(int32_t u, int32_t v) {
    const int32_t mu = mirror_[u], mv = mirror_[v];
    if (mu == u && mv != v) return;  // a midline vertex must stay on the midline
    if (mu == v) return;             // an edge across the midline
    if (!Valid(u, v)) return;
    const Journal first = Collapse(u, v);
    if (mu != u) {
      if (!alive_v_[mu] || !alive_v_[mv] || !Valid(mu, mv)) {
        Undo(first);
        return;
      }
      Collapse(mu, mv);
    }
    for (int32_t w : {v, mv}) {
      ++ver_[w];
    }
    PushEdgesOf(v);
    if (mv != v) PushEdgesOf(mv);
  }

  const Positions& p_;
  std::vector<std::array<int32_t, 3>> faces_;
  const std::vector<int32_t>& mirror_;
  std::vector<std::vector<int32_t>> inc_;
  std::vector<char> alive_v_, alive_f_;
  std::vector<int64_t> ver_;
  std::vector<Eigen::Matrix4d> q_;
  std::priority_queue<Entry> heap_;
  int64_t alive_count_ = 0;
};

std::map<std::pair<int32_t, int32_t>, int> EdgeUse(const Triangles& faces) {
  std::map<std::pair<int32_t, int32_t>, int> use;
  for (int64_t f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int32_t a = faces(f, k), b = faces(f, (k + 1) % 3);
      ++use[{std::min(a, b), std::max(a, b)}];
    }
  }
  return use;
}

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5).
Eigen::Vector3d ClosestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

struct CentroidCloud {
  std::vector<Eigen::Vector3d> points;
  size_t kdtree_get_point_count() const { return points.size(); }
  double kdtree_get_pt(size_t i, size_t d) const { return points[i][static_cast<int>(d)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};
using CentroidTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CentroidCloud>, CentroidCloud, 3>;

std::vector<Eigen::Vector3d> SampleSurface(const Positions& v, const Triangles& f, int64_t count, uint64_t seed) {
  std::vector<double> cumulative(f.rows());
  double total = 0;
  for (int64_t i = 0; i < f.rows(); ++i) {
    total += 0.5 * (v.row(f(i, 1)) - v.row(f(i, 0))).cross(v.row(f(i, 2)) - v.row(f(i, 0))).norm();
    cumulative[i] = total;
  }
  std::mt19937_64 rng(seed);
  auto unit = [&rng] { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  std::vector<Eigen::Vector3d> out;
  for (int64_t s = 0; s < count; ++s) {
    const int64_t i = std::min<int64_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), unit() * total) - cumulative.begin(), f.rows() - 1);
    const double r1 = std::sqrt(unit()), r2 = unit();
    out.push_back((1 - r1) * v.row(f(i, 0)).transpose() + r1 * (1 - r2) * v.row(f(i, 1)).transpose() +
                  r1 * r2 * v.row(f(i, 2)).transpose());
  }
  return out;
}

// Distance of each point to the surface (v, f): exact point-triangle distance
// over the triangles with the nearest centroids.
std::vector<double> DistancesToSurface(const std::vector<Eigen::Vector3d>& points, const Positions& v,
                                       const Triangles& f) {
  CentroidCloud cloud;
  for (int64_t i = 0; i < f.rows(); ++i) {
    cloud.points.push_back((v.row(f(i, 0)) + v.row(f(i, 1)) + v.row(f(i, 2))).transpose() / 3.0);
  }
  CentroidTree tree(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  tree.buildIndex();
  constexpr size_t kCandidates = 16;
  std::vector<double> out;
  out.reserve(points.size());
  for (const Eigen::Vector3d& p : points) {
    uint32_t idx[kCandidates];
    double d2[kCandidates];
    const size_t found = tree.knnSearch(p.data(), kCandidates, idx, d2);
    double best = INFINITY;
    for (size_t k = 0; k < found; ++k) {
      const int64_t t = static_cast<int64_t>(idx[k]);
      const Eigen::Vector3d q = ClosestOnTriangle(p, v.row(f(t, 0)), v.row(f(t, 1)), v.row(f(t, 2)));
      best = std::min(best, (q - p).norm());
    }
    out.push_back(best);
  }
  return out;
}

}  // namespace

absl::StatusOr<ReducedMesh> ReduceMesh(const Positions& vertices, const Triangles& faces,
                                       const std::vector<int32_t>& mirror, int64_t target_vertices) {
  const int64_t n = vertices.rows();
  if (static_cast<int64_t>(mirror.size()) != n) {
    return absl::InvalidArgumentError(absl::StrCat("ReduceMesh: mirror map has ", mirror.size(), " entries for ", n,
                                                   " vertices"));
  }
  for (int64_t v = 0; v < n; ++v) {
    if (mirror[v] < 0 || mirror[v] >= n || mirror[mirror[v]] != v) {
      return absl::InvalidArgumentError(absl::StrCat("ReduceMesh: mirror map is not an involution at vertex ", v));
    }
  }
  if (faces.size() == 0 || faces.minCoeff() < 0 || faces.maxCoeff() >= n) {
    return absl::InvalidArgumentError("ReduceMesh: face indices outside the vertex range");
  }
  if (CountBoundaryEdges(faces) != 0 || CountNonManifoldEdges(faces) != 0) {
    return absl::InvalidArgumentError("ReduceMesh: the mesh must be closed and manifold");
  }
  Decimator decimator(vertices, faces, mirror);
  decimator.Run(target_vertices);
  ReducedMesh out = decimator.Result();
  for (size_t i = 0; i < out.mirror.size(); ++i) {
    if (out.mirror[i] < 0) return absl::InternalError("ReduceMesh: a kept vertex lost its mirror vertex");
  }
  if (CountBoundaryEdges(out.faces) != 0 || CountNonManifoldEdges(out.faces) != 0) {
    return absl::InternalError("ReduceMesh: the reduced mesh is not closed and manifold");
  }
  return out;
}

int64_t CountBoundaryEdges(const Triangles& faces) {
  int64_t count = 0;
  for (const auto& [edge, use] : EdgeUse(faces)) count += use == 1;
  return count;
}

int64_t CountNonManifoldEdges(const Triangles& faces) {
  int64_t count = 0;
  for (const auto& [edge, use] : EdgeUse(faces)) count += use > 2;
  return count;
}

SurfaceDistance MeshSurfaceDistance(const Positions& va, const Triangles& fa, const Positions& vb,
                                    const Triangles& fb, int64_t samples_per_mesh, uint64_t seed) {
  const std::vector<double> ab = DistancesToSurface(SampleSurface(va, fa, samples_per_mesh, seed), vb, fb);
  const std::vector<double> ba = DistancesToSurface(SampleSurface(vb, fb, samples_per_mesh, seed + 1), va, fa);
  SurfaceDistance d;
  double sa = 0, sb = 0;
  for (double x : ab) sa += x, d.max = std::max(d.max, x);
  for (double x : ba) sb += x, d.max = std::max(d.max, x);
  d.chamfer = 0.5 * (sa / static_cast<double>(ab.size()) + sb / static_cast<double>(ba.size()));
  return d;
}

}  // namespace motionprior::body::makehuman
