#include "core/motion/joint_map_suggestion.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/motion/retarget.h"
#include "core/util/status_macros.h"

namespace motionprior::motion {
namespace {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

constexpr double kNameAndPlace = 0.95;
constexpr double kPlaceOnly = 0.75;
// A limb's bones past its ankle or wrist are all shorter than this fraction
// of its longest bone (feet and hands against thighs and forearms).
constexpr double kExtremityFraction = 0.5;
// A long branch: at least this fraction of the longest such branch.
constexpr double kLongBranchFraction = 0.5;

// The skeleton at frame 0: who hangs from whom, where, and how far each
// branch reaches.
struct Tree {
  std::vector<std::vector<int64_t>> children;
  std::vector<Vec3> position;  // frame 0, file units and axes
  std::vector<double> bone;    // distance to the parent (0 for the root)
  std::vector<double> reach;   // the longest path of bones below the joint
  std::vector<int64_t> depth;
  std::vector<int64_t> size;  // joints in the subtree, the joint included
  double tiny = 0.0;          // shorter than this is a zero-length bone
};

Tree BuildTree(const SkeletonMotion& m) {
  Tree t;
  const int64_t n = m.num_joints();
  SkeletonPose pose;
  ComputePose(m, 0, &pose);
  t.children.resize(n);
  t.position = pose.positions;
  t.bone.assign(n, 0.0);
  t.reach.assign(n, 0.0);
  t.depth.assign(n, 0);
  t.size.assign(n, 1);
  for (int64_t j = 1; j < n; ++j) {
    t.children[m.parents[j]].push_back(j);
    t.bone[j] = (t.position[j] - t.position[m.parents[j]]).norm();
    t.depth[j] = t.depth[m.parents[j]] + 1;
  }
  for (int64_t j = n - 1; j >= 1; --j) {  // parents come before children
    const int64_t p = m.parents[j];
    t.reach[p] = std::max(t.reach[p], t.bone[j] + t.reach[j]);
    t.size[p] += t.size[j];
  }
  t.tiny = 1e-4 * t.reach[0];
  return t;
}

double BranchReach(const Tree& t, int64_t child) { return t.bone[child] + t.reach[child]; }

// j's children, longest branch first.
std::vector<int64_t> Branches(const Tree& t, int64_t j) {
  std::vector<int64_t> c = t.children[j];
  std::stable_sort(c.begin(), c.end(), [&](int64_t a, int64_t b) { return BranchReach(t, a) > BranchReach(t, b); });
  return c;
}

double SecondBranch(const Tree& t, int64_t j) {
  const std::vector<int64_t> b = Branches(t, j);
  return b.size() >= 2 ? BranchReach(t, b[1]) : 0.0;
}

// From `start`, at every joint the child of longest reach, to a leaf.
std::vector<int64_t> MainPath(const Tree& t, int64_t start) {
  std::vector<int64_t> path = {start};
  while (!t.children[path.back()].empty()) path.push_back(Branches(t, path.back())[0]);
  return path;
}

// The nearest index before / after i on `path` whose joint is not at i's place.
std::optional<size_t> PreviousDistinct(const Tree& t, const std::vector<int64_t>& path, size_t i) {
  for (size_t k = i; k-- > 0;) {
    if ((t.position[path[k]] - t.position[path[i]]).norm() > t.tiny) return k;
  }
  return std::nullopt;
}
std::optional<size_t> NextDistinct(const Tree& t, const std::vector<int64_t>& path, size_t i) {
  for (size_t k = i + 1; k < path.size(); ++k) {
    if ((t.position[path[k]] - t.position[path[i]]).norm() > t.tiny) return k;
  }
  return std::nullopt;
}

// The ankle's or wrist's index: the first joint past which every bone of the
// path is short.
size_t ExtremityIndex(const Tree& t, const std::vector<int64_t>& path) {
  double longest = 0.0;
  for (int64_t j : path) longest = std::max(longest, t.bone[j]);
  for (size_t i = 0; i < path.size(); ++i) {
    bool short_after = true;
    for (size_t k = i + 1; k < path.size(); ++k) short_after &= t.bone[path[k]] < kExtremityFraction * longest;
    if (short_after) return i;
  }
  return path.size() - 1;
}

// A limb's joints from its root outward, as found on its main path.
// Arms: collar, shoulder, elbow, wrist, hand; legs: -, hip, knee, ankle, toe.
struct Limb {
  std::vector<int64_t> path;
  std::optional<int64_t> base, upper, middle, end, tip;
};

Limb ReadLimb(const Tree& t, int64_t start) {
  Limb limb;
  limb.path = MainPath(t, start);
  const size_t e = ExtremityIndex(t, limb.path);
  limb.end = limb.path[e];
  if (std::optional<size_t> tip = NextDistinct(t, limb.path, e)) limb.tip = limb.path[*tip];
  if (std::optional<size_t> middle = PreviousDistinct(t, limb.path, e)) {
    limb.middle = limb.path[*middle];
    if (std::optional<size_t> upper = PreviousDistinct(t, limb.path, *middle)) {
      limb.upper = limb.path[*upper];
      if (std::optional<size_t> base = PreviousDistinct(t, limb.path, *upper))
        limb.base = limb.path[*base];
      else if (*upper > 0)
        limb.base = limb.path[0];  // the collar starts where the chest is
    }
  }
  return limb;
}

// What differs between two names of the same joint on the two sides, as
// written ("lfemur"/"rfemur" -> "l"/"r") and widened to whole words
// ("LeftFoot"/"RightFoot" -> "left"/"right", not "lef"/"righ").
std::array<std::pair<std::string, std::string>, 2> Differences(const std::string& a, const std::string& b) {
  size_t prefix = 0;
  while (prefix < a.size() && prefix < b.size() && a[prefix] == b[prefix]) ++prefix;
  size_t suffix = 0;
  while (suffix < a.size() - prefix && suffix < b.size() - prefix &&
         a[a.size() - 1 - suffix] == b[b.size() - 1 - suffix]) {
    ++suffix;
  }
  auto middles = [&](size_t p, size_t s) {
    return std::make_pair(absl::AsciiStrToLower(a.substr(p, a.size() - p - s)),
                          absl::AsciiStrToLower(b.substr(p, b.size() - p - s)));
  };
  const auto raw = middles(prefix, suffix);
  // A lower-case letter or digit continues the word it follows.
  auto continues = [](char c) { return absl::ascii_islower(c) || absl::ascii_isdigit(c); };
  size_t wide_prefix = prefix, wide_suffix = suffix;
  while (wide_prefix > 0 && continues(a[wide_prefix]) && absl::ascii_isalnum(a[wide_prefix - 1])) --wide_prefix;
  while (wide_suffix > 0 && continues(a[a.size() - wide_suffix])) --wide_suffix;
  return {raw, middles(wide_prefix, wide_suffix)};
}

// +1 when `a` is the left one of the pair, -1 when the right, 0 when the names do not say.
int SideFromNames(const std::string& a, const std::string& b) {
  auto side = [](const std::string& s) {
    if (s == "l" || s == "left" || s == "lt" || s == "lft") return 1;
    if (s == "r" || s == "right" || s == "rt" || s == "rgt") return -1;
    return 0;
  };
  for (const auto& [x, y] : Differences(a, b)) {
    const int sx = side(x), sy = side(y);
    if (sx != 0 && sx == -sy) return sx;
  }
  return 0;
}

// Words a joint's name may hold for each SMPL joint.
const std::vector<std::string>& Keywords(int64_t k) {
  static const std::array<std::vector<std::string>, body::kSmplNumJoints> kWords = [] {
    std::array<std::vector<std::string>, body::kSmplNumJoints> w;
    const std::vector<std::string> spine = {"spine", "abdomen", "waist", "back", "chest", "thorax", "torso"};
    w[body::kPelvis] = {"hip", "pelvis", "root"};
    for (int64_t s : {body::kSpine1, body::kSpine2, body::kSpine3}) w[s] = spine;
    w[body::kNeck] = {"neck"};
    w[body::kHead] = {"head", "face", "skull"};
    for (int side = 0; side < 2; ++side) {
      w[body::kLeftHip + side] = {"thigh", "upleg", "upperleg", "femur", "hip"};
      w[body::kLeftKnee + side] = {"knee", "shin", "calf", "leg", "tibia"};
      w[body::kLeftAnkle + side] = {"foot", "ankle"};
      w[body::kLeftFoot + side] = {"toe", "ball", "foot"};
      w[body::kLeftCollar + side] = {"clavicle", "collar", "shoulder"};
      w[body::kLeftShoulder + side] = {"arm", "humerus", "shldr", "shoulder"};
      w[body::kLeftElbow + side] = {"forearm", "lowerarm", "radius", "elbow", "ulna"};
      w[body::kLeftWrist + side] = {"hand", "wrist"};
      w[body::kLeftHand + side] = {"hand", "finger", "mid", "index", "palm", "knuckle"};
    }
    return w;
  }();
  return kWords[k];
}

std::optional<Mat3> SnappedRotation(const Mat3& rows) {
  Mat3 snapped = Mat3::Zero();
  for (int r = 0; r < 3; ++r) {
    Eigen::Index axis = 0;
    rows.row(r).cwiseAbs().maxCoeff(&axis);
    if (std::abs(rows(r, axis)) < std::cos(M_PI / 6)) return std::nullopt;  // more than 30 degrees off any axis
    snapped(r, axis) = rows(r, axis) > 0 ? 1.0 : -1.0;
  }
  if (!(snapped * snapped.transpose()).isApprox(Mat3::Identity()) || snapped.determinant() < 0) return std::nullopt;
  return snapped;
}

// Position channels on non-root joints that hold (within 5 %, at frame 0)
// the joints' OFFSETs again: added, they would double every bone.
bool RepeatsOffsets(const SkeletonMotion& m) {
  if (m.joint_translations.empty()) return false;
  int repeated = 0, measured = 0;
  for (int64_t j = 1; j < m.num_joints(); ++j) {
    const double length = m.offsets[j].norm();
    if (length <= 0) continue;
    ++measured;
    repeated += (m.joint_translations[j] - m.offsets[j]).norm() < 0.05 * length;
  }
  return measured > 0 && 2 * repeated > measured;
}

class Suggester {
 public:
  explicit Suggester(const SkeletonMotion& m) : m_(m), t_(BuildTree(m)) {}

  absl::StatusOr<JointMapSuggestion> Run() {
    if (m_.num_joints() < 2 || !(t_.reach[0] > 0)) {
      return absl::InvalidArgumentError(absl::StrCat(m_.source, ": the skeleton has no bones to read"));
    }
    MP_ASSIGN_OR_RETURN(const int64_t pelvis, FindPelvis());
    const int64_t spine_start = SpineStart(pelvis);
    MP_ASSIGN_OR_RETURN(const std::vector<int64_t> legs, FindLegs(pelvis, spine_start));
    MP_ASSIGN_OR_RETURN(const std::vector<int64_t> spine, FindSpine(spine_start));
    const int64_t chest = spine.back();
    const std::vector<int64_t> chest_branches = Branches(t_, chest);
    std::array<Limb, 2> leg = {ReadLimb(t_, legs[0]), ReadLimb(t_, legs[1])};
    std::array<Limb, 2> arm = {ReadLimb(t_, chest_branches[0]), ReadLimb(t_, chest_branches[1])};
    MP_RETURN_IF_ERROR(OrderSides(pelvis, chest, &leg, &arm));

    Place(body::kPelvis, pelvis);
    PlaceSpine(spine);
    for (int side = 0; side < 2; ++side) {
      PlaceLeg(leg[side], side);
      PlaceArm(arm[side], side);
    }
    if (chest_branches.size() >= 3) PlaceNeckAndHead(chest, chest_branches[2]);
    for (int64_t k = 0; k < body::kSmplNumJoints; ++k) {
      if (out_.joints[k]) continue;
      out_.unplaced.push_back(why_unplaced_[k].empty() ? absl::StrCat(body::SmplJointNames()[k], ": not found")
                                                       : why_unplaced_[k]);
    }    InferUnit(leg);
    return out_;
  }

 private:
  const std::string& Name(int64_t j) const { return m_.names[j]; }

  // The highest joint with two long branches: legs and spine meet there.
  absl::StatusOr<int64_t> FindPelvis() const {
    double best = 0.0;
    for (int64_t j = 0; j < m_.num_joints(); ++j) best = std::max(best, SecondBranch(t_, j));
    std::optional<int64_t> pelvis;
    for (int64_t j = 0; j < m_.num_joints(); ++j) {
      if (SecondBranch(t_, j) >= kLongBranchFraction * best && (!pelvis || t_.depth[j] < t_.depth[*pelvis])) pelvis = j;
    }
    if (!pelvis || best <= t_.tiny) {
      return absl::InvalidArgumentError(absl::StrCat(m_.source, ": no joint where legs and a spine branch off"));
    }
    return *pelvis;
  }

  // The spine: of the pelvis's long branches the one with the most joints
  // (two arms and a head against one or two legs; CMU's legs reach further
  // than its spine and arms, so reach cannot tell).
  int64_t SpineStart(int64_t pelvis) const {
    const std::vector<int64_t> branches = Branches(t_, pelvis);
    int64_t spine = branches[0];
    for (int64_t c : branches) {
      if (BranchReach(t_, c) >= kLongBranchFraction * BranchReach(t_, branches[0]) && t_.size[c] > t_.size[spine]) {
        spine = c;
      }
    }
    return spine;
  }

  // The pelvis's long branches other than the spine; a branch holding both
  // legs (CC3's Pelvis under its Hip) is followed down to where they part.
  absl::StatusOr<std::vector<int64_t>> FindLegs(int64_t pelvis, int64_t spine_start) const {
    int64_t at = pelvis;
    for (int level = 0; level < 4; ++level) {
      std::vector<int64_t> long_branches;
      const std::vector<int64_t> branches = Branches(t_, at);
      double longest = 0.0;
      for (int64_t c : branches) {
        if (c != spine_start) longest = std::max(longest, BranchReach(t_, c));
      }
      for (int64_t c : branches) {
        if (c != spine_start && BranchReach(t_, c) >= kLongBranchFraction * longest) long_branches.push_back(c);
      }
      if (long_branches.size() == 2) return long_branches;
      if (long_branches.size() != 1) break;
      at = long_branches[0];
    }
    return absl::InvalidArgumentError(
        absl::StrCat(m_.source, ": no pair of legs below the pelvis '", Name(pelvis), "'"));
  }

  // From the pelvis's longest branch to the chest, where the arms part.
  absl::StatusOr<std::vector<int64_t>> FindSpine(int64_t spine_start) const {
    std::vector<int64_t> spine;
    for (int64_t j = spine_start;; j = Branches(t_, j)[0]) {
      spine.push_back(j);
      const std::vector<int64_t> b = Branches(t_, j);
      if (b.size() >= 2 && BranchReach(t_, b[1]) >= kLongBranchFraction * BranchReach(t_, b[0])) return spine;
      if (b.empty()) break;
    }
    return absl::InvalidArgumentError(
        absl::StrCat(m_.source, ": no chest (a joint where two arms branch off) above '", Name(spine_start), "'"));
  }

  // Puts the left leg and arm first: by the names where they differ only in
  // a side word, else by the frame-0 pose.
  absl::Status OrderSides(int64_t pelvis, int64_t chest, std::array<Limb, 2>* leg, std::array<Limb, 2>* arm) {
    const Vec3 up = (t_.position[chest] - t_.position[pelvis]).normalized();
    Vec3 forward = Vec3::Zero();
    for (const Limb& l : *leg) {
      if (l.tip && l.end) forward += t_.position[*l.tip] - t_.position[*l.end];
    }
    forward -= forward.dot(up) * up;
    const Vec3 left = up.cross(forward.normalized());
    auto order = [&](std::array<Limb, 2>* limbs, int64_t centre) -> absl::Status {
      int by_names = 0;
      for (auto member : {&Limb::upper, &Limb::middle, &Limb::end}) {
        const auto& a = (*limbs)[0].*member;
        const auto& b = (*limbs)[1].*member;
        if (a && b && by_names == 0) by_names = SideFromNames(Name(*a), Name(*b));
      }
      int side = by_names;
      if (side == 0) {
        if (forward.norm() < t_.tiny) {
          return absl::InvalidArgumentError(
              absl::StrCat(m_.source, ": cannot tell left from right (the names do not say, the feet have no toes)"));
        }
        const int64_t a = (*limbs)[0].upper.value_or((*limbs)[0].path[0]);
        side = (t_.position[a] - t_.position[centre]).dot(left) >= 0 ? 1 : -1;
        out_.sides_from = "pose";
      } else if (out_.sides_from.empty()) {
        out_.sides_from = "names";
      }
      if (side < 0) std::swap((*limbs)[0], (*limbs)[1]);
      return absl::OkStatus();
    };
    MP_RETURN_IF_ERROR(order(leg, pelvis));
    MP_RETURN_IF_ERROR(order(arm, chest));
    if (forward.norm() > t_.tiny) {
      Mat3 rows;
      rows.row(0) = left.transpose();
      rows.row(1) = up.transpose();
      rows.row(2) = forward.normalized().transpose();
      if (std::optional<Mat3> snapped = SnappedRotation(rows)) out_.source_to_target = *snapped;
    }
    return absl::OkStatus();
  }

  void Place(int64_t smpl, std::optional<int64_t> joint) {
    if (!joint) return;
    const std::string lower = absl::AsciiStrToLower(Name(*joint));
    bool named = false;
    for (const std::string& word : Keywords(smpl)) named |= absl::StrContains(lower, word);
    out_.joints[smpl] = SuggestedJoint{Name(*joint), named ? kNameAndPlace : kPlaceOnly};
  }

  void PlaceSpine(const std::vector<int64_t>& spine) {
    Place(body::kSpine3, spine.back());
    if (spine.size() >= 2) Place(body::kSpine1, spine.front());
    if (spine.size() >= 3) Place(body::kSpine2, spine[(spine.size() - 1) / 2]);
    if (spine.size() < 3) why_unplaced_[body::kSpine2] = "spine2: no joint between spine1 and the chest";
    if (spine.size() < 2) why_unplaced_[body::kSpine1] = "spine1: no joint between the pelvis and the chest";
  }

  void PlaceLeg(const Limb& leg, int side) {
    Place(body::kLeftHip + side, leg.upper);
    Place(body::kLeftKnee + side, leg.middle);
    Place(body::kLeftAnkle + side, leg.end);
    Place(body::kLeftFoot + side, leg.tip);
  }

  void PlaceArm(const Limb& arm, int side) {
    Place(body::kLeftCollar + side, arm.base);
    Place(body::kLeftShoulder + side, arm.upper);
    Place(body::kLeftElbow + side, arm.middle);
    Place(body::kLeftWrist + side, arm.end);
    Place(body::kLeftHand + side, arm.tip);
  }

  // The neck: the branch's first joint away from the chest; the head: the
  // joint named so, else the next one along.
  void PlaceNeckAndHead(int64_t chest, int64_t start) {
    std::vector<int64_t> path = MainPath(t_, start);
    path.insert(path.begin(), chest);
    const std::optional<size_t> neck = NextDistinct(t_, path, 0);
    if (!neck) return;
    Place(body::kNeck, path[*neck]);
    for (size_t i = *neck + 1; i < path.size(); ++i) {
      const std::string lower = absl::AsciiStrToLower(Name(path[i]));
      if (absl::StrContains(lower, "head") || absl::StrContains(lower, "face") || absl::StrContains(lower, "skull")) {
        Place(body::kHead, path[i]);
        return;
      }
    }
    if (std::optional<size_t> head = NextDistinct(t_, path, *neck)) Place(body::kHead, path[*head]);
  }

  void InferUnit(const std::array<Limb, 2>& leg) {
    if (m_.metres_per_unit > 0) return;
    double total = 0.0;
    int sides = 0;
    for (const Limb& l : leg) {
      if (!l.upper || !l.middle || !l.end) continue;
      total += (t_.position[*l.middle] - t_.position[*l.upper]).norm() +
               (t_.position[*l.end] - t_.position[*l.middle]).norm();
      ++sides;
    }
    if (sides == 0) return;
    absl::StatusOr<double> unit = InferMetresPerUnit(total / sides, m_.source);
    if (unit.ok()) {
      out_.units_to_metres = *unit;
    } else {
      out_.unplaced.push_back(absl::StrCat("units_to_metres: ", unit.status().message()));
    }
  }

  const SkeletonMotion& m_;
  Tree t_;
  JointMapSuggestion out_;
  std::array<std::string, body::kSmplNumJoints> why_unplaced_;  // when more can be said than "not found"
};

}  // namespace

std::string JointMapSuggestion::ToJson(const std::string& rig) const {
  nlohmann::ordered_json j;
  j["rig"] = rig;
  if (units_to_metres) j["units_to_metres"] = *units_to_metres;
  if (!source_to_target.isIdentity()) {
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    for (int r = 0; r < 3; ++r) {
      rows.push_back({source_to_target(r, 0), source_to_target(r, 1), source_to_target(r, 2)});
    }
    j["source_to_target_axes"] = rows;
  }
  nlohmann::ordered_json mapped = nlohmann::ordered_json::object(), confidence = nlohmann::ordered_json::object();
  for (int64_t k = 0; k < body::kSmplNumJoints; ++k) {
    if (!joints[k]) continue;
    const std::string name(body::SmplJointNames()[k]);
    mapped[name] = joints[k]->source;
    confidence[name] = joints[k]->confidence;
  }
  if (ignore_joint_translations) j["joint_translation_channels"] = "ignore";
  j["joints"] = mapped;
  j["notes"] = {{"suggested_by", "motionprior-import --suggest-map (joint_map_suggestion.h)"},
                {"sides_from", sides_from},
                {"confidence", confidence},
                {"unplaced", unplaced}};
  return j.dump(2) + "\n";
}

absl::StatusOr<JointMapSuggestion> SuggestJointMap(const SkeletonMotion& motion) {
  MP_RETURN_IF_ERROR(ValidateSkeletonMotion(motion));
  if (motion.num_frames < 1) return absl::InvalidArgumentError(absl::StrCat(motion.source, ": no frames"));
  if (!RepeatsOffsets(motion)) return Suggester(motion).Run();
  SkeletonMotion stripped = motion;
  stripped.joint_translations.clear();
  MP_ASSIGN_OR_RETURN(JointMapSuggestion suggestion, Suggester(stripped).Run());
  suggestion.ignore_joint_translations = true;
  return suggestion;
}

}  // namespace motionprior::motion
