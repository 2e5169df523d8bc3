#include "core/geometry/nearest_neighbors.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>

namespace motionprior::geometry {
namespace {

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

// Small leaves: the trees are queried far more often than built.
constexpr size_t kLeafSize = 12;

double SquaredDistance(const double* a, const double* b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

// Rings of cells searched around a query's cell before falling back to the
// KD-tree: 5 x 5 x 5 cells at most.
constexpr int64_t kMaxRing = 2;
// Cell size target: about this many points per non-empty cell. Smaller cells
// mean more empty cells to step over, larger ones more points to scan.
constexpr double kPointsPerCell = 8.0;

}  // namespace

struct KdTreeIndex::Tree {
  using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointArray>, PointArray,
                                                    3, uint32_t>;
  Tree(const double* xyz, int64_t count)
      : points{xyz, static_cast<size_t>(count)},
        index(3, points, nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize)) {}
  PointArray points;  // declared before `index`, which keeps a reference to it
  Index index;
};

KdTreeIndex::KdTreeIndex(const double* xyz, int64_t count) : tree_(std::make_unique<Tree>(xyz, count)) {}
KdTreeIndex::~KdTreeIndex() = default;

void KdTreeIndex::FindNearest(const double* queries, int64_t num_queries, int64_t offset, int64_t* out) const {
  for (int64_t q = 0; q < num_queries; ++q) {
    uint32_t index = 0;
    double squared_distance = 0.0;
    tree_->index.knnSearch(queries + 3 * q, 1, &index, &squared_distance);
    out[q] = offset + index;
  }
}

GridIndex::GridIndex() = default;
GridIndex::~GridIndex() = default;

void GridIndex::Rebuild(const double* xyz, int64_t count) {
  xyz_ = xyz;
  count_ = count;
  fallback_.reset();
  double lo[3] = {xyz[0], xyz[1], xyz[2]}, hi[3] = {xyz[0], xyz[1], xyz[2]};
  for (int64_t i = 1; i < count; ++i) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], xyz[3 * i + a]);
      hi[a] = std::max(hi[a], xyz[3 * i + a]);
    }
  }
  const double extent[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  std::copy(lo, lo + 3, origin_);
  // Meshes and clouds are surfaces: a surface of area A in cells of size h
  // fills ~A / h^2 of them. Start from the bounding box's area, then correct
  // once from the measured occupancy.
  const double box_area = 2.0 * (extent[0] * extent[1] + extent[1] * extent[2] + extent[0] * extent[2]);
  const double max_extent = std::max({extent[0], extent[1], extent[2]});
  cell_ = std::sqrt(box_area * kPointsPerCell / static_cast<double>(count));
  if (!(cell_ > 0.0) || !std::isfinite(cell_)) cell_ = max_extent > 0.0 ? max_extent : 1.0;
  const double max_cells = 4.0 * static_cast<double>(count) + 64.0;
  cell_of_.resize(count);
  for (int pass = 0; pass < 2; ++pass) {
    // Keep the cell count within a few per point (and the cell ids in uint32).
    for (;;) {
      double cells = 1.0;
      for (int a = 0; a < 3; ++a) cells *= std::floor(extent[a] / cell_) + 1.0;
      if (cells <= max_cells) break;
      cell_ *= 1.01 * std::cbrt(cells / max_cells);
    }
    for (int a = 0; a < 3; ++a) dims_[a] = static_cast<int64_t>(extent[a] / cell_) + 1;
    const int64_t num_cells = dims_[0] * dims_[1] * dims_[2];
    cell_start_.assign(num_cells + 1, 0);
    for (int64_t i = 0; i < count; ++i) {
      int64_t c[3];
      for (int a = 0; a < 3; ++a) {
        c[a] = std::min<int64_t>(dims_[a] - 1, static_cast<int64_t>((xyz[3 * i + a] - origin_[a]) / cell_));
      }
      cell_of_[i] = static_cast<uint32_t>((c[2] * dims_[1] + c[1]) * dims_[0] + c[0]);
      ++cell_start_[cell_of_[i] + 1];
    }
    if (pass == 1) break;
    int64_t occupied = 0;
    for (int64_t c = 1; c <= num_cells; ++c) occupied += cell_start_[c] > 0;
    const double per_cell = static_cast<double>(count) / static_cast<double>(occupied);
    if (std::abs(per_cell / kPointsPerCell - 1.0) < 0.35) break;
    cell_ *= std::sqrt(kPointsPerCell / per_cell);
  }
  const int64_t num_cells = dims_[0] * dims_[1] * dims_[2];
  for (int64_t c = 0; c < num_cells; ++c) cell_start_[c + 1] += cell_start_[c];
  // Counting sort: cell_start_ doubles as the fill cursor, then is restored.
  sorted_.resize(3 * count);
  original_.resize(count);
  for (int64_t i = 0; i < count; ++i) {
    const uint32_t slot = cell_start_[cell_of_[i]]++;
    original_[slot] = static_cast<uint32_t>(i);
    std::copy(xyz + 3 * i, xyz + 3 * i + 3, sorted_.begin() + 3 * slot);
  }
  for (int64_t c = num_cells; c > 0; --c) cell_start_[c] = cell_start_[c - 1];
  cell_start_[0] = 0;
}

bool GridIndex::NearestInRings(const double* query, uint32_t& sorted_index) const {
  // The query's cell, clamped into the grid (queries outside still start at
  // the nearest boundary cell).
  int64_t c[3];
  for (int a = 0; a < 3; ++a) {
    const double f = std::floor((query[a] - origin_[a]) / cell_);
    c[a] = f < 0.0 ? 0 : (f >= static_cast<double>(dims_[a]) ? dims_[a] - 1 : static_cast<int64_t>(f));
  }
  double best = std::numeric_limits<double>::infinity();
  uint32_t best_index = 0;
  auto scan_row = [&](int64_t row_base, int64_t x0, int64_t x1) {
    // Cells x0..x1 of one row are one contiguous run of sorted points.
    for (uint32_t k = cell_start_[row_base + x0]; k < cell_start_[row_base + x1 + 1]; ++k) {
      const double d = SquaredDistance(&sorted_[3 * k], query);
      if (d < best) {
        best = d;
        best_index = k;
      }
    }
  };
  for (int64_t ring = 0; ring <= kMaxRing; ++ring) {
    const int64_t z0 = std::max<int64_t>(0, c[2] - ring), z1 = std::min(dims_[2] - 1, c[2] + ring);
    const int64_t y0 = std::max<int64_t>(0, c[1] - ring), y1 = std::min(dims_[1] - 1, c[1] + ring);
    const int64_t x0 = std::max<int64_t>(0, c[0] - ring), x1 = std::min(dims_[0] - 1, c[0] + ring);
    for (int64_t z = z0; z <= z1; ++z) {
      for (int64_t y = y0; y <= y1; ++y) {
        const int64_t row_base = (z * dims_[1] + y) * dims_[0];
        if (std::abs(z - c[2]) == ring || std::abs(y - c[1]) == ring) {
          scan_row(row_base, x0, x1);  // a face of the ring: the whole row
        } else {                       // inside: only the row's two end cells
          if (c[0] - ring >= 0) scan_row(row_base, c[0] - ring, c[0] - ring);
          if (ring > 0 && c[0] + ring < dims_[0]) scan_row(row_base, c[0] + ring, c[0] + ring);
        }
      }
    }
    // Every cell not yet visited lies beyond one of the visited box's faces
    // that still has cells behind it; the nearest such face bounds their distance.
    double bound = std::numeric_limits<double>::infinity();
    bool cells_left = false;
    for (int a = 0; a < 3; ++a) {
      if (c[a] - ring > 0) {
        cells_left = true;
        bound = std::min(bound, query[a] - (origin_[a] + static_cast<double>(c[a] - ring) * cell_));
      }
      if (c[a] + ring < dims_[a] - 1) {
        cells_left = true;
        bound = std::min(bound, origin_[a] + static_cast<double>(c[a] + ring + 1) * cell_ - query[a]);
      }
    }
    bound -= 1e-9 * cell_;  // rounding in the cell assignment
    if (!cells_left || (bound > 0.0 && best <= bound * bound)) {
      sorted_index = best_index;
      return true;
    }
  }
  return false;
}

void GridIndex::FindNearest(const double* queries, int64_t num_queries, int64_t offset, int64_t* out) {
  for (int64_t q = 0; q < num_queries; ++q) {
    uint32_t k = 0;
    if (NearestInRings(queries + 3 * q, k)) {
      out[q] = offset + original_[k];
      continue;
    }
    if (!fallback_) fallback_ = std::make_unique<KdTreeIndex>(xyz_, count_);
    fallback_->FindNearest(queries + 3 * q, 1, offset, out + q);
  }
}

}  // namespace motionprior::geometry
