// File: mesh_reduction.h
//
// Mirror-symmetric quadric edge-collapse decimation of a closed triangle
// mesh (Garland & Heckbert 1997, half-edge collapses so every kept vertex is
// an original vertex: the reduced model's arrays are row selections of the
// full ones, for every shape). Each collapse u -> v runs together with its
// mirror image (mirror u -> mirror v), so the reduced mesh keeps the
// left/right vertex map. A collapse is refused when it would break the link
// condition (non-manifold result), flip or degenerate a triangle, or move a
// midline vertex off the midline.
//
// Also: boundary-edge counting and a surface Chamfer distance for checking a
// reduction.
#ifndef MOTIONPRIOR_CORE_BODY_MAKEHUMAN_MESH_REDUCTION_H_
#define MOTIONPRIOR_CORE_BODY_MAKEHUMAN_MESH_REDUCTION_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/makehuman/source_data.h"

namespace motionprior::body::makehuman {

struct ReducedMesh {
  std::vector<int32_t> kept;    // original ids of the kept vertices, ascending.
  Triangles faces;              // over reduced ids (positions in `kept`).
  std::vector<int32_t> mirror;  // reduced mirror map.
};

// Collapses until at most `target_vertices` remain (or no valid collapse is
// left). `mirror` must be an involution over the vertices.
absl::StatusOr<ReducedMesh> ReduceMesh(const Positions& vertices, const Triangles& faces,
                                       const std::vector<int32_t>& mirror, int64_t target_vertices);

// Edges used by exactly one triangle (0 for a closed mesh), and edges used by
// more than two (0 for a manifold one).
int64_t CountBoundaryEdges(const Triangles& faces);
int64_t CountNonManifoldEdges(const Triangles& faces);

struct SurfaceDistance {
  double chamfer = 0.0;  // 0.5 * (mean a->b + mean b->a), point-to-surface-sample.
  double max = 0.0;      // largest distance either way.
};
// Area-uniform samples on each surface (seeded), nearest samples on the other.
SurfaceDistance MeshSurfaceDistance(const Positions& va, const Triangles& fa, const Positions& vb,
                                    const Triangles& fb, int64_t samples_per_mesh, uint64_t seed);

}  // namespace motionprior::body::makehuman

#endif  // MOTIONPRIOR_CORE_BODY_MAKEHUMAN_MESH_REDUCTION_H_
