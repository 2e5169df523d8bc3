#include "core/motion/retarget.h"

#include <ATen/ATen.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <optional>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/body/smpl_skeleton.h"
#include "core/motion/foot_contacts.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::motion {
namespace {

constexpr int64_t kJ = body::kSmplNumJoints;
constexpr double kRadToDeg = 180.0 / M_PI;
// Bones shorter than this (metres) have no usable direction.
constexpr double kMinBoneLength = 1e-4;
// The child along each SMPL joint's main chain (-1: a leaf of the 24 joints).
constexpr std::array<int64_t, kJ> kPrimaryChild = {3,  4,  5,  6,  7,  8,  9,  10, 11, 12, -1, -1,
                                                   15, 16, 17, -1, 18, 19, 20, 21, 22, 23, -1, -1};
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Joints = std::array<Vec3, kJ>;

Mat3 ShortestRotation(const Vec3& from, const Vec3& to) {
  return Eigen::Quaterniond::FromTwoVectors(from, to).toRotationMatrix();
}

// Rotation taking `from` onto `to`; a bone pointing more than 150 degrees away
// is first turned half-way round about `flip_axis` (made perpendicular to it),
// which picks the twist a bone-local rig's bind pose has instead of an
// arbitrary one.
Mat3 CalibrationRotation(const Vec3& from, const Vec3& to, const Vec3& flip_axis) {
  const Vec3 a = from.normalized(), b = to.normalized();
  if (a.dot(b) > std::cos(150.0 / kRadToDeg)) return ShortestRotation(a, b);
  Vec3 axis = flip_axis - flip_axis.dot(a) * a;
  if (axis.norm() < 1e-6) axis = a.unitOrthogonal();
  const Mat3 flip = Eigen::AngleAxisd(M_PI, axis.normalized()).toRotationMatrix();
  return ShortestRotation(flip * a, b) * flip;
}

// Orthonormal frame whose first axis is `primary` and second lies in the plane
// of `primary` and `secondary`; false when they are (nearly) parallel.
bool FrameFromTwoVectors(const Vec3& primary, const Vec3& secondary, Mat3* frame) {
  const Vec3 e1 = primary.normalized();
  Vec3 e2 = secondary - secondary.dot(e1) * e1;
  if (e2.norm() < 1e-3 * secondary.norm() || e2.norm() < 1e-9) return false;
  e2.normalize();
  frame->col(0) = e1;
  frame->col(1) = e2;
  frame->col(2) = e1.cross(e2);
  return true;
}

double AngleDegrees(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)) * kRadToDeg; }

struct BonePair {
  int64_t from = 0, to = 0;
  bool structural = false;
};

}  // namespace

absl::Status RetargetOptions::Validate() const {
  if (num_betas < 0) return absl::InvalidArgumentError("RetargetOptions.num_betas must be >= 0");
  if (!(beta_regularization >= 0))
    return absl::InvalidArgumentError("RetargetOptions.beta_regularization must be >= 0");
  if (!(max_abs_beta > 0)) return absl::InvalidArgumentError("RetargetOptions.max_abs_beta must be > 0");
  if (!(fps >= 0) || !std::isfinite(fps)) return absl::InvalidArgumentError("RetargetOptions.fps must be >= 0");
  return absl::OkStatus();
}

void BoneError::Merge(const BoneError& other) {
  count += other.count;
  sum_degrees += other.sum_degrees;
  max_degrees = std::max(max_degrees, other.max_degrees);
}

double RetargetSummary::MeanDegrees() const {
  double sum = 0;
  int64_t count = 0;
  for (const BoneError& b : bones) {
    if (b.structural) continue;
    sum += b.sum_degrees;
    count += b.count;
  }
  return count > 0 ? sum / count : 0.0;
}

double RetargetSummary::MaxDegrees() const {
  double max = 0;
  for (const BoneError& b : bones) {
    if (!b.structural) max = std::max(max, b.max_degrees);
  }
  return max;
}

std::vector<std::string> RetargetSummary::UncheckedBones() const {
  std::vector<std::string> names;
  for (const BoneError& b : bones) {
    if (b.count == 0) names.push_back(b.name);
  }
  return names;
}

std::string RetargetSummary::BriefReport() const {
  std::string report = absl::StrFormat(
      "%s [%s]: %d frames at %.3f fps, %.5f m/unit%s, legs %.3f m -> %.3f m (displacement x%.3f), bone length rms "
      "%.1f mm; bone direction error mean %.3f deg, max %.3f deg",
      source, rig, frames, fps, metres_per_unit, unit_source.empty() ? "" : " (" + unit_source + ")", source_leg_length,
      target_leg_length, translation_scale, bone_length_rms * 1000, MeanDegrees(), MaxDegrees());
  if (floor_shift != 0.0) {
    absl::StrAppendFormat(&report, "; floor placed by the feet's contacts (moved %+.1f mm)", floor_shift * 1000);
  }
  if (const std::vector<std::string> unchecked = UncheckedBones(); !unchecked.empty()) {
    absl::StrAppend(&report, "; not checked (zero length in the source): ", absl::StrJoin(unchecked, ", "));
  }
  for (const std::string& warning : warnings) absl::StrAppend(&report, "; warning: ", warning);
  return report;
}

absl::StatusOr<double> InferMetresPerUnit(double leg_units, const std::string& source) {
  struct Unit {
    const char* name;
    double metres;
  };
  static constexpr Unit kUnits[] = {
      {"metres", 1.0}, {"centimetres", 0.01}, {"millimetres", 0.001}, {"inches", 0.0254}, {"feet", 0.3048}};
  const std::string ask = "set \"units_to_metres\" in the joint map";
  if (!(leg_units > 0) || !std::isfinite(leg_units)) {
    return absl::InvalidArgumentError(absl::StrCat(source, ": the legs measure ", leg_units, " units; ", ask));
  }
  std::vector<const Unit*> plausible;
  for (const Unit& unit : kUnits) {
    const double metres = leg_units * unit.metres;
    if (metres >= kMinPlausibleLegMetres && metres <= kMaxPlausibleLegMetres) plausible.push_back(&unit);
  }
  if (plausible.size() == 1) return plausible[0]->metres;
  if (plausible.empty()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "%s: the legs measure %.4g file units, which is no person's legs (%.1f-%.1f m) in metres, centimetres, "
        "millimetres, inches or feet; %s",
        source, leg_units, kMinPlausibleLegMetres, kMaxPlausibleLegMetres, ask));
  }
  std::string readings;
  for (const Unit* unit : plausible) {
    absl::StrAppend(&readings, readings.empty() ? "" : " or ",
                    absl::StrFormat("%.2f m in %s", leg_units * unit->metres, unit->name));
  }
  return absl::InvalidArgumentError(
      absl::StrFormat("%s: the legs measure %.4g file units: %s; %s", source, leg_units, readings, ask));
}

absl::StatusOr<RetargetTarget> RetargetTarget::FromBodyModel(const body::BodyModel& model) {
  return CatchTorchErrors("RetargetTarget::FromBodyModel", [&]() -> absl::StatusOr<RetargetTarget> {
    const auto& parents = model.data().parents;
    if (model.num_joints() < body::kSmplNumBodyJoints) {
      return absl::InvalidArgumentError(
          absl::StrCat(model.name(), ": has ", model.num_joints(), " joints; retargeting needs the SMPL tree (>= 22)"));
    }
    for (int64_t j = 0; j < body::kSmplNumBodyJoints; ++j) {
      if (parents[j] != body::SmplParents()[j]) {
        return absl::InvalidArgumentError(absl::StrCat(model.name(), ": joint ", j, " has parent ", parents[j],
                                                       ", the SMPL tree has ", body::SmplParents()[j]));
      }
    }
    RetargetTarget target;
    target.model_name = model.name();
    target.has_hands = model.num_joints() == kJ && parents[22] == 20 && parents[23] == 21;
    target.num_betas = model.num_betas();
    const at::Tensor betas = at::zeros({model.num_betas()}, at::kDouble);
    const at::Tensor shaped = model.ShapedVertices(betas).contiguous();
    const at::Tensor rest = model.RestJoints(shaped).contiguous();  // [J, 3]
    const at::Tensor heaviest = std::get<1>(model.data().weights.max(1)).to(at::kLong).contiguous();  // [V]
    for (int side = 0; side < 2; ++side) {
      const int64_t ankle = side == 0 ? body::kLeftAnkle : body::kRightAnkle;
      const int64_t toes = side == 0 ? body::kLeftFoot : body::kRightFoot;
      const double* a = rest.data_ptr<double>() + ankle * 3;
      for (int64_t v = 0; v < model.num_vertices(); ++v) {
        const int64_t j = heaviest.data_ptr<int64_t>()[v];
        if (j != ankle && j != toes) continue;
        const double* p = shaped.data_ptr<double>() + v * 3;
        target.foot_skin[side].emplace_back(p[0] - a[0], p[1] - a[1], p[2] - a[2]);
      }
    }
    const int64_t s = model.num_betas();
    at::Tensor dirs;  // [J, 3, S]
    if (s > 0) {
      const at::Tensor shapedirs = model.data().shapedirs.to(at::kDouble).reshape({model.num_vertices(), 3 * s});
      dirs = at::matmul(model.data().j_regressor.to(at::kDouble), shapedirs).reshape({-1, 3, s}).contiguous();
    }
    const int64_t used = std::min<int64_t>(kJ, model.num_joints());
    for (int64_t j = 0; j < kJ; ++j) {
      const int64_t src = j < used ? j : body::SmplParents()[j];  // SMPL-H: no 22/23.
      const double* r = rest.data_ptr<double>() + src * 3;
      target.rest_joints[j] = Vec3(r[0], r[1], r[2]);
      target.joint_shape_dirs[j] = Eigen::MatrixXd::Zero(3, s);
      for (int64_t a = 0; a < 3 && s > 0; ++a) {
        for (int64_t k = 0; k < s; ++k)
          target.joint_shape_dirs[j](a, k) = dirs.data_ptr<double>()[(src * 3 + a) * s + k];
      }
    }
    return target;
  });
}

std::array<Eigen::Vector3d, body::kSmplNumJoints> RetargetTarget::RestJoints(const Eigen::VectorXd& betas) const {
  Joints joints = rest_joints;
  const int64_t s = std::min<int64_t>(betas.size(), num_betas);
  if (s == 0) return joints;
  for (int64_t j = 0; j < kJ; ++j) joints[j] += joint_shape_dirs[j].leftCols(s) * betas.head(s);
  return joints;
}

namespace {

// The `count` names closest to `query` by edit distance (ignoring case),
// closest first: what a misspelled joint in a map most likely meant.
std::vector<std::string> NearestNames(const std::string& query, const std::vector<std::string>& names, size_t count) {
  const auto distance = [](const std::string& a, const std::string& b) {
    std::vector<size_t> row(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
      size_t diagonal = row[0];
      row[0] = i;
      for (size_t j = 1; j <= b.size(); ++j) {
        const size_t above = row[j];
        const bool same = absl::ascii_tolower(a[i - 1]) == absl::ascii_tolower(b[j - 1]);
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
        diagonal = above;
      }
    }
    return row[b.size()];
  };
  std::vector<std::pair<size_t, std::string>> scored;
  for (const std::string& name : names) scored.emplace_back(distance(query, name), name);
  std::stable_sort(scored.begin(), scored.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::string> nearest;
  for (size_t i = 0; i < scored.size() && i < count; ++i) nearest.push_back(scored[i].second);
  return nearest;
}

// The map resolved against one file: the source joint of each SMPL joint
// (-1: unmapped) and the effective child along its chain (the first mapped
// joint below it; -1 for unmapped joints and leaves).
struct ResolvedMap {
  std::array<int64_t, kJ> src;
  std::array<int64_t, kJ> child;
  // With both hips mapped the pelvis is solved from the hip line.
  bool hips_mapped() const { return src[body::kLeftHip] >= 0 && src[body::kRightHip] >= 0; }
};

absl::StatusOr<ResolvedMap> ResolveMap(const SkeletonMotion& m, const JointMap& map, const RetargetTarget& target) {
  ResolvedMap r;
  r.src.fill(-1);
  for (int64_t k = 0; k < kJ; ++k) {
    if (map.joints[k].empty()) continue;
    if ((k == 22 || k == 23) && !target.has_hands) continue;
    const std::optional<int64_t> j = m.FindJoint(map.joints[k]);
    if (!j) {
      return absl::InvalidArgumentError(absl::StrCat(map.source, ": joint '", map.joints[k], "' (mapped to SMPL '",
                                                     body::SmplJointNames()[k], "') is not in ", m.source,
                                                     "; nearest names there: ",
                                                     absl::StrJoin(NearestNames(map.joints[k], m.names, 3), ", ")));
    }
    r.src[k] = *j;
  }
  for (int64_t k = 0; k < kJ; ++k) {
    int64_t c = kPrimaryChild[k];
    while (c >= 0 && r.src[c] < 0) c = kPrimaryChild[c];
    r.child[k] = r.src[k] >= 0 ? c : -1;
  }
  return r;
}

// The source, in the target's axes and metres: the mapped joints' world pose
// every frame, and the zero pose (every local rotation identity, extra roots
// included), where all joint frames coincide, so position differences are
// bone vectors in each joint's own frame.
struct SourcePoses {
  std::vector<Joints> positions;                // [frames] mapped joints
  std::vector<std::array<Mat3, kJ>> rotations;  // [frames] mapped joints' world rotations
  std::vector<Vec3> zero_positions;             // every source joint, source axes and units
  Joints ref_positions;                         // zero-pose positions of the mapped joints
};

SourcePoses PoseSource(const SkeletonMotion& m, const ResolvedMap& r, int64_t trim, int64_t frames, const Mat3& axes,
                       double unit, RetargetTrace* trace) {
  SourcePoses out;
  out.positions.resize(frames);
  out.rotations.resize(frames);
  if (trace != nullptr) trace->source_joints.assign(frames, std::vector<Vec3>(m.num_joints()));
  SkeletonPose pose;
  for (int64_t f = 0; f < frames; ++f) {
    ComputePose(m, f + trim, &pose);
    if (trace != nullptr) {
      for (int64_t j = 0; j < m.num_joints(); ++j) trace->source_joints[f][j] = axes * pose.positions[j] * unit;
    }
    for (int64_t k = 0; k < kJ; ++k) {
      if (r.src[k] < 0) continue;
      out.positions[f][k] = axes * pose.positions[r.src[k]] * unit;
      out.rotations[f][k] = axes * pose.rotations[r.src[k]];
    }
  }
  std::vector<Mat3> zero_local(m.num_joints(), Mat3::Identity());
  ComputePoseWith(m, zero_local, Vec3::Zero(), &pose);
  out.zero_positions = pose.positions;
  for (int64_t k = 0; k < kJ; ++k) {
    if (r.src[k] >= 0) out.ref_positions[k] = axes * out.zero_positions[r.src[k]] * unit;
  }
  return out;
}

// The bones the shape fit and the quality report measure: the primary chains,
// then the structural offsets (pelvis to hips, spine to collars). With both
// hips mapped the pelvis's spine offset is as rigid as the hip offsets.
std::vector<BonePair> MappedBones(const ResolvedMap& r) {
  std::vector<BonePair> bones;
  for (int64_t k = 0; k < kJ; ++k) {
    if (r.child[k] >= 0) bones.push_back({k, r.child[k], false});
  }
  if (r.hips_mapped()) {
    for (BonePair& b : bones) b.structural |= b.from == body::kPelvis;
  }
  for (auto [from, to] : {std::pair<int64_t, int64_t>{0, 1}, {0, 2}, {9, 13}, {9, 14}}) {
    if (r.src[from] >= 0 && r.src[to] >= 0 && r.child[from] != to) bones.push_back({from, to, true});
  }
  return bones;
}

// Each bone's length averaged over the frames (metres).
std::vector<double> MeanBoneLengths(const std::vector<BonePair>& bones, const std::vector<Joints>& positions) {
  std::vector<double> length(bones.size(), 0.0);
  for (size_t b = 0; b < bones.size(); ++b) {
    for (const Joints& p : positions) length[b] += (p[bones[b].to] - p[bones[b].from]).norm();
    length[b] /= static_cast<double>(positions.size());
  }
  return length;
}

// Shape: `count` betas whose rest bones match `source_length` (Gauss-Newton
// on the bone lengths, four iterations, ridge-regularized and clamped).
Eigen::VectorXd FitBetas(const std::vector<BonePair>& bones, const std::vector<double>& source_length,
                         const RetargetTarget& target, const RetargetOptions& options, int64_t count) {
  Eigen::VectorXd betas = Eigen::VectorXd::Zero(count);
  if (!options.fit_betas || count == 0) return betas;
  for (int iteration = 0; iteration < 4; ++iteration) {
    const Joints joints = target.RestJoints(betas);
    Eigen::MatrixXd normal = options.beta_regularization * Eigen::MatrixXd::Identity(count, count);
    Eigen::VectorXd rhs = -options.beta_regularization * betas;
    for (size_t b = 0; b < bones.size(); ++b) {
      if (source_length[b] < kMinBoneLength) continue;
      const Vec3 v = joints[bones[b].to] - joints[bones[b].from];
      if (v.norm() < kMinBoneLength) continue;
      const Eigen::RowVectorXd row =
          v.normalized().transpose() * (target.joint_shape_dirs[bones[b].to].leftCols(count) -
                                        target.joint_shape_dirs[bones[b].from].leftCols(count));
      normal += row.transpose() * row;
      rhs -= row.transpose() * (v.norm() - source_length[b]);
    }
    betas += normal.ldlt().solve(rhs);
    betas = betas.cwiseMax(-options.max_abs_beta).cwiseMin(options.max_abs_beta);
  }
  return betas;
}

// RMS (metres) of the rest bones' lengths against the source's.
double BoneLengthRms(const std::vector<BonePair>& bones, const std::vector<double>& source_length,
                     const Joints& joints) {
  double sum = 0;
  int64_t n = 0;
  for (size_t b = 0; b < bones.size(); ++b) {
    if (source_length[b] < kMinBoneLength) continue;
    const double r = (joints[bones[b].to] - joints[bones[b].from]).norm() - source_length[b];
    sum += r * r;
    ++n;
  }
  return n > 0 ? std::sqrt(sum / n) : 0.0;
}

// Hip, knee and ankle of each leg (SMPL indices).
constexpr std::array<std::array<int64_t, 3>, 2> kLegChains = {{{1, 4, 7}, {2, 5, 8}}};

// The mapped legs' length (hip -> knee -> ankle, the mean of the mapped
// sides) in the file's own units at `frame`; 0 when no leg is mapped whole.
double LegLengthInFileUnits(const SkeletonMotion& m, const ResolvedMap& r, int64_t frame) {
  SkeletonPose pose;
  ComputePose(m, frame, &pose);
  double total = 0;
  int sides = 0;
  for (const auto& [hip, knee, ankle] : kLegChains) {
    if (r.src[hip] < 0 || r.src[knee] < 0 || r.src[ankle] < 0) continue;
    const auto& x = pose.positions;
    total += (x[r.src[knee]] - x[r.src[hip]]).norm() + (x[r.src[ankle]] - x[r.src[knee]]).norm();
    ++sides;
  }
  return sides > 0 ? total / sides : 0.0;
}

struct SourceUnit {
  double metres_per_unit = 0.0;
  std::string source;  // RetargetSummary::unit_source
};

// The joint map's unit, else the file's, else the one its legs imply.
absl::StatusOr<SourceUnit> ChooseUnit(const SkeletonMotion& m, const JointMap& map, const ResolvedMap& r,
                                      int64_t frame) {
  if (map.units_to_metres) return SourceUnit{*map.units_to_metres, "joint map"};
  if (m.metres_per_unit > 0) return SourceUnit{m.metres_per_unit, "file"};
  const double leg = LegLengthInFileUnits(m, r, frame);
  if (!(leg > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat(m.source,
                     ": the file does not say its unit, the joint map has no \"units_to_metres\", and without a mapped "
                     "hip, knee and ankle it cannot be inferred; set \"units_to_metres\" in the joint map"));
  }
  MP_ASSIGN_OR_RETURN(const double unit, InferMetresPerUnit(leg, m.source));
  return SourceUnit{unit, absl::StrFormat("inferred from the legs (%.4g units)", leg)};
}

// Leg lengths (hip -> knee -> ankle, the mean of the mapped sides) and the
// displacement scale they set.
struct LegScale {
  double source_leg = 0.0, target_leg = 0.0;
  double scale = 1.0;
};

LegScale MeasureLegs(const ResolvedMap& r, const std::vector<Joints>& positions, const Joints& rest,
                     const RetargetOptions& options) {
  LegScale legs;
  int sides = 0;
  for (const auto& [hip, knee, ankle] : kLegChains) {
    if (r.src[hip] < 0 || r.src[knee] < 0 || r.src[ankle] < 0) continue;
    double length = 0;
    for (const Joints& p : positions) length += (p[knee] - p[hip]).norm() + (p[ankle] - p[knee]).norm();
    legs.source_leg += length / static_cast<double>(positions.size());
    legs.target_leg += (rest[knee] - rest[hip]).norm() + (rest[ankle] - rest[knee]).norm();
    ++sides;
  }
  if (sides > 0) {
    legs.source_leg /= sides;
    legs.target_leg /= sides;
    if (options.scale_translation_by_legs && legs.source_leg > kMinBoneLength) {
      legs.scale = legs.target_leg / legs.source_leg;
    }
  }
  return legs;
}

// Calibration: pose the source in the target's T-pose, parents first. Each
// mapped joint turns its bone (seen through its parent's already corrected
// frame) onto the SMPL rest bone by the shortest rotation (or a half turn
// about flip_axis first, for bones pointing the other way), so a bone-local
// rig's bind frames are rebuilt the way they were made. The pelvis takes its
// frame from the hip line and the spine. Returns, per mapped SMPL joint, the
// rotation from its world frame in the reference to the source joint's frame.
std::array<Mat3, kJ> Calibrate(const SkeletonMotion& m, const ResolvedMap& r, const SourcePoses& source,
                               const Joints& rest, const Mat3& axes, double unit, const Vec3& flip_axis) {
  const Vec3 rest_hip_line = rest[body::kLeftHip] - rest[body::kRightHip];
  int64_t spine = -1;  // Highest mapped spine joint off the root (CMU's LowerBack sits on it).
  for (int64_t k : {body::kSpine3, body::kSpine2, body::kSpine1, body::kNeck}) {
    if (spine < 0 && r.src[k] >= 0 && (source.ref_positions[k] - source.ref_positions[0]).norm() > kMinBoneLength) {
      spine = k;
    }
  }
  std::vector<int64_t> smpl_of(m.num_joints(), -1);
  for (int64_t k = kJ - 1; k >= 0; --k) {
    if (r.src[k] >= 0) smpl_of[r.src[k]] = k;
  }
  std::vector<Mat3> reference(m.num_joints());  // world_from_joint in the T-pose reference (target axes).
  for (int64_t j = 0; j < m.num_joints(); ++j) {
    reference[j] = m.parents[j] < 0 ? axes : reference[m.parents[j]];
    const int64_t k = smpl_of[j];
    if (k < 0) continue;
    const auto bone = [&](int64_t from, int64_t to) {  // Zero-pose bone in j's frame, metres.
      return Vec3((source.zero_positions[r.src[to]] - source.zero_positions[r.src[from]]) * unit);
    };
    Mat3 rest_frame, source_frame;
    if (k == body::kPelvis && r.hips_mapped() && spine >= 0 &&
        FrameFromTwoVectors(rest_hip_line, rest[spine] - rest[0], &rest_frame) &&
        FrameFromTwoVectors(reference[j] * bone(body::kRightHip, body::kLeftHip),
                            reference[j] * bone(body::kPelvis, spine), &source_frame)) {
      reference[j] = rest_frame * source_frame.transpose() * reference[j];
    } else if (const int64_t c = r.child[k]; c >= 0) {
      const Vec3 t = rest[c] - rest[k], bone_in_reference = reference[j] * bone(k, c);
      if (t.norm() > kMinBoneLength && bone_in_reference.norm() > kMinBoneLength) {
        reference[j] = CalibrationRotation(bone_in_reference, t, flip_axis) * reference[j];
      }
    }
    // A leaf of SMPL's tree (the head) has no bone to align: it keeps its
    // parent's corrected frame, so in the reference pose it sits in line with
    // the neck and keeps the neck's pitch. (Taking its zero-pose frame as
    // upright instead pitched cmu_daz2's heads back; on the same takes in two
    // rigs the head's median difference fell from 11-47 to 7-33 degrees,
    // RealDataTest.SameTakeInTwoRigsAgrees.)
  }
  std::array<Mat3, kJ> calibration;
  for (int64_t k = 0; k < kJ; ++k) {
    if (r.src[k] >= 0) calibration[k] = reference[r.src[k]].transpose();
  }
  return calibration;
}

// Maps with left and right swapped import without a bone error (every bone
// still points where the source's does) but turn the body around: the legs
// or arms whose "left" lies on the body's right, averaged over the frames,
// with left = up x forward (up: pelvis to the highest mapped spine joint;
// forward: ankles to toes, so the feet must be mapped).
std::vector<std::string> SideWarnings(const ResolvedMap& r, const std::vector<Joints>& positions) {
  std::vector<std::string> warnings;
  int64_t top = -1;
  for (int64_t k : {body::kHead, body::kNeck, body::kSpine3, body::kSpine2, body::kSpine1}) {
    if (top < 0 && r.src[k] >= 0) top = k;
  }
  const bool feet = r.src[body::kLeftAnkle] >= 0 && r.src[body::kLeftFoot] >= 0 && r.src[body::kRightAnkle] >= 0 &&
                    r.src[body::kRightFoot] >= 0;
  if (top < 0 || r.src[body::kPelvis] < 0 || !feet) return warnings;
  struct Pair {
    int64_t left, right;
    const char* what;
  };
  for (const Pair& pair : {Pair{body::kLeftHip, body::kRightHip, "legs"},
                           Pair{body::kLeftShoulder, body::kRightShoulder, "arms"}}) {
    if (r.src[pair.left] < 0 || r.src[pair.right] < 0) continue;
    int swapped = 0;
    for (const Joints& p : positions) {
      const Vec3 up = (p[top] - p[body::kPelvis]).normalized();
      Vec3 forward = p[body::kLeftFoot] - p[body::kLeftAnkle] + p[body::kRightFoot] - p[body::kRightAnkle];
      forward -= forward.dot(up) * up;
      swapped += (p[pair.left] - p[pair.right]).dot(up.cross(forward)) < 0;
    }
    if (2 * swapped > static_cast<int>(positions.size())) {
      warnings.push_back(absl::StrFormat(
          "the map's left and right %s look swapped: its %s lies on the body's right in %d of %d frames (left = up "
          "x forward, forward from the ankles to the toes)",
          pair.what, body::SmplJointNames()[pair.left], swapped, positions.size()));
    }
  }
  return warnings;
}

// Calibration from a frame in which the performer stands in the T-pose (the
// map's tpose_frame): there the target's every world frame is the identity,
// so each mapped joint's calibration is the inverse of its source world
// rotation in that frame, twist included, whatever convention the rig's
// joint frames follow.
std::array<Mat3, kJ> CalibrateFromTPoseFrame(const SkeletonMotion& m, const ResolvedMap& r, const Mat3& axes,
                                             int64_t frame) {
  SkeletonPose pose;
  ComputePose(m, frame, &pose);
  std::array<Mat3, kJ> calibration;
  for (int64_t k = 0; k < kJ; ++k) {
    if (r.src[k] >= 0) calibration[k] = (axes * pose.rotations[r.src[k]]).transpose();
  }
  return calibration;
}

// One frame of the target: SMPL local rotations and the root displacement.
struct TargetFrame {
  std::array<Mat3, kJ> world, local;
  Vec3 gamma;
};

// Each mapped joint takes the calibrated source rotation, turned so its bone
// points where the source's does (the pelvis: so the hip line matches);
// unmapped joints follow their parent. Rigs put their root at different
// heights (CMU: the lower back, SMPL: near the hip line): the hip centre is
// anchored where the rig has both hips.
TargetFrame SolveFrame(const ResolvedMap& r, const Joints& p, const std::array<Mat3, kJ>& source_rotations,
                       const std::array<Mat3, kJ>& calibration, const Joints& rest, double scale) {
  const auto& smpl_parents = body::SmplParents();
  const Vec3 rest_hip_line = rest[body::kLeftHip] - rest[body::kRightHip];
  TargetFrame out;
  for (int64_t k = 0; k < kJ; ++k) {
    const int64_t parent = smpl_parents[k];
    const Mat3 parent_world = parent < 0 ? Mat3::Identity() : out.world[parent];
    if (r.src[k] < 0) {
      out.world[k] = parent_world;
    } else {
      const Mat3 r0 = source_rotations[k] * calibration[k];
      out.world[k] = r0;
      const int64_t c = r.child[k];
      const Vec3 hip_line = p[body::kLeftHip] - p[body::kRightHip];
      if (k == body::kPelvis && r.hips_mapped() && hip_line.norm() > kMinBoneLength &&
          rest_hip_line.norm() > kMinBoneLength) {
        out.world[k] = ShortestRotation(r0 * rest_hip_line, hip_line) * r0;
      } else if (c >= 0 && (p[c] - p[k]).norm() > kMinBoneLength && (rest[c] - rest[k]).norm() > kMinBoneLength) {
        out.world[k] = ShortestRotation(r0 * (rest[c] - rest[k]), p[c] - p[k]) * r0;
      }
    }
    out.local[k] = parent < 0 ? out.world[k] : Mat3(parent_world.transpose() * out.world[k]);
  }
  const Vec3 rest_hip_centre = 0.5 * (rest[body::kLeftHip] + rest[body::kRightHip]);
  out.gamma = r.hips_mapped() ? Vec3(scale * 0.5 * (p[body::kLeftHip] + p[body::kRightHip]) -
                                     out.world[0] * (rest_hip_centre - rest[0]) - rest[0])
                              : Vec3(scale * p[0] - rest[0]);
  return out;
}

// The modelled joints' local rotations as 6D (the first two columns), float.
void WriteSixD(const std::array<Mat3, kJ>& local, float* out) {
  const auto& modelled = body::ModelledJoints();
  for (int64_t i = 0; i < body::kNumModelledJoints; ++i) {
    const Mat3& r = local[modelled[i]];
    for (int a = 0; a < 3; ++a) {
      out[i * 6 + a] = static_cast<float>(r(a, 0));
      out[i * 6 + 3 + a] = static_cast<float>(r(a, 1));
    }
  }
}

// Quality: the target's joints by FK of the stored (float, Gram-Schmidt)
// rotations `six_d`, and each bone's direction error against the source's.
void AddBoneErrors(const float* six_d, const std::array<Mat3, kJ>& local, const Vec3& gamma, const Joints& rest,
                   const Joints& p, const std::vector<BonePair>& bones, std::vector<BoneError>* errors) {
  const auto& modelled = body::ModelledJoints();
  const auto& smpl_parents = body::SmplParents();
  std::array<Mat3, kJ> check_world;
  Joints x;
  for (int64_t k = 0; k < kJ; ++k) {
    Mat3 r = local[k];
    const auto it = std::find(modelled.begin(), modelled.end(), k);
    if (it == modelled.end()) {
      r = Mat3::Identity();
    } else {
      const float* six = &six_d[(it - modelled.begin()) * 6];
      const Vec3 c0 = Vec3(six[0], six[1], six[2]).normalized();
      Vec3 c1 = Vec3(six[3], six[4], six[5]);
      c1 = (c1 - c1.dot(c0) * c0).normalized();
      r.col(0) = c0;
      r.col(1) = c1;
      r.col(2) = c0.cross(c1);
    }
    const int64_t parent = smpl_parents[k];
    if (parent < 0) {
      check_world[k] = r;
      x[k] = rest[k] + gamma;
    } else {
      check_world[k] = check_world[parent] * r;
      x[k] = x[parent] + check_world[parent] * (rest[k] - rest[parent]);
    }
  }
  for (size_t b = 0; b < bones.size(); ++b) {
    const Vec3 source_dir = p[bones[b].to] - p[bones[b].from];
    if (source_dir.norm() < kMinBoneLength) continue;
    const double angle = AngleDegrees(x[bones[b].to] - x[bones[b].from], source_dir);
    BoneError& e = (*errors)[b];
    e.count += 1;
    e.sum_degrees += angle;
    e.max_degrees = std::max(e.max_degrees, angle);
  }
}

// The target's joint positions of a solved frame (forward kinematics of
// its world rotations on the rest skeleton).
Joints SolvedJoints(const TargetFrame& solved, const Joints& rest) {
  const auto& parents = body::SmplParents();
  Joints x;
  for (int64_t k = 0; k < kJ; ++k) {
    x[k] = parents[k] < 0 ? Vec3(rest[k] + solved.gamma)
                          : Vec3(x[parents[k]] + solved.world[parents[k]] * (rest[k] - rest[parents[k]]));
  }
  return x;
}

// How far above y = 0 the result's soles are when the source's feet are on
// the ground (metres): over every contact frame of both feet (detected on
// the source's toe joint where mapped, else its ankle), the lowest point of
// that foot's skin in the result, at its 10th percentile: a rigid foot
// rolling over heel and toes dips below the flat foot's level, and the floor
// is where the feet stop (measured on the shipped data: the median put a
// third more frames below the floor).
// nullopt without a mapped foot or a contact.
std::optional<double> FloorOffset(const ResolvedMap& r, const SourcePoses& source, const std::vector<Joints>& result,
                                  const std::vector<std::array<Mat3, kJ>>& result_world, const RetargetTarget& target,
                                  double fps) {
  std::vector<double> offsets;
  for (int side = 0; side < 2; ++side) {
    const int64_t foot = side == 0 ? body::kLeftFoot : body::kRightFoot;
    const int64_t ankle = side == 0 ? body::kLeftAnkle : body::kRightAnkle;
    const int64_t k = r.src[foot] >= 0 ? foot : (r.src[ankle] >= 0 ? ankle : -1);
    if (k < 0 || target.foot_skin[side].empty()) continue;
    std::vector<Vec3> track(source.positions.size());
    for (size_t f = 0; f < track.size(); ++f) track[f] = source.positions[f][k];
    const std::vector<bool> contact = FootContacts(track, fps);
    for (size_t f = 0; f < track.size(); ++f) {
      if (!contact[f]) continue;
      // The skin follows the ankle (the toes are not modelled), shaped by
      // beta only through the ankle's place: millimetres.
      const Eigen::RowVector3d height_of = result_world[f][ankle].row(1);  // (R v).y
      double lowest = 1e30;
      for (const Vec3& v : target.foot_skin[side]) lowest = std::min(lowest, height_of.dot(v));
      offsets.push_back(result[f][ankle].y() + lowest);
    }
  }
  if (offsets.empty()) return std::nullopt;
  std::nth_element(offsets.begin(), offsets.begin() + offsets.size() / 10, offsets.end());
  return offsets[offsets.size() / 10];
}

}  // namespace

absl::StatusOr<BodyMotion> Retarget(const SkeletonMotion& input, const JointMap& map, const RetargetTarget& target,
                                    const RetargetOptions& options, RetargetSummary* summary, RetargetTrace* trace) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(ValidateSkeletonMotion(input));
  // Rigs whose non-root position channels only repeat the OFFSETs (ReActIdle)
  // would get every bone twice as long if the channels were added.
  const bool strip = map.ignore_joint_translations && !input.joint_translations.empty();
  SkeletonMotion stripped;
  if (strip) {
    stripped = input;
    stripped.joint_translations.clear();
  }
  const SkeletonMotion& m = strip ? stripped : input;

  MP_ASSIGN_OR_RETURN(const ResolvedMap resolved, ResolveMap(m, map, target));
  const int64_t trim = options.trim_start_frames >= 0 ? options.trim_start_frames : map.trim_start_frames;
  const int64_t frames = m.num_frames - trim;
  if (frames < 2) {
    return absl::InvalidArgumentError(
        absl::StrCat(m.source, ": ", m.num_frames, " frames, ", trim, " trimmed: fewer than 2 left"));
  }
  MP_ASSIGN_OR_RETURN(const SourceUnit source_unit, ChooseUnit(m, map, resolved, trim));
  const double unit = source_unit.metres_per_unit;
  const double fps = options.fps > 0 ? options.fps : m.fps;
  const Mat3 axes = map.source_to_target;

  // 1. The source's pose; 2. its bones; 3. the shape fitted to them and the
  // displacement scale from the legs; 4. the calibration; 5. every frame.
  const SourcePoses source = PoseSource(m, resolved, trim, frames, axes, unit, trace);
  const std::vector<BonePair> bones = MappedBones(resolved);
  const std::vector<double> source_length = MeanBoneLengths(bones, source.positions);
  const int64_t s = std::min<int64_t>(options.num_betas, target.num_betas);
  const Eigen::VectorXd betas = FitBetas(bones, source_length, target, options, s);
  const Joints rest = target.RestJoints(betas);
  const LegScale legs = MeasureLegs(resolved, source.positions, rest, options);
  if (map.tpose_frame && *map.tpose_frame >= m.num_frames) {
    return absl::InvalidArgumentError(absl::StrCat(m.source, ": the joint map's \"tpose_frame\" ", *map.tpose_frame,
                                                   " is past the file's ", m.num_frames, " frames (", map.source, ")"));
  }
  const std::array<Mat3, kJ> calibration = map.tpose_frame
                                               ? CalibrateFromTPoseFrame(m, resolved, axes, *map.tpose_frame)
                                               : Calibrate(m, resolved, source, rest, axes, unit, map.flip_axis);

  std::vector<float> rot6d(frames * body::kNumModelledJoints * 6);
  std::vector<float> translation(frames * 3), timestamps(frames);
  std::vector<BoneError> errors(bones.size());
  std::vector<Joints> result_joints(options.place_on_floor ? frames : 0);
  std::vector<std::array<Mat3, kJ>> result_world(options.place_on_floor ? frames : 0);
  for (size_t b = 0; b < bones.size(); ++b) {
    errors[b].name = absl::StrCat(body::SmplJointNames()[bones[b].from], "->", body::SmplJointNames()[bones[b].to]);
    errors[b].structural = bones[b].structural;
  }
  for (int64_t f = 0; f < frames; ++f) {
    const Joints& p = source.positions[f];
    const TargetFrame solved = SolveFrame(resolved, p, source.rotations[f], calibration, rest, legs.scale);
    float* six_d = &rot6d[f * body::kNumModelledJoints * 6];
    WriteSixD(solved.local, six_d);
    for (int a = 0; a < 3; ++a) translation[f * 3 + a] = static_cast<float>(solved.gamma[a]);
    timestamps[f] = static_cast<float>(f / fps);
    AddBoneErrors(six_d, solved.local, solved.gamma, rest, p, bones, &errors);
    if (options.place_on_floor) {
      result_joints[f] = SolvedJoints(solved, rest);
      result_world[f] = solved.world;
    }
  }
  double floor_shift = 0.0;
  if (options.place_on_floor) {
    if (const std::optional<double> offset =
            FloorOffset(resolved, source, result_joints, result_world, target, fps)) {
      floor_shift = -*offset;
      for (int64_t f = 0; f < frames; ++f) translation[f * 3 + 1] += static_cast<float>(floor_shift);
    }
  }

  if (summary != nullptr) {
    summary->source = m.source;
    summary->rig = map.rig;
    summary->frames = frames;
    summary->fps = fps;
    summary->metres_per_unit = unit;
    summary->unit_source = source_unit.source;
    summary->translation_scale = legs.scale;
    summary->source_leg_length = legs.source_leg;
    summary->target_leg_length = legs.target_leg;
    summary->bone_length_rms = BoneLengthRms(bones, source_length, rest);
    summary->floor_shift = floor_shift;
    summary->betas.assign(betas.data(), betas.data() + betas.size());
    summary->bones = errors;
    summary->warnings = SideWarnings(resolved, source.positions);
    if (legs.source_leg > 0 && (legs.source_leg < kMinPlausibleLegMetres || legs.source_leg > kMaxPlausibleLegMetres)) {
      summary->warnings.push_back(absl::StrFormat(
          "the legs measure %.3f m (hip-knee-ankle), outside a person's %.1f-%.1f m: check the unit (%.5g m/unit, "
          "from the %s) and the map's hip, knee and ankle joints",
          legs.source_leg, kMinPlausibleLegMetres, kMaxPlausibleLegMetres, unit, source_unit.source));
    }
  }
  if (trace != nullptr) {
    trace->source_of = resolved.src;
    trace->source_parents = m.parents;
    trace->positions = source.positions;
    trace->rotations = source.rotations;
    trace->fps = fps;
    trace->translation_scale = legs.scale;
  }
  return CatchTorchErrors("Retarget", [&]() -> absl::StatusOr<BodyMotion> {
    BodyMotion motion;
    std::vector<float> beta_values(betas.data(), betas.data() + betas.size());
    motion.betas = at::tensor(beta_values, at::kFloat).reshape({s});
    motion.rotations = at::from_blob(rot6d.data(), {frames, body::kNumModelledJoints, 6}, at::kFloat).clone();
    motion.translation = at::from_blob(translation.data(), {frames, 3}, at::kFloat).clone();
    motion.timestamps = at::from_blob(timestamps.data(), {frames}, at::kFloat).clone();
    motion.fps = fps;
    motion.name = m.source;
    MP_RETURN_IF_ERROR(ValidateBodyMotion(motion));
    return motion;
  });
}

}  // namespace motionprior::motion
