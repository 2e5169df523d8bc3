#include "core/motion/joint_map.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/util/status_macros.h"

#ifndef MOTIONPRIOR_JOINT_MAP_DIR
#define MOTIONPRIOR_JOINT_MAP_DIR "core/motion/joint_maps"
#endif

namespace motionprior::motion {
namespace {

absl::Status MapError(absl::string_view source, absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(source, ": ", what));
}

absl::StatusOr<Eigen::Vector3d> ReadVector(const nlohmann::json& j, absl::string_view source, absl::string_view key) {
  if (!j.is_array() || j.size() != 3) return MapError(source, absl::StrCat("'", key, "' must be 3 numbers"));
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) return MapError(source, absl::StrCat("'", key, "' must be 3 numbers"));
    v[i] = j[i].get<double>();
  }
  return v;
}

}  // namespace

absl::StatusOr<JointMap> ParseJointMap(absl::string_view json_text, absl::string_view source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json_text.begin(), json_text.end(), nullptr, /*allow_exceptions=*/true,
                              /*ignore_comments=*/true);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte: 1-based offset of the character where parsing failed.
    const size_t at = std::min<size_t>(e.byte > 0 ? e.byte - 1 : 0, json_text.size());
    const absl::string_view before = json_text.substr(0, at);
    const size_t line = 1 + std::count(before.begin(), before.end(), '\n');
    const size_t line_start = before.rfind('\n');
    const size_t column = at - (line_start == absl::string_view::npos ? 0 : line_start + 1) + 1;
    return MapError(source, absl::StrCat("not valid JSON at line ", line, ", column ", column));
  }
  if (!j.is_object()) return MapError(source, "expected a JSON object");
  JointMap map;
  map.source = std::string(source);
  if (!j.contains("rig") || !j["rig"].is_string()) return MapError(source, "needs a \"rig\" string");
  map.rig = j["rig"].get<std::string>();
  static const char* kKnown[] = {"rig",         "aliases",   "units_to_metres",           "trim_start_frames",
                                 "tpose_frame", "flip_axis", "source_to_target_axes",     "joints",
                                 "description", "notes",     "joint_translation_channels"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const char* k : kKnown) known |= it.key() == k;
    if (!known) return MapError(source, absl::StrCat("unknown key \"", it.key(), "\""));
  }
  if (j.contains("aliases")) {
    if (!j["aliases"].is_array()) return MapError(source, "\"aliases\" must be a list of strings");
    for (const auto& a : j["aliases"]) {
      if (!a.is_string()) return MapError(source, "\"aliases\" must be a list of strings");
      map.aliases.push_back(a.get<std::string>());
    }
  }
  if (j.contains("units_to_metres")) {
    if (!j["units_to_metres"].is_number() || j["units_to_metres"].get<double>() <= 0) {
      return MapError(source, "\"units_to_metres\" must be a positive number");
    }
    map.units_to_metres = j["units_to_metres"].get<double>();
  }
  if (j.contains("trim_start_frames")) {
    if (!j["trim_start_frames"].is_number_integer() || j["trim_start_frames"].get<int64_t>() < 0) {
      return MapError(source, "\"trim_start_frames\" must be a non-negative integer");
    }
    map.trim_start_frames = j["trim_start_frames"].get<int64_t>();
  }
  if (j.contains("tpose_frame")) {
    if (!j["tpose_frame"].is_number_integer() || j["tpose_frame"].get<int64_t>() < 0) {
      return MapError(source, "\"tpose_frame\" must be a non-negative integer (a frame of the file)");
    }
    map.tpose_frame = j["tpose_frame"].get<int64_t>();
  }
  if (j.contains("joint_translation_channels")) {
    const auto& v = j["joint_translation_channels"];
    if (!v.is_string() || (v.get<std::string>() != "add" && v.get<std::string>() != "ignore")) {
      return MapError(source, "\"joint_translation_channels\" must be \"add\" or \"ignore\"");
    }
    map.ignore_joint_translations = v.get<std::string>() == "ignore";
  }
  if (j.contains("source_to_target_axes")) {
    const auto& rows = j["source_to_target_axes"];
    if (!rows.is_array() || rows.size() != 3) return MapError(source, "\"source_to_target_axes\" must be 3 rows");
    for (int r = 0; r < 3; ++r) {
      MP_ASSIGN_OR_RETURN(Eigen::Vector3d row, ReadVector(rows[r], source, "source_to_target_axes"));
      map.source_to_target.row(r) = row.transpose();
    }
    const Eigen::Matrix3d a = map.source_to_target;
    if (!(a * a.transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-6) || a.determinant() < 0) {
      return MapError(source, "\"source_to_target_axes\" must be a rotation (orthonormal, determinant +1)");
    }
  }
  if (j.contains("flip_axis")) {
    MP_ASSIGN_OR_RETURN(map.flip_axis, ReadVector(j["flip_axis"], source, "flip_axis"));
    if (map.flip_axis.norm() < 1e-9) return MapError(source, "\"flip_axis\" must not be zero");
    map.flip_axis.normalize();
  }
  if (!j.contains("joints") || !j["joints"].is_object()) return MapError(source, "needs a \"joints\" object");
  for (auto it = j["joints"].begin(); it != j["joints"].end(); ++it) {
    const std::optional<int64_t> index = body::SmplJointIndex(it.key());
    if (!index) {
      std::vector<std::string> names(body::SmplJointNames().begin(), body::SmplJointNames().end());
      return MapError(source, absl::StrCat("\"joints\" key \"", it.key(), "\" is not an SMPL joint (one of ",
                                           absl::StrJoin(names, ", "), ")"));
    }
    if (!it.value().is_string() || it.value().get<std::string>().empty()) {
      return MapError(source, absl::StrCat("\"joints\".\"", it.key(), "\" must name a source joint"));
    }
    map.joints[*index] = it.value().get<std::string>();
  }
  if (map.joints[body::kPelvis].empty()) return MapError(source, "\"joints\" must map \"pelvis\"");
  return map;
}

absl::StatusOr<JointMap> ReadJointMap(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open joint map"));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseJointMap(buffer.str(), path);
}

std::string DefaultJointMapDir() { return MOTIONPRIOR_JOINT_MAP_DIR; }

absl::StatusOr<JointMapLibrary> JointMapLibrary::Load(const std::string& dir) {
  JointMapLibrary library;
  library.dir_ = dir;
  std::error_code error;
  if (!std::filesystem::is_directory(dir, error)) {
    return absl::NotFoundError(absl::StrCat(dir, ": joint map folder does not exist"));
  }
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir, error)) {
    if (entry.path().extension() == ".json") files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  for (const std::string& file : files) {
    MP_ASSIGN_OR_RETURN(JointMap map, ReadJointMap(file));
    if (library.maps_.count(map.rig) || library.alias_.count(map.rig)) {
      return absl::InvalidArgumentError(absl::StrCat(file, ": rig '", map.rig, "' is defined twice in ", dir));
    }
    for (const std::string& alias : map.aliases) library.alias_[alias] = map.rig;
    library.maps_[map.rig] = std::move(map);
  }
  return library;
}

absl::StatusOr<const JointMap*> JointMapLibrary::Find(absl::string_view rig) const {
  std::string name(rig);
  if (auto a = alias_.find(name); a != alias_.end()) name = a->second;
  auto it = maps_.find(name);
  if (it == maps_.end()) {
    std::vector<std::string> known;
    for (const auto& [k, v] : maps_) known.push_back(k);
    return absl::NotFoundError(absl::StrCat("no joint map for rig '", rig, "' in ", dir_, " (have: ",
                                            absl::StrJoin(known, ", "), ")"));
  }
  return &it->second;
}

}  // namespace motionprior::motion
