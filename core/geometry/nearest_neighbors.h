// File: nearest_neighbors.h
//
// Exact nearest neighbours between 3D point sets, the search behind the
// Chamfer distance (chamfer.h). Plain C++ over row-major [n, 3] doubles; no
// tensors. Two indexes, for the two kinds of sets Chamfer sees:
//
// - KdTreeIndex: a nanoflann KD-tree. Building it costs ~70 ns per point, so
//   it suits a set that stays fixed across many calls (an observed cloud).
// - GridIndex: a uniform grid filled by counting sort, ~5 ns per point to
//   build, for a set that changes every call (the mesh vertices, which move
//   every optimizer iteration). A query looks at the cells within two rings of
//   its own; a query farther from the set than that falls back to a KD-tree,
//   built on first need, so far-off queries (a poor initial guess) stay fast.
//
// Both write, for every query, offset + the index of its nearest point. Ties
// (equal distances) may resolve to either point.
#ifndef MOTIONPRIOR_CORE_GEOMETRY_NEAREST_NEIGHBORS_H_
#define MOTIONPRIOR_CORE_GEOMETRY_NEAREST_NEIGHBORS_H_

#include <cstdint>
#include <memory>
#include <vector>

namespace motionprior::geometry {

class KdTreeIndex {
 public:
  // `xyz` [count, 3], count >= 1, finite; it must outlive the index.
  KdTreeIndex(const double* xyz, int64_t count);
  ~KdTreeIndex();
  KdTreeIndex(const KdTreeIndex&) = delete;
  KdTreeIndex& operator=(const KdTreeIndex&) = delete;

  void FindNearest(const double* queries, int64_t num_queries, int64_t offset, int64_t* out) const;

 private:
  struct Tree;
  std::unique_ptr<Tree> tree_;
};

class GridIndex {
 public:
  GridIndex();
  ~GridIndex();

  // Indexes `xyz` [count, 3] (count >= 1, finite; kept by pointer until the
  // next Rebuild). Reuses the previous buffers, so one GridIndex per thread
  // serves many sets without reallocating.
  void Rebuild(const double* xyz, int64_t count);

  // Not const: may build the fallback KD-tree.
  void FindNearest(const double* queries, int64_t num_queries, int64_t offset, int64_t* out);

 private:
  // Nearest point (position in sorted_) if it is settled within kMaxRing rings.
  bool NearestInRings(const double* query, uint32_t& sorted_index) const;

  const double* xyz_ = nullptr;
  int64_t count_ = 0;
  double origin_[3] = {0, 0, 0};
  double cell_ = 1.0;
  int64_t dims_[3] = {1, 1, 1};
  std::vector<uint32_t> cell_start_;  // [cells + 1] into sorted_
  std::vector<uint32_t> cell_of_;     // [count] cell of each input point
  std::vector<uint32_t> original_;    // [count] input index of each sorted point
  std::vector<double> sorted_;        // [count, 3] points ordered by cell
  std::unique_ptr<KdTreeIndex> fallback_;
};

}  // namespace motionprior::geometry

#endif  // MOTIONPRIOR_CORE_GEOMETRY_NEAREST_NEIGHBORS_H_
