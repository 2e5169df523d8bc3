#include "core/body/makehuman/source_data.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/io/gzip_file.h"
#include "core/util/status_macros.h"

namespace motionprior::body::makehuman {
namespace {

constexpr char kBodyGroup[] = "body";

struct JointMapping {
  std::array<std::string, kSmplNumJoints> cube;
  std::array<std::vector<std::string>, kSmplNumJoints> merge;
};

absl::StatusOr<JointMapping> ReadMapping(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, io::ReadMaybeGzippedFile(path));
  const nlohmann::json json = nlohmann::json::parse(text, nullptr, false);
  if (json.is_discarded() || !json.contains("joints") || !json["joints"].is_array() ||
      json["joints"].size() != kSmplNumJoints) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": expected \"joints\", a list of ", kSmplNumJoints));
  }
  JointMapping mapping;
  for (const auto& entry : json["joints"]) {
    if (!entry.contains("i") || !entry["i"].is_number_integer() || !entry.contains("smpl") ||
        !entry.contains("parent") || !entry.contains("joint_cube") || !entry.contains("merge") ||
        !entry["merge"].is_array()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": a joint needs i, smpl, parent, joint_cube, merge"));
    }
    const int64_t i = entry["i"].get<int64_t>();
    if (i < 0 || i >= kSmplNumJoints || entry["smpl"].get<std::string>() != std::string(SmplJointNames()[i]) ||
        entry["parent"].get<int64_t>() != SmplParents()[i]) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": joint ", i, " (", entry["smpl"].dump(),
                                                     ") does not match the SMPL tree's name/parent"));
    }
    mapping.cube[i] = entry["joint_cube"].get<std::string>();
    for (const auto& bone : entry["merge"]) mapping.merge[i].push_back(bone.get<std::string>());
  }
  return mapping;
}

Triangles TriangulateBody(const ObjMesh& obj, int64_t* num_body_vertices, absl::Status* status) {
  std::vector<std::array<int32_t, 3>> tris;
  int32_t max_vertex = -1;
  for (size_t f = 0; f < obj.faces.size(); ++f) {
    if (obj.face_group[f] != kBodyGroup) continue;
    const auto& poly = obj.faces[f];
    for (int32_t v : poly) max_vertex = std::max(max_vertex, v);
    if (poly.size() == 4) {
      // Split along the shorter diagonal: fewer slivers.
      const double d02 = (obj.vertices.row(poly[0]) - obj.vertices.row(poly[2])).norm();
      const double d13 = (obj.vertices.row(poly[1]) - obj.vertices.row(poly[3])).norm();
      if (d02 <= d13) {
        tris.push_back({poly[0], poly[1], poly[2]});
        tris.push_back({poly[0], poly[2], poly[3]});
      } else {
        tris.push_back({poly[0], poly[1], poly[3]});
        tris.push_back({poly[1], poly[2], poly[3]});
      }
    } else {
      for (size_t k = 1; k + 1 < poly.size(); ++k) tris.push_back({poly[0], poly[k], poly[k + 1]});
    }
  }
  *num_body_vertices = max_vertex + 1;
  if (tris.empty()) *status = absl::InvalidArgumentError("base.obj: no faces in group `body`");
  Triangles out(static_cast<int64_t>(tris.size()), 3);
  for (size_t i = 0; i < tris.size(); ++i) {
    for (int k = 0; k < 3; ++k) out(static_cast<int64_t>(i), k) = tris[i][k];
  }
  return out;
}

}  // namespace

absl::StatusOr<SourceData> LoadSourceData(const std::string& body_dir) {
  SourceData source;
  MP_ASSIGN_OR_RETURN(ObjMesh obj, ReadObj(absl::StrCat(body_dir, "/makehuman/base.obj.gz")));
  MP_ASSIGN_OR_RETURN(MirrorMap mirror, ReadMirror(absl::StrCat(body_dir, "/mpfb2/hm08.mirror.gz")));
  MP_ASSIGN_OR_RETURN(BoneWeights bone_weights,
                      ReadWeights(absl::StrCat(body_dir, "/mpfb2/weights.game_engine.json.gz")));
  const std::string mapping_path = absl::StrCat(body_dir, "/derived/smpl24_from_mh_game_engine.json");
  MP_ASSIGN_OR_RETURN(JointMapping mapping, ReadMapping(mapping_path));

  absl::Status status;
  source.body_faces = TriangulateBody(obj, &source.num_body_vertices, &status);
  MP_RETURN_IF_ERROR(status);
  const int64_t nv = source.num_body_vertices;
  // The body group must be the vertex prefix (every body vertex used).
  if (static_cast<int64_t>(obj.group_vertices[kBodyGroup].size()) != nv) {
    return absl::InvalidArgumentError("base.obj: group `body` is not the vertex prefix 0..n-1");
  }
  source.base_vertices = std::move(obj.vertices);
  if (static_cast<int64_t>(mirror.mirror.size()) != source.base_vertices.rows()) {
    return absl::InvalidArgumentError(absl::StrCat("hm08.mirror: ", mirror.mirror.size(), " vertices, base.obj has ",
                                                   source.base_vertices.rows()));
  }
  source.mirror.assign(mirror.mirror.begin(), mirror.mirror.begin() + nv);
  source.side.assign(mirror.side.begin(), mirror.side.begin() + nv);
  for (int64_t v = 0; v < nv; ++v) {
    if (source.mirror[v] >= nv) {
      return absl::InvalidArgumentError(absl::StrCat("hm08.mirror: body vertex ", v, " mirrors a non-body vertex"));
    }
  }

  for (int64_t j = 0; j < kSmplNumJoints; ++j) {
    auto it = obj.group_vertices.find(mapping.cube[j]);
    if (it == obj.group_vertices.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat(mapping_path, ": joint ", SmplJointNames()[j], ": no group ", mapping.cube[j], " in base.obj"));
    }
    source.joint_cube_vertices[j] = it->second;
  }

  // Merge the game_engine bones into the 24 joints.
  Weights merged = Weights::Zero(nv, kSmplNumJoints);
  std::map<std::string, int> used;
  for (int64_t j = 0; j < kSmplNumJoints; ++j) {
    for (const std::string& bone : mapping.merge[j]) {
      auto it = bone_weights.find(bone);
      if (it == bone_weights.end()) {
        return absl::InvalidArgumentError(absl::StrCat(mapping_path, ": joint ", SmplJointNames()[j], " merges bone ",
                                                       bone, ", which weights.game_engine.json lacks"));
      }
      ++used[bone];
      for (const auto& [v, w] : it->second) {
        if (v < nv) merged(v, j) += w;
      }
    }
  }
  for (const auto& [bone, rows] : bone_weights) {
    if (used[bone] != 1 && !rows.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat(mapping_path, ": bone ", bone, " is merged ", used[bone], " times, expected once"));
    }
  }
  const auto& mirror_joint = SmplMirrorJoints();
  source.weights = Weights::Zero(nv, kSmplNumJoints);
  for (int64_t v = 0; v < nv; ++v) {
    for (int64_t j = 0; j < kSmplNumJoints; ++j) {
      const double other = merged(source.mirror[v], mirror_joint[j]);
      source.source_weight_asymmetry = std::max(source.source_weight_asymmetry, std::abs(merged(v, j) - other));
      source.weights(v, j) = 0.5 * (merged(v, j) + other);
    }
    const double sum = source.weights.row(v).sum();
    if (!(sum > 1e-6)) {
      return absl::InvalidArgumentError(absl::StrCat("weights.game_engine.json: body vertex ", v,
                                                     " has no weight on any mapped bone"));
    }
    source.weights.row(v) /= sum;
  }
  return source;
}

Eigen::Matrix<double, kSmplNumJoints, 3, Eigen::RowMajor> JointsFromCubes(const SourceData& source,
                                                                          const Positions& vertices) {
  Eigen::Matrix<double, kSmplNumJoints, 3, Eigen::RowMajor> joints;
  for (int64_t j = 0; j < kSmplNumJoints; ++j) {
    joints.row(j) = MeanOf(vertices, source.joint_cube_vertices[j]).transpose();
  }
  return joints;
}

}  // namespace motionprior::body::makehuman
