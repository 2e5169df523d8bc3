// File: source_data.h
//
// The MakeHuman inputs of the open body model, loaded once from
// ../shared/data/body and brought onto the SMPL 24-joint tree:
// - the hm08 base mesh (all vertices, decimetres as in the file) and its
//   `body` group triangulated (vertices 0..13379, each quad split along its
//   shorter diagonal);
// - the SMPL-24 mapping (derived/smpl24_from_mh_game_engine.json): for each
//   joint, the joint-helper cube whose vertex mean is the joint, and the
//   game_engine bones whose weights merge into it;
// - skinning weights over the body vertices: merged by the mapping, made
//   left/right symmetric with hm08.mirror (w(v, j) and w(mirror v, mirror j)
//   averaged), rows normalized to 1.
#ifndef MOTIONPRIOR_CORE_BODY_MAKEHUMAN_SOURCE_DATA_H_
#define MOTIONPRIOR_CORE_BODY_MAKEHUMAN_SOURCE_DATA_H_

#include <Eigen/Core>

#include <array>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/makehuman/formats.h"
#include "core/body/smpl_skeleton.h"

namespace motionprior::body::makehuman {

using Weights = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Triangles = Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct SourceData {
  Positions base_vertices;          // [19158, 3] decimetres, every vertex of base.obj.
  int64_t num_body_vertices = 0;    // 13380: the body group is the vertex prefix.
  Triangles body_faces;             // [F, 3], outward (counter-clockwise seen from outside).
  std::vector<int32_t> mirror;      // [num_body_vertices] mirror vertex of each body vertex.
  std::vector<char> side;           // 'l', 'r', 'm'.
  Weights weights;                  // [num_body_vertices, 24], symmetric, rows sum to 1.
  std::array<std::vector<int32_t>, kSmplNumJoints> joint_cube_vertices;  // base.obj ids per joint.
  // Largest |w(v,j) - w(mirror v, mirror j)| of the merged weights before
  // symmetrization (how asymmetric the source was).
  double source_weight_asymmetry = 0.0;
};

// `body_dir`: the folder with makehuman/, mpfb2/ and derived/.
absl::StatusOr<SourceData> LoadSourceData(const std::string& body_dir);

// Joint positions [24, 3] (same units as `vertices`) from the joint cubes.
Eigen::Matrix<double, kSmplNumJoints, 3, Eigen::RowMajor> JointsFromCubes(const SourceData& source,
                                                                          const Positions& vertices);

}  // namespace motionprior::body::makehuman

#endif  // MOTIONPRIOR_CORE_BODY_MAKEHUMAN_SOURCE_DATA_H_
