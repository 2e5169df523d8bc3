#include "core/body/makehuman/formats.h"

#include <algorithm>
#include <charconv>
#include <set>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/io/gzip_file.h"
#include "core/util/status_macros.h"

namespace motionprior::body::makehuman {
namespace {

// Splits `text` into lines without copying; calls fn(line, line_number).
template <typename Fn>
absl::Status ForEachLine(const std::string& text, Fn fn) {
  size_t begin = 0;
  int64_t number = 0;
  while (begin < text.size()) {
    size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    size_t stop = end;
    if (stop > begin && text[stop - 1] == '\r') --stop;
    ++number;
    MP_RETURN_IF_ERROR(fn(text.data() + begin, text.data() + stop, number));
    begin = end + 1;
  }
  return absl::OkStatus();
}

const char* SkipSpace(const char* p, const char* end) {
  while (p < end && (*p == ' ' || *p == '\t')) ++p;
  return p;
}

bool ParseDouble(const char*& p, const char* end, double* out) {
  p = SkipSpace(p, end);
  if (p < end && *p == '+') ++p;
  auto [next, ec] = std::from_chars(p, end, *out);
  if (ec != std::errc()) return false;
  p = next;
  return true;
}

bool ParseInt(const char*& p, const char* end, int64_t* out) {
  p = SkipSpace(p, end);
  auto [next, ec] = std::from_chars(p, end, *out);
  if (ec != std::errc()) return false;
  p = next;
  return true;
}

absl::Status LineError(const std::string& path, int64_t line, absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(path, ":", line, ": ", what));
}

absl::StatusOr<nlohmann::json> ReadJson(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, io::ReadMaybeGzippedFile(path));
  nlohmann::json json = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded()) return absl::InvalidArgumentError(absl::StrCat(path, ": not valid JSON"));
  return json;
}

}  // namespace

absl::StatusOr<ObjMesh> ReadObj(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, io::ReadMaybeGzippedFile(path));
  ObjMesh mesh;
  std::vector<Eigen::Vector3d> vertices;
  std::string group = "default";
  std::map<std::string, std::set<int32_t>> groups;
  MP_RETURN_IF_ERROR(ForEachLine(text, [&](const char* p, const char* end, int64_t line) -> absl::Status {
    p = SkipSpace(p, end);
    if (end - p < 2) return absl::OkStatus();
    if (p[0] == 'v' && p[1] == ' ') {
      p += 2;
      Eigen::Vector3d v;
      for (int k = 0; k < 3; ++k) {
        if (!ParseDouble(p, end, &v[k])) return LineError(path, line, "expected `v x y z`");
      }
      vertices.push_back(v);
    } else if (p[0] == 'g' && p[1] == ' ') {
      const char* name = SkipSpace(p + 2, end);
      group.assign(name, end);
    } else if (p[0] == 'f' && p[1] == ' ') {
      p += 2;
      std::vector<int32_t> face;
      while (true) {
        p = SkipSpace(p, end);
        if (p >= end) break;
        int64_t index = 0;
        if (!ParseInt(p, end, &index)) return LineError(path, line, "expected `f v[/vt[/vn]] ...`");
        if (index < 0) index += static_cast<int64_t>(vertices.size()) + 1;  // OBJ relative index.
        if (index < 1 || index > static_cast<int64_t>(vertices.size())) {
          return LineError(path, line, absl::StrCat("vertex index ", index, " outside 1..", vertices.size()));
        }
        face.push_back(static_cast<int32_t>(index - 1));
        while (p < end && *p != ' ' && *p != '\t') ++p;  // skip /vt/vn
      }
      if (face.size() < 3) return LineError(path, line, "a face needs at least 3 vertices");
      for (int32_t v : face) groups[group].insert(v);
      mesh.faces.push_back(std::move(face));
      mesh.face_group.push_back(group);
    }
    return absl::OkStatus();
  }));
  if (vertices.empty()) return absl::InvalidArgumentError(absl::StrCat(path, ": no vertices"));
  mesh.vertices.resize(static_cast<int64_t>(vertices.size()), 3);
  for (size_t i = 0; i < vertices.size(); ++i) mesh.vertices.row(static_cast<int64_t>(i)) = vertices[i];
  for (auto& [name, ids] : groups) mesh.group_vertices[name] = std::vector<int32_t>(ids.begin(), ids.end());
  return mesh;
}

absl::StatusOr<Target> ReadTarget(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, io::ReadMaybeGzippedFile(path));
  std::vector<int32_t> ids;
  std::vector<Eigen::Vector3d> offsets;
  MP_RETURN_IF_ERROR(ForEachLine(text, [&](const char* p, const char* end, int64_t line) -> absl::Status {
    p = SkipSpace(p, end);
    if (p >= end || *p == '#') return absl::OkStatus();
    int64_t id = 0;
    Eigen::Vector3d d;
    if (!ParseInt(p, end, &id) || id < 0 || !ParseDouble(p, end, &d[0]) || !ParseDouble(p, end, &d[1]) ||
        !ParseDouble(p, end, &d[2])) {
      return LineError(path, line, "expected `vid dx dy dz`");
    }
    ids.push_back(static_cast<int32_t>(id));
    offsets.push_back(d);
    return absl::OkStatus();
  }));
  Target target;
  target.vertex = std::move(ids);
  target.offset.resize(static_cast<int64_t>(offsets.size()), 3);
  for (size_t i = 0; i < offsets.size(); ++i) target.offset.row(static_cast<int64_t>(i)) = offsets[i];
  return target;
}

absl::StatusOr<MirrorMap> ReadMirror(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, io::ReadMaybeGzippedFile(path));
  std::vector<std::pair<int64_t, std::pair<int64_t, char>>> rows;
  MP_RETURN_IF_ERROR(ForEachLine(text, [&](const char* p, const char* end, int64_t line) -> absl::Status {
    p = SkipSpace(p, end);
    if (p >= end || *p == '#') return absl::OkStatus();
    int64_t a = 0, b = 0;
    if (!ParseInt(p, end, &a) || !ParseInt(p, end, &b)) return LineError(path, line, "expected `vid mirror side`");
    p = SkipSpace(p, end);
    if (p >= end || (*p != 'l' && *p != 'r' && *p != 'm')) return LineError(path, line, "side must be l, r or m");
    rows.push_back({a, {b, *p}});
    return absl::OkStatus();
  }));
  const int64_t n = static_cast<int64_t>(rows.size());
  MirrorMap map;
  map.mirror.assign(n, -1);
  map.side.assign(n, '?');
  for (const auto& [a, rest] : rows) {
    if (a < 0 || a >= n || rest.first < 0 || rest.first >= n) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": vertex ", a, " or its mirror is outside 0..", n - 1));
    }
    if (map.mirror[a] != -1) return absl::InvalidArgumentError(absl::StrCat(path, ": vertex ", a, " listed twice"));
    map.mirror[a] = static_cast<int32_t>(rest.first);
    map.side[a] = rest.second;
  }
  for (int64_t v = 0; v < n; ++v) {
    if (map.mirror[map.mirror[v]] != v) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": mirror of vertex ", v, " is ", map.mirror[v],
                                                     " whose mirror is not ", v));
    }
  }
  return map;
}

absl::StatusOr<BoneWeights> ReadWeights(const std::string& path) {
  MP_ASSIGN_OR_RETURN(nlohmann::json json, ReadJson(path));
  if (!json.contains("weights") || !json["weights"].is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": missing object \"weights\""));
  }
  BoneWeights out;
  for (const auto& [bone, list] : json["weights"].items()) {
    if (!list.is_array()) return absl::InvalidArgumentError(absl::StrCat(path, ": weights.", bone, " is not a list"));
    auto& rows = out[bone];
    for (const auto& pair : list) {
      if (!pair.is_array() || pair.size() != 2 || !pair[0].is_number_integer() || !pair[1].is_number()) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": weights.", bone, ": expected [vid, weight] pairs"));
      }
      const int64_t v = pair[0].get<int64_t>();
      if (v < 0) return absl::InvalidArgumentError(absl::StrCat(path, ": weights.", bone, ": negative vertex id"));
      rows.push_back({static_cast<int32_t>(v), pair[1].get<double>()});
    }
  }
  return out;
}

absl::StatusOr<Skeleton> ReadMhskel(const std::string& path) {
  MP_ASSIGN_OR_RETURN(nlohmann::json json, ReadJson(path));
  if (!json.contains("bones") || !json["bones"].is_object() || !json.contains("joints") ||
      !json["joints"].is_object()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": expected objects \"bones\" and \"joints\""));
  }
  Skeleton skeleton;
  for (const auto& [name, bone] : json["bones"].items()) {
    Skeleton::Bone b;
    if (!bone.contains("head") || !bone["head"].is_string() || !bone.contains("tail") || !bone["tail"].is_string()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": bones.", name, " needs string head and tail"));
    }
    b.head = bone["head"].get<std::string>();
    b.tail = bone["tail"].get<std::string>();
    if (bone.contains("parent") && bone["parent"].is_string()) b.parent = bone["parent"].get<std::string>();
    skeleton.bones[name] = b;
  }
  for (const auto& [name, ids] : json["joints"].items()) {
    if (!ids.is_array() || ids.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": joints.", name, " must be a non-empty list"));
    }
    for (const auto& id : ids) {
      if (!id.is_number_integer() || id.get<int64_t>() < 0) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": joints.", name, ": expected vertex ids"));
      }
      skeleton.joints[name].push_back(id.get<int32_t>());
    }
  }
  return skeleton;
}

Eigen::Vector3d MeanOf(const Positions& vertices, const std::vector<int32_t>& ids) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int32_t id : ids) sum += vertices.row(id).transpose();
  return sum / static_cast<double>(ids.size());
}

}  // namespace motionprior::body::makehuman
