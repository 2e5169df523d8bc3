#include "core/train/realism.h"

#include <ATen/ATen.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"

namespace motionprior::train {
namespace {

constexpr int64_t kJoints = body::kSmplNumBodyJoints;

// A motion checked and as contiguous double [T, 22, 3], with a pointer to its
// data: p(t, j)[c].
class JointFrames {
 public:
  explicit JointFrames(at::Tensor joints) : data_(std::move(joints)), p_(data_.data_ptr<double>()) {}
  int64_t frames() const { return data_.size(0); }
  const double* operator()(int64_t t, int64_t j) const { return p_ + (t * kJoints + j) * 3; }

 private:
  at::Tensor data_;
  const double* p_;
};

// `what` names the motion in errors, e.g. "motion 3".
absl::StatusOr<JointFrames> CheckedFrames(const at::Tensor& joints, const std::string& what, int64_t min_frames) {
  if (!joints.defined()) return absl::InvalidArgumentError(absl::StrCat(what, ": undefined tensor"));
  if (joints.dim() != 3 || joints.size(1) != kJoints || joints.size(2) != 3) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": expected joint positions [T, 22, 3], got [", absl::StrJoin(joints.sizes(), ", "), "]"));
  }
  if (!at::isFloatingType(joints.scalar_type())) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": joint positions must be floating point"));
  }
  if (joints.size(0) < min_frames) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": needs at least ", min_frames, " frames, has ", joints.size(0)));
  }
  at::Tensor data = joints.detach().to(at::kCPU, at::kDouble).contiguous();
  if (!at::isfinite(data).all().item<bool>()) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": joint positions contain NaN or infinite values"));
  }
  return JointFrames(std::move(data));
}

std::string MotionName(size_t i) { return absl::StrCat("motion ", i); }

absl::Status CheckSet(const std::vector<at::Tensor>& motions, size_t min_count, const char* what) {
  if (motions.size() < min_count) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": needs at least ", min_count, " motions, has ", motions.size()));
  }
  return absl::OkStatus();
}

double Norm3(const double* a, const double* b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

double AccelerationMagnitude(const JointFrames& p, int64_t t, int64_t j, double fps) {
  const double *a = p(t - 1, j), *b = p(t, j), *c = p(t + 1, j);
  double s = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = (c[k] - 2 * b[k] + a[k]) * fps * fps;
    s += d * d;
  }
  return std::sqrt(s);
}

double FacingAngleAt(const JointFrames& p, int64_t t) {
  const double* l = p(t, body::kLeftHip);
  const double* r = p(t, body::kRightHip);
  // (l - r) x Y = (-a_z, 0, a_x); facing (sin h, 0, cos h).
  return std::atan2(-(l[2] - r[2]), l[0] - r[0]);
}

// Running mean and (population) standard deviation, by Welford's update:
// sum-of-squares minus squared mean loses the digits of a nearly constant
// series, and the square root magnifies what is left.
struct Moments {
  double mean = 0, m2 = 0;
  int64_t n = 0;
  void Add(double v) {
    ++n;
    const double delta = v - mean;
    mean += delta / n;
    m2 += delta * (v - mean);
  }
  double Mean() const { return mean; }
  double Std() const { return n > 1 ? std::sqrt(std::max(0.0, m2 / n)) : 0.0; }
};

struct JointGroup {
  const char* name;
  std::vector<int64_t> joints;
};

const std::vector<JointGroup>& FeatureGroups() {
  static const auto* groups = new std::vector<JointGroup>{
      {"pelvis", {body::kPelvis}},
      {"head", {body::kHead}},
      {"wrists", {body::kLeftWrist, body::kRightWrist}},
      {"elbows", {body::kLeftElbow, body::kRightElbow}},
      {"knees", {body::kLeftKnee, body::kRightKnee}},
      {"ankles", {body::kLeftAnkle, body::kRightAnkle}},
      {"feet", {body::kLeftFoot, body::kRightFoot}},
  };
  return *groups;
}

// Features of one checked motion, in MotionFeatureNames order.
std::vector<double> FeaturesOf(const JointFrames& p, const RealismOptions& options) {
  const int64_t T = p.frames();
  const double fps = options.fps;
  std::vector<double> f;
  for (const JointGroup& group : FeatureGroups()) {
    Moments speed, acceleration;
    for (int64_t j : group.joints) {
      for (int64_t t = 0; t + 1 < T; ++t) speed.Add(Norm3(p(t + 1, j), p(t, j)) * fps);
      for (int64_t t = 1; t + 1 < T; ++t) acceleration.Add(AccelerationMagnitude(p, t, j, fps));
    }
    f.push_back(speed.Mean());
    f.push_back(speed.Std());
    f.push_back(acceleration.Mean());
  }
  Moments head, wrists, hands, ankles, pelvis_height, reach, lean, legs;
  for (int64_t t = 0; t < T; ++t) {
    const double* pelvis = p(t, body::kPelvis);
    head.Add(p(t, body::kHead)[1] - pelvis[1]);
    for (int64_t w : {body::kLeftWrist, body::kRightWrist}) {
      wrists.Add(p(t, w)[1] - pelvis[1]);
      reach.Add(std::hypot(p(t, w)[0] - pelvis[0], p(t, w)[2] - pelvis[2]));
    }
    hands.Add(Norm3(p(t, body::kLeftWrist), p(t, body::kRightWrist)));
    ankles.Add(Norm3(p(t, body::kLeftAnkle), p(t, body::kRightAnkle)));
    double lowest = std::numeric_limits<double>::infinity();
    for (int64_t j : options.foot_joints) lowest = std::min(lowest, p(t, j)[1]);
    pelvis_height.Add(pelvis[1] - lowest);
    const double* neck = p(t, body::kNeck);
    lean.Add(std::acos(std::clamp((neck[1] - pelvis[1]) / std::max(Norm3(neck, pelvis), 1e-9), -1.0, 1.0)));
    legs.Add(Norm3(p(t, body::kLeftHip), p(t, body::kLeftAnkle)));
    legs.Add(Norm3(p(t, body::kRightHip), p(t, body::kRightAnkle)));
  }
  for (double v : {head.Mean(), head.Std(), wrists.Mean(), wrists.Std(), hands.Mean(), ankles.Mean(), ankles.Std(),
                   pelvis_height.Mean(), pelvis_height.Std(), reach.Mean(), lean.Mean(), legs.Mean()}) {
    f.push_back(v);
  }
  Moments root_speed, turning;
  for (int64_t t = 0; t + 1 < T; ++t) {
    const double *a = p(t, body::kPelvis), *b = p(t + 1, body::kPelvis);
    root_speed.Add(std::hypot(b[0] - a[0], b[2] - a[2]) * fps);
    double turn = FacingAngleAt(p, t + 1) - FacingAngleAt(p, t);
    turn = std::remainder(turn, 2 * M_PI);  // (-pi, pi]
    turning.Add(std::abs(turn) * fps);
  }
  f.push_back(root_speed.Mean());
  f.push_back(turning.Mean());
  return f;
}

// Mean and covariance (+ regularization I) of rows of x [N, K].
void FitGaussian(const at::Tensor& x, double regularization, at::Tensor* mean, at::Tensor* covariance) {
  *mean = x.mean(0);
  const at::Tensor centred = x - *mean;
  *covariance = centred.t().matmul(centred) / static_cast<double>(x.size(0) - 1) +
                regularization * at::eye(x.size(1), x.options());
}

// Symmetric PSD square root by eigen-decomposition (eigenvalues clamped at 0).
at::Tensor SymmetricSqrt(const at::Tensor& a) {
  auto [values, vectors] = at::linalg_eigh((a + a.t()) / 2);
  return vectors.matmul(at::diag(values.clamp_min(0).sqrt())).matmul(vectors.t());
}

absl::Status CheckFeatures(const at::Tensor& x, const char* what) {
  if (!x.defined() || x.dim() != 2) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": expected features [N, F]"));
  }
  if (x.size(0) < 2) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": needs at least 2 feature vectors, has ", x.size(0)));
  }
  if (!at::isFloatingType(x.scalar_type()) || !at::isfinite(x).all().item<bool>()) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": features must be finite floating-point values"));
  }
  return absl::OkStatus();
}

// Mean distance (metres) between canonical poses a [K, 22, 3] and each of b [R, K, 22, 3]: [R].
at::Tensor CanonicalDistances(const at::Tensor& a, const at::Tensor& b) {
  return (b - a.unsqueeze(0)).norm(2, /*dim=*/{3}).mean(/*dim=*/{1, 2});
}

}  // namespace

// ---------------------------------------------------------------------------
// Options

absl::Status FrechetOptions::Validate() const {
  if (components < 0) return absl::InvalidArgumentError(absl::StrCat("components: must be >= 0, got ", components));
  if (!(regularization >= 0 && std::isfinite(regularization))) {
    return absl::InvalidArgumentError(absl::StrCat("regularization: must be finite and >= 0, got ", regularization));
  }
  return absl::OkStatus();
}

absl::Status RealismOptions::Validate() const {
  if (!(fps > 0 && std::isfinite(fps))) return absl::InvalidArgumentError(absl::StrCat("fps: must be > 0, got ", fps));
  if (foot_joints.empty()) return absl::InvalidArgumentError("foot_joints: must name at least one joint");
  for (int64_t j : foot_joints) {
    if (j < 0 || j >= kJoints) {
      return absl::InvalidArgumentError(absl::StrCat("foot_joints: ", j, " is not one of the 22 body joints"));
    }
  }
  if (!(contact_height > 0)) {
    return absl::InvalidArgumentError(absl::StrCat("contact_height: must be > 0 metres, got ", contact_height));
  }
  if (!std::isfinite(floor_height)) return absl::InvalidArgumentError("floor_height: must be finite");
  if (!(velocity_outlier_speed > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("velocity_outlier_speed: must be > 0 m/s, got ", velocity_outlier_speed));
  }
  if (!(boundary_radius > 0)) {
    return absl::InvalidArgumentError(absl::StrCat("boundary_radius: must be > 0 seconds, got ", boundary_radius));
  }
  if (resample_frames < 2) {
    return absl::InvalidArgumentError(absl::StrCat("resample_frames: must be >= 2, got ", resample_frames));
  }
  if (absl::Status s = feature_frechet.Validate(); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("feature_frechet.", s.message()));
  }
  if (absl::Status s = mu_frechet.Validate(); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("mu_frechet.", s.message()));
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------
// 1. Frechet distance

const std::vector<std::string>& MotionFeatureNames() {
  static const auto* names = [] {
    auto* out = new std::vector<std::string>;
    for (const JointGroup& group : FeatureGroups()) {
      for (const char* stat : {"speed_mean", "speed_std", "acceleration_mean"}) {
        out->push_back(absl::StrCat(stat, "/", group.name));
      }
    }
    for (const char* name : {"head_above_pelvis_mean", "head_above_pelvis_std", "wrists_above_pelvis_mean",
                             "wrists_above_pelvis_std", "hand_spacing_mean", "ankle_spacing_mean", "ankle_spacing_std",
                             "pelvis_above_feet_mean", "pelvis_above_feet_std", "wrist_reach_mean", "trunk_lean_mean",
                             "hip_to_ankle_mean", "root_horizontal_speed_mean", "turning_rate_mean"}) {
      out->push_back(name);
    }
    return out;
  }();
  return *names;
}

absl::StatusOr<at::Tensor> MotionFeatures(const at::Tensor& joints, const RealismOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  return CatchTorchErrors("MotionFeatures", [&]() -> absl::StatusOr<at::Tensor> {
    MP_ASSIGN_OR_RETURN(JointFrames p, CheckedFrames(joints, "joints", 3));
    return at::tensor(FeaturesOf(p, options), at::kDouble);
  });
}

absl::StatusOr<at::Tensor> MotionSetFeatures(const std::vector<at::Tensor>& motions, const RealismOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(CheckSet(motions, 1, "MotionSetFeatures"));
  return CatchTorchErrors("MotionSetFeatures", [&]() -> absl::StatusOr<at::Tensor> {
    std::vector<at::Tensor> rows;
    for (size_t i = 0; i < motions.size(); ++i) {
      MP_ASSIGN_OR_RETURN(JointFrames p, CheckedFrames(motions[i], MotionName(i), 3));
      rows.push_back(at::tensor(FeaturesOf(p, options), at::kDouble));
    }
    return at::stack(rows);
  });
}

absl::StatusOr<FrechetReference> FitFrechetReference(const at::Tensor& features, const FrechetOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(CheckFeatures(features, "reference"));
  if (options.components > features.size(1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("components: ", options.components, " exceeds the ", features.size(1), " features"));
  }
  return CatchTorchErrors("FitFrechetReference", [&]() -> absl::StatusOr<FrechetReference> {
    const at::Tensor x = features.to(at::kDouble);
    FrechetReference ref;
    ref.options = options;
    ref.count = x.size(0);
    ref.offset = x.mean(0);
    if (options.standardize) {
      const at::Tensor std = x.std(0);
      ref.scale = at::where(std > 1e-12, std, at::ones_like(std));
    } else {
      ref.scale = at::ones({x.size(1)}, at::kDouble);
    }
    at::Tensor y = (x - ref.offset) / ref.scale;
    if (options.components > 0) {
      // Principal axes: the right singular vectors of the centred data.
      auto [u, s, vh] = at::linalg_svd(y, /*full_matrices=*/false);
      const int64_t k = std::min<int64_t>(options.components, vh.size(0));
      ref.projection = vh.narrow(0, 0, k).t().contiguous();
      y = y.matmul(ref.projection);
    }
    FitGaussian(y, options.regularization, &ref.mean, &ref.covariance);
    return ref;
  });
}

absl::StatusOr<double> FrechetDistanceTo(const FrechetReference& reference, const at::Tensor& features) {
  if (!reference.fitted()) return absl::FailedPreconditionError("FrechetDistanceTo: the reference is not fitted");
  MP_RETURN_IF_ERROR(CheckFeatures(features, "features"));
  if (features.size(1) != reference.offset.size(0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("features: have ", features.size(1), " dimensions, the reference ", reference.offset.size(0)));
  }
  return CatchTorchErrors("FrechetDistanceTo", [&]() -> absl::StatusOr<double> {
    at::Tensor y = (features.to(at::kDouble) - reference.offset) / reference.scale;
    if (reference.projection.defined()) y = y.matmul(reference.projection);
    at::Tensor mean, covariance;
    FitGaussian(y, reference.options.regularization, &mean, &covariance);
    return GaussianFrechetDistance(reference.mean, reference.covariance, mean, covariance);
  });
}

absl::StatusOr<double> FrechetDistance(const at::Tensor& a, const at::Tensor& b, const FrechetOptions& options) {
  MP_ASSIGN_OR_RETURN(FrechetReference reference, FitFrechetReference(a, options));
  return FrechetDistanceTo(reference, b);
}

absl::StatusOr<double> GaussianFrechetDistance(const at::Tensor& mean_a, const at::Tensor& covariance_a,
                                               const at::Tensor& mean_b, const at::Tensor& covariance_b) {
  for (const at::Tensor* m : {&mean_a, &mean_b}) {
    if (!m->defined() || m->dim() != 1) return absl::InvalidArgumentError("GaussianFrechetDistance: means must be [K]");
  }
  const int64_t k = mean_a.size(0);
  if (mean_b.size(0) != k) return absl::InvalidArgumentError("GaussianFrechetDistance: means differ in size");
  for (const at::Tensor* c : {&covariance_a, &covariance_b}) {
    if (!c->defined() || c->dim() != 2 || c->size(0) != k || c->size(1) != k) {
      return absl::InvalidArgumentError(
          absl::StrCat("GaussianFrechetDistance: covariances must be [", k, ", ", k, "]"));
    }
  }
  return CatchTorchErrors("GaussianFrechetDistance", [&]() -> absl::StatusOr<double> {
    const at::Tensor sa = covariance_a.to(at::kDouble), sb = covariance_b.to(at::kDouble);
    // Tr((Sa Sb)^1/2) = Tr((Sa^1/2 Sb Sa^1/2)^1/2), a symmetric PSD matrix.
    const at::Tensor root_a = SymmetricSqrt(sa);
    const at::Tensor inner = root_a.matmul(sb).matmul(root_a);
    const double cross = at::linalg_eigvalsh((inner + inner.t()) / 2).clamp_min(0).sqrt().sum().item<double>();
    const double mean_term = (mean_a.to(at::kDouble) - mean_b.to(at::kDouble)).pow(2).sum().item<double>();
    const double fd = mean_term + sa.trace().item<double>() + sb.trace().item<double>() - 2 * cross;
    if (!std::isfinite(fd)) return absl::InternalError("GaussianFrechetDistance: not finite");
    // The distance is >= 0; round-off can leave ~-1e-12 for equal Gaussians.
    return std::max(0.0, fd);
  });
}

// ---------------------------------------------------------------------------
// 2. Physical plausibility

absl::StatusOr<PlausibilitySummary> MeasurePlausibility(const std::vector<at::Tensor>& motions,
                                                        const RealismOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(CheckSet(motions, 1, "MeasurePlausibility"));
  return CatchTorchErrors("MeasurePlausibility", [&]() -> absl::StatusOr<PlausibilitySummary> {
    PlausibilitySummary out;
    out.motions = static_cast<int64_t>(motions.size());
    const double fps = options.fps;
    double skate_sum = 0, depth_sum = 0, float_sum = 0;
    int64_t contact_pairs = 0, foot_pairs = 0, frames = 0, penetrating = 0, outliers = 0, joint_pairs = 0;
    for (size_t i = 0; i < motions.size(); ++i) {
      MP_ASSIGN_OR_RETURN(JointFrames p, CheckedFrames(motions[i], MotionName(i), 2));
      const int64_t T = p.frames();
      for (int64_t j : options.foot_joints) {
        // This joint's floor in this motion: the lowest height it reaches.
        double floor = std::numeric_limits<double>::infinity();
        for (int64_t t = 0; t < T; ++t) floor = std::min(floor, p(t, j)[1]);
        for (int64_t t = 0; t + 1 < T; ++t) {
          const double *a = p(t, j), *b = p(t + 1, j);
          ++foot_pairs;
          if ((a[1] + b[1]) / 2 - floor < options.contact_height) {
            ++contact_pairs;
            skate_sum += std::hypot(b[0] - a[0], b[2] - a[2]) * fps;
          }
        }
      }
      for (int64_t t = 0; t < T; ++t) {
        double lowest = std::numeric_limits<double>::infinity();
        for (int64_t j : options.foot_joints) lowest = std::min(lowest, p(t, j)[1]);
        const double depth = options.floor_height - lowest;
        ++frames;
        if (depth > 0) {
          depth_sum += depth;
          ++penetrating;
        } else {
          float_sum -= depth;
        }
      }
      for (int64_t t = 0; t + 1 < T; ++t) {
        for (int64_t j = 0; j < kJoints; ++j) {
          const double speed = Norm3(p(t + 1, j), p(t, j)) * fps;
          ++joint_pairs;
          if (speed > options.velocity_outlier_speed) ++outliers;
          out.max_joint_speed = std::max(out.max_joint_speed, speed);
        }
      }
    }
    out.foot_skating = contact_pairs > 0 ? skate_sum / contact_pairs : 0.0;
    out.contact_fraction = static_cast<double>(contact_pairs) / foot_pairs;
    out.penetration = depth_sum / frames;
    out.penetrating_fraction = static_cast<double>(penetrating) / frames;
    out.floating = float_sum / frames;
    out.velocity_outlier_fraction = static_cast<double>(outliers) / joint_pairs;
    return out;
  });
}

absl::StatusOr<double> EstimateFloorHeight(const std::vector<at::Tensor>& motions, const RealismOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(CheckSet(motions, 1, "EstimateFloorHeight"));
  return CatchTorchErrors("EstimateFloorHeight", [&]() -> absl::StatusOr<double> {
    std::vector<double> lowest;
    for (size_t i = 0; i < motions.size(); ++i) {
      MP_ASSIGN_OR_RETURN(JointFrames p, CheckedFrames(motions[i], MotionName(i), 1));
      double low = std::numeric_limits<double>::infinity();
      for (int64_t t = 0; t < p.frames(); ++t) {
        for (int64_t j : options.foot_joints) low = std::min(low, p(t, j)[1]);
      }
      lowest.push_back(low);
    }
    std::sort(lowest.begin(), lowest.end());
    const size_t n = lowest.size();
    return n % 2 == 1 ? lowest[n / 2] : (lowest[n / 2 - 1] + lowest[n / 2]) / 2;
  });
}

// ---------------------------------------------------------------------------
// 3. Coherence

absl::StatusOr<CoherenceSummary> MeasureBoundaryCoherence(const std::vector<at::Tensor>& motions,
                                                          const std::vector<std::vector<double>>& boundaries,
                                                          const RealismOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(CheckSet(motions, 1, "MeasureBoundaryCoherence"));
  if (boundaries.size() != motions.size()) {
    return absl::InvalidArgumentError(absl::StrCat("boundaries: one list per motion expected, got ", boundaries.size(),
                                                   " for ", motions.size(), " motions"));
  }
  return CatchTorchErrors("MeasureBoundaryCoherence", [&]() -> absl::StatusOr<CoherenceSummary> {
    CoherenceSummary out;
    double boundary_sum = 0, inside_sum = 0;
    for (size_t i = 0; i < motions.size(); ++i) {
      for (double b : boundaries[i]) {
        if (!std::isfinite(b)) {
          return absl::InvalidArgumentError(absl::StrCat("boundaries of ", MotionName(i), ": not finite"));
        }
      }
      MP_ASSIGN_OR_RETURN(JointFrames p, CheckedFrames(motions[i], MotionName(i), 3));
      for (int64_t t = 1; t + 1 < p.frames(); ++t) {
        double a = 0;
        for (int64_t j = 0; j < kJoints; ++j) a += AccelerationMagnitude(p, t, j, options.fps);
        a /= kJoints;
        const double time = t / options.fps;
        const bool near = std::any_of(boundaries[i].begin(), boundaries[i].end(),
                                      [&](double b) { return std::abs(time - b) <= options.boundary_radius + 1e-9; });
        (near ? boundary_sum : inside_sum) += a;
        ++(near ? out.boundary_frames : out.inside_frames);
      }
    }
    if (out.boundary_frames == 0) {
      return absl::InvalidArgumentError("boundaries: no frame lies within boundary_radius of a boundary");
    }
    if (out.inside_frames == 0) {
      return absl::InvalidArgumentError("boundaries: every frame lies within boundary_radius of a boundary");
    }
    out.boundary_acceleration = boundary_sum / out.boundary_frames;
    out.inside_acceleration = inside_sum / out.inside_frames;
    out.ratio = out.inside_acceleration > 0 ? out.boundary_acceleration / out.inside_acceleration
                                            : std::numeric_limits<double>::quiet_NaN();
    return out;
  });
}

std::vector<double> EqualSegmentBoundaries(double duration, int64_t segments) {
  std::vector<double> out;
  for (int64_t i = 1; i < segments; ++i) out.push_back(duration * i / segments);
  return out;
}

// ---------------------------------------------------------------------------
// 4. Diversity and 5. memorization

double FacingAngle(const at::Tensor& frame) {
  const at::Tensor f = frame.to(at::kDouble).contiguous();
  JointFrames p(f.view({1, kJoints, 3}));
  return FacingAngleAt(p, 0);
}

absl::StatusOr<at::Tensor> CanonicalPoses(const at::Tensor& joints, int64_t frames) {
  if (frames < 2) return absl::InvalidArgumentError(absl::StrCat("frames: must be >= 2, got ", frames));
  return CatchTorchErrors("CanonicalPoses", [&]() -> absl::StatusOr<at::Tensor> {
    MP_ASSIGN_OR_RETURN(JointFrames p, CheckedFrames(joints, "joints", 1));
    const int64_t T = p.frames();
    const double h = FacingAngleAt(p, 0);
    const double c = std::cos(h), s = std::sin(h);
    at::Tensor out = at::empty({frames, kJoints, 3}, at::kDouble);
    double* o = out.data_ptr<double>();
    for (int64_t k = 0; k < frames; ++k) {
      const double u = static_cast<double>(k) * (T - 1) / (frames - 1);
      const int64_t t0 = std::min<int64_t>(static_cast<int64_t>(std::floor(u)), T - 1);
      const int64_t t1 = std::min<int64_t>(t0 + 1, T - 1);
      const double w = u - t0;
      for (int64_t j = 0; j < kJoints; ++j) {
        double rel[3];
        for (int a = 0; a < 3; ++a) {
          const double v0 = p(t0, j)[a] - p(t0, body::kPelvis)[a];
          const double v1 = p(t1, j)[a] - p(t1, body::kPelvis)[a];
          rel[a] = (1 - w) * v0 + w * v1;
        }
        // Turn by -h about Y: the first frame then faces +Z.
        double* q = o + (k * kJoints + j) * 3;
        q[0] = c * rel[0] - s * rel[2];
        q[1] = rel[1];
        q[2] = s * rel[0] + c * rel[2];
      }
    }
    return out;
  });
}

absl::StatusOr<at::Tensor> CanonicalPoseSet(const std::vector<at::Tensor>& motions, int64_t frames) {
  MP_RETURN_IF_ERROR(CheckSet(motions, 1, "CanonicalPoseSet"));
  std::vector<at::Tensor> poses;
  for (size_t i = 0; i < motions.size(); ++i) {
    auto pose = CanonicalPoses(motions[i], frames);
    if (!pose.ok()) return absl::InvalidArgumentError(absl::StrCat(MotionName(i), ": ", pose.status().message()));
    poses.push_back(*std::move(pose));
  }
  return at::stack(poses);
}

absl::StatusOr<double> MeanPairwiseDistance(const std::vector<at::Tensor>& motions, const RealismOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(CheckSet(motions, 2, "MeanPairwiseDistance"));
  MP_ASSIGN_OR_RETURN(at::Tensor poses, CanonicalPoseSet(motions, options.resample_frames));
  return CatchTorchErrors("MeanPairwiseDistance", [&]() -> absl::StatusOr<double> {
    const int64_t n = poses.size(0);
    double sum = 0;
    for (int64_t i = 0; i + 1 < n; ++i) {
      sum += CanonicalDistances(poses[i], poses.narrow(0, i + 1, n - i - 1)).sum().item<double>();
    }
    return sum / (n * (n - 1) / 2.0);
  });
}

absl::StatusOr<MemorizationSummary> MeasureMemorization(const std::vector<at::Tensor>& samples,
                                                        const at::Tensor& reference_a, const at::Tensor& reference_b,
                                                        const RealismOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(CheckSet(samples, 1, "MeasureMemorization"));
  for (const auto& [ref, name] : {std::pair{&reference_a, "reference_a"}, std::pair{&reference_b, "reference_b"}}) {
    if (!ref->defined() || ref->dim() != 4 || ref->size(0) < 1 || ref->size(1) != options.resample_frames ||
        ref->size(2) != kJoints || ref->size(3) != 3) {
      return absl::InvalidArgumentError(absl::StrCat(name, ": expected canonical poses [R >= 1, ",
                                                     options.resample_frames, ", 22, 3] (CanonicalPoseSet)"));
    }
  }
  MP_ASSIGN_OR_RETURN(at::Tensor poses, CanonicalPoseSet(samples, options.resample_frames));
  return CatchTorchErrors("MeasureMemorization", [&]() -> absl::StatusOr<MemorizationSummary> {
    const at::Tensor a = reference_a.to(at::kDouble), b = reference_b.to(at::kDouble);
    MemorizationSummary out;
    const int64_t n = poses.size(0);
    int64_t nearer_a = 0;
    for (int64_t i = 0; i < n; ++i) {
      const double da = CanonicalDistances(poses[i], a).min().item<double>();
      const double db = CanonicalDistances(poses[i], b).min().item<double>();
      out.nearest_a += da / n;
      out.nearest_b += db / n;
      if (da < db) ++nearer_a;
    }
    out.fraction_nearer_a = static_cast<double>(nearer_a) / n;
    return out;
  });
}

// ---------------------------------------------------------------------------
// Everything for one set

absl::StatusOr<RealismReference> PrepareRealismReference(const std::vector<at::Tensor>& real, const at::Tensor& real_mu,
                                                         const std::vector<at::Tensor>& a,
                                                         const std::vector<at::Tensor>& b,
                                                         const RealismOptions& options) {
  MP_RETURN_IF_ERROR(options.Validate());
  MP_RETURN_IF_ERROR(CheckSet(real, 2, "real"));
  MP_RETURN_IF_ERROR(CheckSet(a, 1, "reference set A"));
  MP_RETURN_IF_ERROR(CheckSet(b, 1, "reference set B"));
  RealismReference ref;
  MP_ASSIGN_OR_RETURN(at::Tensor features, MotionSetFeatures(real, options));
  MP_ASSIGN_OR_RETURN(ref.features, FitFrechetReference(features, options.feature_frechet));
  if (real_mu.defined()) {
    if (real_mu.dim() != 2 || real_mu.size(0) != static_cast<int64_t>(real.size())) {
      return absl::InvalidArgumentError(absl::StrCat("real_mu: expected one row per real motion (", real.size(), ")"));
    }
    MP_ASSIGN_OR_RETURN(ref.mu, FitFrechetReference(real_mu, options.mu_frechet));
  }
  MP_ASSIGN_OR_RETURN(ref.nearest_a, CanonicalPoseSet(a, options.resample_frames));
  MP_ASSIGN_OR_RETURN(ref.nearest_b, CanonicalPoseSet(b, options.resample_frames));
  return ref;
}

absl::StatusOr<RealismSummary> EvaluateRealism(const MotionSet& set, const RealismReference& reference,
                                               const RealismOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  MP_RETURN_IF_ERROR(options.Validate());
  const std::string what = absl::StrCat("set \"", set.label, "\"");
  auto context = [&](const absl::Status& s) { return absl::Status(s.code(), absl::StrCat(what, ": ", s.message())); };
  if (set.joints.size() < 2) return context(absl::InvalidArgumentError("needs at least 2 motions"));
  const int64_t n = static_cast<int64_t>(set.joints.size());
  if (!set.boundaries.empty() && static_cast<int64_t>(set.boundaries.size()) != n) {
    return context(absl::InvalidArgumentError("boundaries: one list per motion expected"));
  }
  if (set.mu.defined() && !reference.mu.fitted()) {
    return context(absl::FailedPreconditionError("has mu but the reference has none"));
  }
  if (set.mu.defined() && (set.mu.dim() != 2 || set.mu.size(0) != n)) {
    return context(absl::InvalidArgumentError(absl::StrCat("mu: expected [", n, ", F]")));
  }
  RealismSummary out;
  out.label = set.label;
  out.motions = n;
  auto features = MotionSetFeatures(set.joints, options);
  if (!features.ok()) return context(features.status());
  auto fd = FrechetDistanceTo(reference.features, *features);
  if (!fd.ok()) return context(fd.status());
  out.frechet_features = *fd;
  out.frechet_mu = std::numeric_limits<double>::quiet_NaN();
  if (set.mu.defined()) {
    auto fd_mu = FrechetDistanceTo(reference.mu, set.mu);
    if (!fd_mu.ok()) return context(fd_mu.status());
    out.frechet_mu = *fd_mu;
  }
  auto plausibility = MeasurePlausibility(set.joints, options);
  if (!plausibility.ok()) return context(plausibility.status());
  out.plausibility = *plausibility;
  out.coherence.ratio = std::numeric_limits<double>::quiet_NaN();
  if (!set.boundaries.empty()) {
    auto coherence = MeasureBoundaryCoherence(set.joints, set.boundaries, options);
    if (!coherence.ok()) return context(coherence.status());
    out.coherence = *coherence;
  }
  auto diversity = MeanPairwiseDistance(set.joints, options);
  if (!diversity.ok()) return context(diversity.status());
  out.diversity = *diversity;
  auto memorization = MeasureMemorization(set.joints, reference.nearest_a, reference.nearest_b, options);
  if (!memorization.ok()) return context(memorization.status());
  out.memorization = *memorization;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::string RealismSummary::BriefReport() const {
  return absl::StrFormat(
      "%s (%d motions): FD %.3f, FD(mu) %.3f, skating %.3f m/s, penetration %.1f mm, floating %.1f mm, "
      "velocity outliers %.3f%%, "
      "boundary/inside acceleration %.2f, diversity %.3f m, nearest A/B %.3f/%.3f m (%.1f s)",
      label, motions, frechet_features, frechet_mu, plausibility.foot_skating, plausibility.penetration * 1000,
      plausibility.floating * 1000, plausibility.velocity_outlier_fraction * 100, coherence.ratio, diversity,
      memorization.nearest_a, memorization.nearest_b, seconds);
}

std::string RealismSummary::MarkdownHeader() {
  return "| set | N | FD joint features | FD encoder mu | foot skating (m/s) | contact | penetration (mm) | "
         "floating (mm) | velocity outliers | acceleration at / between boundaries (m/s^2) | boundary ratio | "
         "diversity (m) | "
         "nearest train / validation (m) |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
}

std::string RealismSummary::MarkdownRow() const {
  // Two decimals, "-" for a figure the set has none of (NaN).
  auto fixed2 = [](double v) { return std::isnan(v) ? std::string("-") : absl::StrFormat("%.2f", v); };
  return absl::StrCat("| ", label, " | ", motions, " | ", fixed2(frechet_features), " | ", fixed2(frechet_mu), " | ",
                      absl::StrFormat("%.3f", plausibility.foot_skating), " | ",
                      absl::StrFormat("%.0f%%", plausibility.contact_fraction * 100), " | ",
                      absl::StrFormat("%.1f", plausibility.penetration * 1000), " | ",
                      absl::StrFormat("%.1f", plausibility.floating * 1000), " | ",
                      absl::StrFormat("%.3f%%", plausibility.velocity_outlier_fraction * 100), " | ",
                      std::isnan(coherence.ratio) ? std::string("-")
                                                  : absl::StrFormat("%.2f / %.2f", coherence.boundary_acceleration,
                                                                    coherence.inside_acceleration),
                      " | ", fixed2(coherence.ratio), " | ", absl::StrFormat("%.3f", diversity), " | ",
                      absl::StrFormat("%.3f / %.3f", memorization.nearest_a, memorization.nearest_b), " |\n");
}

}  // namespace motionprior::train
