#include "core/motion/retarget_quality.h"

#include <ATen/ATen.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/body/smpl_skeleton.h"
#include "core/motion/foot_contacts.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::motion {
namespace {

constexpr int64_t kJ = body::kSmplNumJoints;
constexpr double kRadToDeg = 180.0 / M_PI;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Each joint's largest plausible angle from the rest (T-) pose, degrees; 0:
// unbounded here (the pelvis turns freely; shoulders and elbows carry the
// arm's twist, so only the elbow's hinge is checked). Generous on purpose:
// the check is for poses no body takes, not for athletic ones.
constexpr std::array<double, kJ> kMaxDegreesFromRest = {
    0,    // pelvis
    140,  // left_hip
    140,  // right_hip
    70,   // spine1
    165,  // left_knee
    165,  // right_knee
    60,   // spine2
    90,   // left_ankle
    90,   // right_ankle
    60,   // spine3
    0,    // left_foot (not modelled)
    0,    // right_foot
    75,   // neck
    60,   // left_collar
    60,   // right_collar
    75,   // head
    0,    // left_shoulder
    0,    // right_shoulder
    0,    // left_elbow (hinge below)
    0,    // right_elbow
    110,  // left_wrist
    110,  // right_wrist
    0,    // left_hand (not modelled)
    0,    // right_hand
};

// Knees and elbows bend one way about one axis of their rest frame: knees
// about +X (the shin swings back), the left elbow about -Y and the right
// about +Y (the forearm swings forward from the T-pose). Bent the other way
// by more than this is hyperextension.
constexpr double kHyperextensionDegrees = 15.0;
struct Hinge {
  int64_t joint;
  int axis;            // 0 = X, 1 = Y
  double flexion_sign;
};
constexpr std::array<Hinge, 4> kHinges = {{{body::kLeftKnee, 0, 1.0},
                                          {body::kRightKnee, 0, 1.0},
                                          {body::kLeftElbow, 1, -1.0},
                                          {body::kRightElbow, 1, 1.0}}};

// The angle about `axis` of the rotation about it nearest to r, degrees.
double HingeDegrees(const Mat3& r, int axis) {
  const int a = (axis + 1) % 3, b = (axis + 2) % 3;
  return std::atan2(r(b, a) - r(a, b), r(a, a) + r(b, b)) * kRadToDeg;
}

double AngleDegrees(const Mat3& r) {
  return std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0)) * kRadToDeg;
}

// The source's rotation of SMPL joint k in its nearest mapped ancestor's
// frame: what the result's local rotation of k follows.
Mat3 SourceLocal(const RetargetTrace& trace, int64_t frame, int64_t k) {
  const auto& parents = body::SmplParents();
  int64_t a = parents[k];
  while (a >= 0 && !trace.mapped(a)) a = parents[a];
  const Mat3& g = trace.rotations[frame][k];
  return a < 0 ? g : Mat3(trace.rotations[frame][a].transpose() * g);
}

struct ResultPoses {
  std::vector<std::array<Mat3, kJ>> local;  // [T]
  std::vector<std::array<Vec3, kJ>> joints; // [T]
  std::vector<double> lowest;               // [T] lowest vertex height
};

absl::StatusOr<ResultPoses> PoseResult(const BodyMotion& result, const body::BodyModel& model) {
  return CatchTorchErrors("AssessRetargetQuality", [&]() -> absl::StatusOr<ResultPoses> {
    const int64_t frames = result.num_frames();
    ResultPoses out;
    out.local.resize(frames);
    out.joints.resize(frames);
    out.lowest.resize(frames);
    const at::Tensor local = ModelledToSmplRotations(result.rotations).to(at::kDouble).contiguous();  // [T, 24, 3, 3]
    const double* r = local.data_ptr<double>();
    for (int64_t f = 0; f < frames; ++f) {
      for (int64_t k = 0; k < kJ; ++k) {
        out.local[f][k] = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r + (f * kJ + k) * 9);
      }
    }
    // Skinned in chunks: a long clip's vertices at once would take gigabytes.
    constexpr int64_t kChunk = 128;
    const at::Tensor betas = result.betas.unsqueeze(0);
    for (int64_t start = 0; start < frames; start += kChunk) {
      const int64_t n = std::min(kChunk, frames - start);
      MP_ASSIGN_OR_RETURN(body::PosedBody posed,
                          model.Pose(betas, local.narrow(0, start, n).to(at::kFloat).unsqueeze(0),
                                     result.translation.narrow(0, start, n).unsqueeze(0)));
      const at::Tensor lowest = std::get<0>(posed.vertices[0].select(-1, 1).min(-1)).to(at::kDouble).contiguous();
      const at::Tensor joints = posed.joints[0].narrow(1, 0, kJ).to(at::kDouble).contiguous();
      const double* j = joints.data_ptr<double>();
      std::copy(lowest.data_ptr<double>(), lowest.data_ptr<double>() + n, out.lowest.begin() + start);
      for (int64_t i = 0; i < n; ++i) {
        for (int64_t k = 0; k < kJ; ++k) out.joints[start + i][k] = Vec3(j[(i * kJ + k) * 3], j[(i * kJ + k) * 3 + 1],
                                                                         j[(i * kJ + k) * 3 + 2]);
      }
    }
    return out;
  });
}

void AssessFeet(const RetargetTrace& trace, const ResultPoses& result, const RetargetQualityOptions& options,
                RetargetQuality* q) {
  const size_t frames = trace.positions.size();
  std::vector<bool> any_contact(frames, false);
  double source_speed = 0.0, result_speed = 0.0;
  for (auto [foot, ankle] : {std::pair<int64_t, int64_t>{body::kLeftFoot, body::kLeftAnkle},
                             {body::kRightFoot, body::kRightAnkle}}) {
    const int64_t k = trace.mapped(foot) ? foot : (trace.mapped(ankle) ? ankle : -1);
    if (k < 0) continue;
    std::vector<Vec3> source(frames), target(frames);
    for (size_t f = 0; f < frames; ++f) {
      source[f] = trace.positions[f][k];
      target[f] = result.joints[f][k];
    }
    const std::vector<bool> contact = FootContacts(source, trace.fps, options.contacts);
    const std::vector<double> source_v = HorizontalSpeed(source, trace.fps);
    const std::vector<double> target_v = HorizontalSpeed(target, trace.fps);
    for (size_t f = 0; f < frames; ++f) {
      if (!contact[f]) continue;
      any_contact[f] = true;
      q->contact_foot_frames += 1;
      source_speed += source_v[f] * trace.translation_scale;
      result_speed += target_v[f];
    }
  }
  if (q->contact_foot_frames > 0) {
    q->source_contact_speed = source_speed / static_cast<double>(q->contact_foot_frames);
    q->result_contact_speed = result_speed / static_cast<double>(q->contact_foot_frames);
  }
  int64_t contact_frames = 0;
  for (size_t f = 0; f < frames; ++f) {
    const double height = result.lowest[f];
    if (height < -options.penetration_tolerance) q->penetration_frames += 1;
    q->max_penetration = std::max(q->max_penetration, -height);
    if (any_contact[f]) {
      q->contact_sole_height += height;
      contact_frames += 1;
    }
  }
  if (contact_frames > 0) q->contact_sole_height /= static_cast<double>(contact_frames);
}

void AssessLimits(const ResultPoses& result, RetargetQuality* q) {
  const auto note = [&](int64_t joint, const std::string& what, int64_t f, double degrees) {
    auto it = std::find_if(q->limits.begin(), q->limits.end(),
                           [&](const JointLimitViolation& v) { return v.joint == joint && v.what == what; });
    if (it == q->limits.end()) {
      q->limits.push_back({joint, what, 0, f, 0.0});
      it = q->limits.end() - 1;
    }
    it->frames += 1;
    it->worst_degrees = std::max(it->worst_degrees, degrees);
  };
  for (size_t f = 0; f < result.local.size(); ++f) {
    for (int64_t k = 0; k < kJ; ++k) {
      if (kMaxDegreesFromRest[k] <= 0) continue;
      const double angle = AngleDegrees(result.local[f][k]);
      if (angle > kMaxDegreesFromRest[k]) {
        note(k, absl::StrFormat("beyond %.0f°", kMaxDegreesFromRest[k]), static_cast<int64_t>(f), angle);
      }
    }
    for (const Hinge& h : kHinges) {
      const double backwards = -h.flexion_sign * HingeDegrees(result.local[f][h.joint], h.axis);
      if (backwards > kHyperextensionDegrees) note(h.joint, "hyperextended", static_cast<int64_t>(f), backwards);
    }
  }
}

void AssessJumps(const RetargetTrace& trace, const ResultPoses& result, const RetargetQualityOptions& options,
                 RetargetQuality* q) {
  const double per_30th = trace.fps / 30.0;
  for (size_t f = 0; f + 1 < result.local.size(); ++f) {
    for (int64_t k : body::ModelledJoints()) {
      if (!trace.mapped(k)) continue;
      const double degrees = AngleDegrees(result.local[f][k].transpose() * result.local[f + 1][k]) * per_30th;
      if (degrees <= options.jump_degrees) continue;
      const double source = AngleDegrees(SourceLocal(trace, f, k).transpose() * SourceLocal(trace, f + 1, k)) *
                            per_30th;
      const bool in_source = source > 0.5 * options.jump_degrees;
      q->jump_count += 1;
      q->jumps_in_source += in_source ? 1 : 0;
      if (static_cast<int64_t>(q->jumps.size()) < options.max_listed_jumps) {
        q->jumps.push_back({static_cast<int64_t>(f), k, degrees, in_source});
      }
    }
  }
}

}  // namespace

absl::Status RetargetQualityOptions::Validate() const {
  if (!(contacts.height > 0) || !(contacts.speed > 0) || !(penetration_tolerance >= 0) || !(jump_degrees > 0) ||
      jump_degrees > 180 || max_listed_jumps < 0) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "RetargetQualityOptions: contacts.height %g and contacts.speed %g must be > 0, penetration_tolerance %g >= "
        "0, jump_degrees %g in (0, 180], max_listed_jumps %d >= 0",
        contacts.height, contacts.speed, penetration_tolerance, jump_degrees, max_listed_jumps));
  }
  return absl::OkStatus();
}

absl::StatusOr<RetargetQuality> AssessRetargetQuality(const RetargetTrace& trace, const BodyMotion& result,
                                                      const body::BodyModel& model,
                                                      const RetargetQualityOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(ValidateBodyMotion(result));
  const int64_t frames = result.num_frames();
  if (static_cast<int64_t>(trace.positions.size()) != frames ||
      static_cast<int64_t>(trace.rotations.size()) != frames || !(trace.fps > 0)) {
    return absl::InvalidArgumentError(absl::StrCat("AssessRetargetQuality: the trace has ", trace.positions.size(),
                                                   " frames at ", trace.fps, " fps, the result ", frames,
                                                   ": not from the same Retarget call"));
  }
  MP_ASSIGN_OR_RETURN(const ResultPoses poses, PoseResult(result, model));
  RetargetQuality q;
  q.frames = frames;
  q.fps = trace.fps;
  q.jump_degrees = options.jump_degrees;
  AssessFeet(trace, poses, options, &q);
  AssessLimits(poses, &q);
  AssessJumps(trace, poses, options, &q);
  return q;
}

std::string RetargetQuality::Report() const {
  const auto& names = body::SmplJointNames();
  std::string out;
  if (contact_foot_frames == 0) {
    absl::StrAppend(&out, "feet: no foot contact found in the source (no mapped feet, or never still near its lowest)");
  } else {
    absl::StrAppendFormat(&out,
                          "feet: %d foot-frames in contact in the source; their speed %.3f m/s in the source "
                          "(scaled), %.3f in the result%s; the result's sole %+.1f mm from the floor then",
                          contact_foot_frames, source_contact_speed, result_contact_speed,
                          result_contact_speed > source_contact_speed + 0.05 ? " (skating)" : "",
                          contact_sole_height * 1000.0);
  }
  absl::StrAppendFormat(&out, "\nfloor: %d of %d frames below it%s", penetration_frames, frames,
                        penetration_frames > 0 ? absl::StrFormat(" (deepest %.1f mm)", max_penetration * 1000.0) : "");
  if (limits.empty()) {
    absl::StrAppend(&out, "\njoint limits: none exceeded");
  } else {
    absl::StrAppend(&out, "\njoint limits:");
    for (const JointLimitViolation& v : limits) {
      absl::StrAppendFormat(&out, "\n  %s %s in %d frames (from frame %d; worst %.0f°)", names[v.joint], v.what,
                            v.frames, v.first_frame, v.worst_degrees);
    }
  }
  absl::StrAppendFormat(&out, "\nrotation jumps (> %.0f° in 1/30 s): %d", jump_degrees, jump_count);
  if (jump_count > 0) {
    absl::StrAppendFormat(&out, " (%d in the source, %d made by the retargeting)", jumps_in_source,
                          jump_count - jumps_in_source);
    constexpr size_t kListed = 5;
    for (size_t i = 0; i < jumps.size() && i < kListed; ++i) {
      absl::StrAppendFormat(&out, "\n  frame %d %s %.0f° %s", jumps[i].frame, names[jumps[i].joint],
                            jumps[i].degrees_per_30th, jumps[i].in_source ? "(source)" : "(retargeting)");
    }
    if (jump_count > static_cast<int64_t>(kListed)) absl::StrAppend(&out, "\n  ...");
  }
  return out;
}

}  // namespace motionprior::motion
