// File: formats.h
//
// Readers for the MakeHuman / MPFB2 asset formats in ../shared/data/body
// (all CC0; any file may be gzip-compressed):
// - base.obj (hm08): `v x y z`, `g group`, `f a/ta b/tb ...` polygons,
//   1-based. Decimetres, Y up, face +Z, character's left +X.
// - *.target: lines `vid dx dy dz` (sparse offsets, same axes and units),
//   `#` comments.
// - hm08.mirror: lines `vid mirror_vid side` (side l, r or m).
// - weights (MakeHuman .mhw and MPFB2 weights.*.json share the layout):
//   {"weights": {bone: [[vid, w], ...]}}.
// - .mhskel: {"bones": {name: {"head", "tail", "parent"}}, "joints":
//   {name: [vid, ...]}}: each joint is the mean of its vertices.
// Errors name the file and the line or key.
#ifndef MOTIONPRIOR_CORE_BODY_MAKEHUMAN_FORMATS_H_
#define MOTIONPRIOR_CORE_BODY_MAKEHUMAN_FORMATS_H_

#include <Eigen/Core>

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"

namespace motionprior::body::makehuman {

using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct ObjMesh {
  Positions vertices;                                  // [V, 3], file units.
  std::vector<std::vector<int32_t>> faces;             // 0-based polygons.
  std::vector<std::string> face_group;                 // group name per face.
  // Vertex indices used by each group's faces, sorted, unique.
  std::map<std::string, std::vector<int32_t>> group_vertices;
};
absl::StatusOr<ObjMesh> ReadObj(const std::string& path);

// A sparse vertex offset field.
struct Target {
  std::vector<int32_t> vertex;  // vertex ids, in file order.
  Positions offset;             // [vertex.size(), 3], file units.
};
absl::StatusOr<Target> ReadTarget(const std::string& path);

struct MirrorMap {
  std::vector<int32_t> mirror;  // mirror[v]: v's left/right counterpart.
  std::vector<char> side;       // 'l', 'r' or 'm'.
};
// Every vertex 0..n-1 must appear once; mirror must be an involution.
absl::StatusOr<MirrorMap> ReadMirror(const std::string& path);

// bone -> [(vertex, weight)].
using BoneWeights = std::map<std::string, std::vector<std::pair<int32_t, double>>>;
absl::StatusOr<BoneWeights> ReadWeights(const std::string& path);

struct Skeleton {
  struct Bone {
    std::string parent;  // empty for a root.
    std::string head;    // joint names.
    std::string tail;
  };
  std::map<std::string, Bone> bones;
  std::map<std::string, std::vector<int32_t>> joints;
};
absl::StatusOr<Skeleton> ReadMhskel(const std::string& path);

// Mean of `vertices`' rows listed in `ids` (ids must be valid and non-empty).
Eigen::Vector3d MeanOf(const Positions& vertices, const std::vector<int32_t>& ids);

}  // namespace motionprior::body::makehuman

#endif  // MOTIONPRIOR_CORE_BODY_MAKEHUMAN_FORMATS_H_
