#include "core/motion/asf_amc_import.h"

#include <cmath>
#include <map>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/io/gzip_file.h"
#include "core/motion/text_input.h"
#include "core/util/status_macros.h"

namespace motionprior::motion {
namespace {

absl::Status LineError(absl::string_view source, int64_t line, absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(source, ":", line, ": ", what));
}

// "rx" -> 0, "ty" -> 4, ...; -1 when unknown. "l" (bone length dof) is -2.
int DofIndex(absl::string_view token) {
  const std::string t = absl::AsciiStrToLower(token);
  if (t == "l") return -2;
  if (t.size() != 2 || (t[0] != 'r' && t[0] != 't') || t[1] < 'x' || t[1] > 'z') return -1;
  return (t[0] == 'r' ? 0 : 3) + (t[1] - 'x');
}

// Rotation from Euler angles (radians) about axes `order` (e.g. "XYZ"), the
// first applied first: R = R_last * ... * R_first.
Eigen::Matrix3d AcclaimRotation(const double* angles, const std::vector<int>& axes) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  for (size_t i = 0; i < axes.size(); ++i) {
    r = Eigen::AngleAxisd(angles[i], Eigen::Vector3d::Unit(axes[i])).toRotationMatrix() * r;
  }
  return r;
}

absl::StatusOr<std::vector<int>> ParseAxisOrder(absl::string_view token, absl::string_view source, int64_t line) {
  std::vector<int> axes;
  for (char c : absl::AsciiStrToUpper(token)) {
    if (c < 'X' || c > 'Z') return LineError(source, line, absl::StrCat("axis order '", token, "' is not XYZ-like"));
    axes.push_back(c - 'X');
  }
  if (axes.size() != 3) return LineError(source, line, absl::StrCat("axis order '", token, "' needs 3 letters"));
  return axes;
}

absl::Status ParseNumbers(const std::vector<absl::string_view>& tokens, size_t first, size_t count,
                          absl::string_view source, int64_t line, double* out) {
  if (tokens.size() < first + count) {
    return LineError(source, line, absl::StrCat("expected ", count, " numbers after '", tokens[0], "'"));
  }
  for (size_t i = 0; i < count; ++i) {
    if (!ParseFiniteDouble(tokens[first + i], &out[i])) {
      return LineError(source, line, absl::StrCat("'", tokens[first + i], "' is not a finite number"));
    }
  }
  return absl::OkStatus();
}

// What ParseAsf has read so far, section by section.
struct AsfReader {
  AsfSkeleton skel;
  absl::string_view source;
  AsfBone* bone = nullptr;  // the bone block being read
  bool in_limits = false;
  double length_scale = 0.45;
  std::map<std::string, int64_t> index;  // bone name -> position in skel.bones
  std::vector<std::pair<std::string, std::vector<std::string>>> hierarchy;
  std::vector<int> root_axis_order = {0, 1, 2};
  Eigen::Vector3d root_orientation = Eigen::Vector3d::Zero();

  absl::Status Units(const std::vector<absl::string_view>& t, int64_t line) {
    if (t[0] == "length" && t.size() >= 2) {
      if (!ParseFiniteDouble(t[1], &length_scale) || length_scale <= 0) {
        return LineError(source, line, "length unit must be a positive number");
      }
    } else if (t[0] == "angle" && t.size() >= 2) {
      skel.degrees = absl::AsciiStrToLower(t[1]) != "rad";
    }
    return absl::OkStatus();
  }

  absl::Status Root(const std::vector<absl::string_view>& t, int64_t line) {
    if (t[0] == "order") {
      skel.root_dofs.clear();
      for (size_t i = 1; i < t.size(); ++i) {
        const int d = DofIndex(t[i]);
        if (d < 0) return LineError(source, line, absl::StrCat("unknown root dof '", t[i], "'"));
        skel.root_dofs.push_back(d);
      }
    } else if (t[0] == "axis" && t.size() >= 2) {
      MP_ASSIGN_OR_RETURN(root_axis_order, ParseAxisOrder(t[1], source, line));
    } else if (t[0] == "position") {
      MP_RETURN_IF_ERROR(ParseNumbers(t, 1, 3, source, line, skel.root_position.data()));
    } else if (t[0] == "orientation") {
      MP_RETURN_IF_ERROR(ParseNumbers(t, 1, 3, source, line, root_orientation.data()));
    }
    return absl::OkStatus();
  }

  absl::Status BoneData(const std::vector<absl::string_view>& t, int64_t line) {
    if (t[0] == "begin") {
      skel.bones.emplace_back();
      bone = &skel.bones.back();
      in_limits = false;
    } else if (t[0] == "end") {
      if (bone == nullptr || bone->name.empty()) return LineError(source, line, "bone without a name");
      index[bone->name] = static_cast<int64_t>(skel.bones.size()) - 1;
      bone = nullptr;
    } else if (bone == nullptr) {
      return LineError(source, line, absl::StrCat("'", t[0], "' outside a begin/end bone block"));
    } else if (t[0] == "name" && t.size() >= 2) {
      bone->name = std::string(t[1]);
    } else if (t[0] == "direction") {
      MP_RETURN_IF_ERROR(ParseNumbers(t, 1, 3, source, line, bone->direction.data()));
      if (bone->direction.norm() > 0) bone->direction.normalize();
    } else if (t[0] == "length") {
      MP_RETURN_IF_ERROR(ParseNumbers(t, 1, 1, source, line, &bone->length));
    } else if (t[0] == "axis") {
      double angles[3];
      MP_RETURN_IF_ERROR(ParseNumbers(t, 1, 3, source, line, angles));
      std::vector<int> order = {0, 1, 2};
      if (t.size() >= 5) {
        MP_ASSIGN_OR_RETURN(order, ParseAxisOrder(t[4], source, line));
      }
      const double unit = skel.degrees ? M_PI / 180.0 : 1.0;
      double ordered[3];
      for (int i = 0; i < 3; ++i) ordered[i] = angles[order[i]] * unit;
      bone->axis = AcclaimRotation(ordered, order);
    } else if (t[0] == "dof") {
      for (size_t i = 1; i < t.size(); ++i) {
        const int d = DofIndex(t[i]);
        if (d == -1) return LineError(source, line, absl::StrCat("unknown dof '", t[i], "'"));
        bone->dofs.push_back(d);  // -2 (length) is read and ignored.
      }
    } else if (t[0] == "limits") {
      in_limits = true;
    } else if (!in_limits && t[0] != "id" && t[0] != "bodymass" && t[0] != "cofmass") {
      return LineError(source, line, absl::StrCat("unknown bone field '", t[0], "'"));
    }
    return absl::OkStatus();
  }

  void Hierarchy(const std::vector<absl::string_view>& t) {
    if (t[0] == "begin" || t[0] == "end") return;
    hierarchy.emplace_back(std::string(t[0]), std::vector<std::string>(t.begin() + 1, t.end()));
  }

  // Parents from :hierarchy, then the bones reordered so parents come first
  // (breadth-first from the root).
  absl::Status OrderBonesParentsFirst() {
    std::vector<int64_t> parent(skel.bones.size(), -2);
    for (const auto& [name, children] : hierarchy) {
      int64_t p = -1;
      if (name != "root") {
        auto it = index.find(name);
        if (it == index.end()) {
          return absl::InvalidArgumentError(absl::StrCat(source, ": :hierarchy names unknown bone '", name, "'"));
        }
        p = it->second;
      }
      for (const std::string& child : children) {
        auto it = index.find(child);
        if (it == index.end()) {
          return absl::InvalidArgumentError(absl::StrCat(source, ": :hierarchy names unknown bone '", child, "'"));
        }
        parent[it->second] = p;
      }
    }
    std::vector<AsfBone> ordered;
    std::vector<int64_t> new_index(skel.bones.size(), -1);
    std::vector<int64_t> frontier = {-1};
    while (!frontier.empty()) {
      std::vector<int64_t> next;
      for (int64_t p : frontier) {
        for (size_t b = 0; b < skel.bones.size(); ++b) {
          if (parent[b] != p) continue;
          AsfBone copy = skel.bones[b];
          copy.parent = p < 0 ? -1 : new_index[p];
          new_index[b] = static_cast<int64_t>(ordered.size());
          ordered.push_back(std::move(copy));
          next.push_back(static_cast<int64_t>(b));
        }
      }
      frontier = std::move(next);
    }
    for (size_t b = 0; b < skel.bones.size(); ++b) {
      if (new_index[b] < 0) {
        return absl::InvalidArgumentError(
            absl::StrCat(source, ": bone '", skel.bones[b].name, "' is not attached to the root in :hierarchy"));
      }
    }
    skel.bones = std::move(ordered);
    return absl::OkStatus();
  }
};

// The joints of an AMC motion on `skel`: the root, then the bones (each at its
// start), then an "_end" joint at the tip of every leaf bone.
void AddAsfJoints(const AsfSkeleton& skel, SkeletonMotion* m) {
  const int64_t num_bones = static_cast<int64_t>(skel.bones.size());
  m->names.push_back("root");
  m->parents.push_back(-1);
  m->offsets.push_back(skel.root_position);
  std::vector<bool> has_child(num_bones, false);
  for (int64_t b = 0; b < num_bones; ++b) {
    const AsfBone& bone = skel.bones[b];
    m->names.push_back(bone.name);
    const int64_t p = bone.parent;
    m->parents.push_back(p < 0 ? 0 : p + 1);
    m->offsets.push_back(p < 0 ? Eigen::Vector3d::Zero()
                               : Eigen::Vector3d(skel.bones[p].direction * skel.bones[p].length));
    if (p >= 0) has_child[p] = true;
  }
  for (int64_t b = 0; b < num_bones; ++b) {
    if (has_child[b]) continue;
    m->names.push_back(skel.bones[b].name + "_end");
    m->parents.push_back(b + 1);
    m->offsets.push_back(skel.bones[b].direction * skel.bones[b].length);
  }
}

// One AMC line of the root's values: its position and rotation this frame.
absl::Status ReadAmcRoot(const std::vector<absl::string_view>& t, const AsfSkeleton& skel, double angle_unit,
                         absl::string_view source, int64_t line, Eigen::Vector3d* position, Eigen::Matrix3d* rotation) {
  const size_t k = skel.root_dofs.size();
  if (t.size() != k + 1) {
    return LineError(source, line, absl::StrCat("root has ", t.size() - 1, " values, expected ", k));
  }
  double values[8];
  MP_RETURN_IF_ERROR(ParseNumbers(t, 1, k, source, line, values));
  *position = skel.root_position;
  std::vector<int> axes;
  double angles[3];
  for (size_t i = 0; i < k; ++i) {
    const int d = skel.root_dofs[i];
    if (d >= 3) {
      (*position)[d - 3] = skel.root_position[d - 3] + values[i];
    } else {
      angles[axes.size()] = values[i] * angle_unit;
      axes.push_back(d);
    }
  }
  *rotation = skel.root_axis * AcclaimRotation(angles, axes) * skel.root_axis.transpose();
  return absl::OkStatus();
}

// One AMC line of a bone's values: its local rotation this frame (in the
// parent's frame: the bone's axis, its dofs' rotation, the axis undone).
absl::Status ReadAmcBone(const std::vector<absl::string_view>& t, const AsfBone& bone, double angle_unit,
                         absl::string_view source, int64_t line, Eigen::Matrix3d* rotation) {
  if (t.size() != bone.dofs.size() + 1 || bone.dofs.size() > 8) {
    return LineError(source, line, absl::StrCat("bone '", bone.name, "' has ", t.size() - 1, " values, expected ",
                                                bone.dofs.size(), " (its ASF dofs)"));
  }
  double values[8];
  MP_RETURN_IF_ERROR(ParseNumbers(t, 1, bone.dofs.size(), source, line, values));
  std::vector<int> axes;
  double angles[8];
  for (size_t i = 0; i < bone.dofs.size(); ++i) {
    if (bone.dofs[i] >= 0 && bone.dofs[i] < 3) {
      angles[axes.size()] = values[i] * angle_unit;
      axes.push_back(bone.dofs[i]);
    }
  }
  *rotation = bone.axis * AcclaimRotation(angles, axes) * bone.axis.transpose();
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<AsfSkeleton> ParseAsf(absl::string_view text, absl::string_view source) {
  AsfReader reader;
  reader.skel.source = std::string(source);
  reader.source = source;
  LineCursor cursor(text);
  std::string section;
  while (cursor.Next()) {
    std::vector<absl::string_view> t = cursor.Tokens();
    if (t.empty() || absl::StartsWith(t[0], "#")) continue;
    const int64_t line = cursor.line_number();
    if (absl::StartsWith(t[0], ":")) {
      // :units, :root, :bonedata, :hierarchy are read below; :version, :name,
      // :documentation and others carry nothing used.
      section = std::string(t[0]);
      reader.in_limits = false;
      continue;
    }
    if (section == ":units") {
      MP_RETURN_IF_ERROR(reader.Units(t, line));
    } else if (section == ":root") {
      MP_RETURN_IF_ERROR(reader.Root(t, line));
    } else if (section == ":bonedata") {
      MP_RETURN_IF_ERROR(reader.BoneData(t, line));
    } else if (section == ":hierarchy") {
      reader.Hierarchy(t);
    }
  }
  AsfSkeleton& skel = reader.skel;
  if (skel.bones.empty()) return absl::InvalidArgumentError(absl::StrCat(source, ": no :bonedata bones"));
  skel.metres_per_unit = 0.0254 / reader.length_scale;
  const double unit = skel.degrees ? M_PI / 180.0 : 1.0;
  double ordered[3];
  for (int i = 0; i < 3; ++i) ordered[i] = reader.root_orientation[reader.root_axis_order[i]] * unit;
  skel.root_axis = AcclaimRotation(ordered, reader.root_axis_order);
  MP_RETURN_IF_ERROR(reader.OrderBonesParentsFirst());
  return std::move(reader.skel);
}

absl::StatusOr<AsfSkeleton> ReadAsf(const std::string& path) {
  MP_ASSIGN_OR_RETURN(std::string text, io::ReadMaybeGzippedFile(path));
  return ParseAsf(text, path);
}

absl::StatusOr<SkeletonMotion> ParseAmc(absl::string_view text, const AsfSkeleton& skel, absl::string_view source,
                                        double fps) {
  SkeletonMotion m;
  m.source = std::string(source);
  m.fps = fps;
  m.metres_per_unit = skel.metres_per_unit;
  AddAsfJoints(skel, &m);
  const int64_t num_bones = static_cast<int64_t>(skel.bones.size());
  const int64_t joints = m.num_joints();
  std::map<std::string, int64_t> bone_index;
  for (int64_t b = 0; b < num_bones; ++b) bone_index[skel.bones[b].name] = b;

  LineCursor cursor(text);
  int64_t frame = -1;
  bool degrees = true;
  while (cursor.Next()) {
    std::vector<absl::string_view> t = cursor.Tokens();
    const int64_t line = cursor.line_number();
    if (t.empty() || absl::StartsWith(t[0], "#")) continue;
    if (absl::StartsWith(t[0], ":")) {
      if (absl::AsciiStrToUpper(t[0]) == ":RADIANS") degrees = false;
      if (absl::AsciiStrToUpper(t[0]) == ":DEGREES") degrees = true;
      continue;
    }
    double number = 0;
    if (t.size() == 1 && ParseFiniteDouble(t[0], &number)) {
      ++frame;
      m.local_rotations.resize((frame + 1) * joints, Eigen::Matrix3d::Identity());
      m.root_positions.push_back(skel.root_position);
      continue;
    }
    if (frame < 0) return LineError(source, line, absl::StrCat("'", t[0], "' before the first frame number"));
    const double angle_unit = degrees ? M_PI / 180.0 : 1.0;
    if (t[0] == "root") {
      MP_RETURN_IF_ERROR(ReadAmcRoot(t, skel, angle_unit, source, line, &m.root_positions[frame],
                                     &m.local_rotations[frame * joints]));
      continue;
    }
    auto it = bone_index.find(std::string(t[0]));
    if (it == bone_index.end()) {
      return LineError(source, line, absl::StrCat("bone '", t[0], "' is not in the skeleton ", skel.source));
    }
    MP_RETURN_IF_ERROR(ReadAmcBone(t, skel.bones[it->second], angle_unit, source, line,
                                   &m.local_rotations[frame * joints + it->second + 1]));
  }
  if (frame < 0) return absl::InvalidArgumentError(absl::StrCat(source, ": no frames"));
  m.num_frames = frame + 1;
  MP_RETURN_IF_ERROR(ValidateSkeletonMotion(m));
  return m;
}

absl::StatusOr<SkeletonMotion> ReadAmc(const std::string& path, const AsfSkeleton& skeleton, double fps) {
  MP_ASSIGN_OR_RETURN(std::string text, io::ReadMaybeGzippedFile(path));
  return ParseAmc(text, skeleton, path, fps);
}

}  // namespace motionprior::motion
