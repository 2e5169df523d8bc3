// File: realism.h
//
// How real a set of motions looks (issue 14, "Measuring realism"): metric
// functions on sets of motions given as joint positions, so real windows,
// reconstructions and samples of any prior are judged by the same code.
//
// A motion is an at::Tensor [T, 22, 3]: the 22 SMPL body joints in the order
// of core/body/smpl_skeleton.h, metres, Y up, a regular frame rate
// (RealismOptions::fps, 30 by default), T >= 3. Any float dtype; the metrics
// compute in double. Per set of motions:
//
// 1. Distribution distance (Frechet distance, FD): fit a Gaussian (mean m,
//    covariance S) to per-motion feature vectors of each set and take
//      FD = |m_a - m_b|^2 + Tr(S_a + S_b - 2 (S_a^1/2 S_b S_a^1/2)^1/2),
//    every square root by a symmetric eigen-decomposition (eigenvalues
//    clamped at 0), each covariance regularized by `regularization` * I.
//    The features are MotionFeatures (joint speeds, accelerations and
//    heading-invariant pose descriptors; MotionFeatureNames), standardized by
//    the reference set's standard deviations so each counts alike; or any
//    feature vectors (e.g. the motion encoder's mu, optionally projected on
//    the reference's principal components).
// 2. Physical plausibility (MeasurePlausibility): foot skating, floor
//    penetration, joint-velocity outliers. Two floors, each stated where it
//    is used:
//    - contact and skating: each foot joint's floor is the lowest height THAT
//      joint reaches in THAT motion (a foot joint sits above the sole by an
//      amount that differs between ankle and toe, and between bodies); a
//      foot joint is in contact while it is within `contact_height` of it.
//      A motion that floats or sinks as a whole is still judged for sliding.
//    - penetration (and floating): one world height, RealismOptions::floor_height, for every
//      motion, against the lowest foot joint of each frame. Real motion has
//      its floor at y = 0 but its foot joints above it, so callers calibrate
//      floor_height on real motion with EstimateFloorHeight.
// 3. Coherence (MeasureBoundaryCoherence): mean joint acceleration magnitude
//    within `boundary_radius` of the caller's primitive boundaries against
//    the rest of the motion, as a ratio (1 = boundaries are not special).
// 4. Diversity (MeanPairwiseDistance) and 5. memorization (MeasureMemorization)
//    on canonical poses (CanonicalPoses): joints relative to the pelvis,
//    turned about Y so the first frame faces +Z, at `resample_frames` matched
//    normalized times; the distance of two motions is the mean per-joint
//    Euclidean distance over those times (metres). Root trajectories are not
//    compared.
//
//   RealismOptions options;
//   options.floor_height = *EstimateFloorHeight(real, options);
//   MP_ASSIGN_OR_RETURN(RealismReference ref, PrepareRealismReference(real, real_mu, train, validation, options));
//   MP_ASSIGN_OR_RETURN(RealismSummary s, EvaluateRealism(samples, ref, options));
//   std::cout << RealismSummary::MarkdownHeader() << s.MarkdownRow();
#ifndef MOTIONPRIOR_CORE_TRAIN_REALISM_H_
#define MOTIONPRIOR_CORE_TRAIN_REALISM_H_

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/smpl_skeleton.h"

namespace motionprior::train {

// ---------------------------------------------------------------------------
// Options

struct FrechetOptions {
  // Divide every feature by the reference set's standard deviation (features
  // with no spread in the reference are left unscaled) before fitting.
  bool standardize = true;
  // > 0: project both sets on the reference's first `components` principal
  // axes (after standardizing) and measure there; 0 = all features. Useful when
  // the feature is much longer than the sets (the encoder's mu is m x D).
  int64_t components = 0;
  // Added to the diagonal of both covariances (in the units after
  // standardizing), so a covariance of fewer samples than features stays
  // positive definite. >= 0.
  double regularization = 1e-6;

  absl::Status Validate() const;
};

struct RealismOptions {
  // Frame rate of every motion, frames per second (> 0).
  double fps = 30.0;

  // Physical plausibility.
  // The joints that touch the floor: ankles and toe bases (smpl_skeleton.h).
  std::vector<int64_t> foot_joints = {body::kLeftAnkle, body::kRightAnkle, body::kLeftFoot, body::kRightFoot};
  // A foot joint is in contact while within this height (metres) of its floor
  // (its lowest height in the motion). > 0.
  double contact_height = 0.05;
  // World height (metres, Y) of the floor that penetration is measured
  // against, for the lowest foot joint of each frame (EstimateFloorHeight).
  double floor_height = 0.0;
  // A joint moving faster than this (m/s, between consecutive frames) is a
  // velocity outlier. Fast human motion (a punch, a kick) peaks at 7-10 m/s
  // at the wrist or foot; more is a glitch. > 0.
  double velocity_outlier_speed = 10.0;

  // Coherence: frames within this many seconds of a primitive boundary count
  // as "at the boundary" (default: two frames at 30 fps). > 0.
  double boundary_radius = 2.0 / 30.0;

  // Diversity and memorization: matched normalized times per motion (>= 2).
  int64_t resample_frames = 32;

  // FD on MotionFeatures and on the caller's feature vectors (mu).
  FrechetOptions feature_frechet;
  FrechetOptions mu_frechet = {.standardize = false, .components = 32, .regularization = 1e-6};

  absl::Status Validate() const;
};

// ---------------------------------------------------------------------------
// Results

struct PlausibilitySummary {
  int64_t motions = 0;
  // Mean horizontal speed (m/s) of the foot joints over the frame pairs in
  // which they are in contact (pooled over joints and motions).
  double foot_skating = 0.0;
  // Fraction of foot-joint frame pairs in contact.
  double contact_fraction = 0.0;
  // Mean over frames of max(0, floor_height - lowest foot joint height), metres.
  double penetration = 0.0;
  // Fraction of frames whose lowest foot joint is below floor_height.
  double penetrating_fraction = 0.0;
  // Mean over frames of max(0, lowest foot joint height - floor_height),
  // metres: a body that floats (real motion: the airborne part of steps and
  // jumps). Contact and skating judge each motion against its own floor, so
  // this is what shows a sample drifting up or down as a whole.
  double floating = 0.0;
  // Fraction of (joint, frame pair) speeds above velocity_outlier_speed.
  double velocity_outlier_fraction = 0.0;
  double max_joint_speed = 0.0;  // m/s
};

struct CoherenceSummary {
  // Mean joint acceleration magnitude (m/s^2, over the 22 joints) of the
  // frames within boundary_radius of a boundary, and of the other frames.
  double boundary_acceleration = 0.0;
  double inside_acceleration = 0.0;
  double ratio = 0.0;  // boundary / inside
  int64_t boundary_frames = 0;
  int64_t inside_frames = 0;
};

struct MemorizationSummary {
  // Mean over samples of the distance (metres, CanonicalPoses metric) to the
  // nearest motion of reference set A (e.g. training windows) and of B
  // (e.g. validation windows).
  double nearest_a = 0.0;
  double nearest_b = 0.0;
  // Fraction of samples nearer to A than to B.
  double fraction_nearer_a = 0.0;
};

// ---------------------------------------------------------------------------
// 1. Frechet distance

// The features MotionFeatures computes, in order (e.g. "speed_mean/pelvis").
const std::vector<std::string>& MotionFeatureNames();
// Per-motion features [F] (double) of joints [T, 22, 3]: for the pelvis, head,
// wrists, elbows, knees, ankles and feet (left and right pooled, so mirror
// images match), the mean and standard deviation of joint speed and the mean
// acceleration magnitude; heading-invariant pose descriptors (heights of head
// and wrists above the pelvis, hand and ankle spacing, pelvis height above the
// lowest foot joint, trunk lean); the root's horizontal speed and turning rate.
absl::StatusOr<at::Tensor> MotionFeatures(const at::Tensor& joints, const RealismOptions& options);
// MotionFeatures of every motion, [N, F].
absl::StatusOr<at::Tensor> MotionSetFeatures(const std::vector<at::Tensor>& motions, const RealismOptions& options);

// A reference set's feature statistics, ready to measure other sets against.
struct FrechetReference {
  FrechetOptions options;
  at::Tensor scale;       // [F] per-feature divisor (ones when not standardizing)
  at::Tensor offset;      // [F] subtracted before projecting (the reference mean)
  at::Tensor projection;  // [F, K] principal axes, or undefined (no projection)
  at::Tensor mean;        // [K] in the projected, standardized units
  at::Tensor covariance;  // [K, K], regularized
  int64_t count = 0;      // reference samples
  bool fitted() const { return mean.defined(); }
};

// Fits on features [N, F], N >= 2, finite.
absl::StatusOr<FrechetReference> FitFrechetReference(const at::Tensor& features, const FrechetOptions& options);
// FD of features [M, F] (M >= 2, same F) to the reference.
absl::StatusOr<double> FrechetDistanceTo(const FrechetReference& reference, const at::Tensor& features);
// FD between two sets of feature vectors; `a` is the reference (standardizing
// and projection use its statistics).
absl::StatusOr<double> FrechetDistance(const at::Tensor& a, const at::Tensor& b, const FrechetOptions& options);
// FD between two Gaussians, mean [K] and symmetric PSD covariance [K, K].
absl::StatusOr<double> GaussianFrechetDistance(const at::Tensor& mean_a, const at::Tensor& covariance_a,
                                               const at::Tensor& mean_b, const at::Tensor& covariance_b);

// ---------------------------------------------------------------------------
// 2. Physical plausibility

absl::StatusOr<PlausibilitySummary> MeasurePlausibility(const std::vector<at::Tensor>& motions,
                                                        const RealismOptions& options);
// The median over motions of each motion's lowest foot-joint height (metres):
// where real motion's foot joints meet the floor, for floor_height.
absl::StatusOr<double> EstimateFloorHeight(const std::vector<at::Tensor>& motions, const RealismOptions& options);

// ---------------------------------------------------------------------------
// 3. Coherence

// `boundaries[i]`: primitive boundary times of motion i, seconds from its
// first frame (frame k is at k / fps). Acceleration is the central second
// difference at frames 1 .. T-2. Fails when no frame is near a boundary or
// none is inside.
absl::StatusOr<CoherenceSummary> MeasureBoundaryCoherence(const std::vector<at::Tensor>& motions,
                                                          const std::vector<std::vector<double>>& boundaries,
                                                          const RealismOptions& options);
// The m - 1 inner boundaries of m equal segments of `duration` seconds.
std::vector<double> EqualSegmentBoundaries(double duration, int64_t segments);

// ---------------------------------------------------------------------------
// 4. Diversity and 5. memorization

// The facing angle about +Y of a frame [22, 3] (0 = facing +Z): the direction
// (left hip - right hip) x Y projected on the floor.
double FacingAngle(const at::Tensor& frame);
// Canonical poses [frames, 22, 3] (double) of joints [T, 22, 3]: minus the
// pelvis of each frame, turned about Y by -FacingAngle(first frame), linearly
// interpolated at `frames` evenly spaced normalized times (ends included).
absl::StatusOr<at::Tensor> CanonicalPoses(const at::Tensor& joints, int64_t frames);
// CanonicalPoses of every motion, [N, frames, 22, 3].
absl::StatusOr<at::Tensor> CanonicalPoseSet(const std::vector<at::Tensor>& motions, int64_t frames);

// Mean over pairs i < j of the distance between motions i and j (N >= 2).
absl::StatusOr<double> MeanPairwiseDistance(const std::vector<at::Tensor>& motions, const RealismOptions& options);
// For each sample, the distance to its nearest motion in `reference_a` and in
// `reference_b` (canonical pose sets [R, frames, 22, 3] from CanonicalPoseSet
// with options.resample_frames).
absl::StatusOr<MemorizationSummary> MeasureMemorization(const std::vector<at::Tensor>& samples,
                                                        const at::Tensor& reference_a, const at::Tensor& reference_b,
                                                        const RealismOptions& options);

// ---------------------------------------------------------------------------
// Everything for one set

// A set of motions to judge.
struct MotionSet {
  std::string label;               // e.g. "learned T=0.7"
  std::vector<at::Tensor> joints;  // per motion, [T, 22, 3]
  // Per motion, its primitive boundaries (MeasureBoundaryCoherence); empty:
  // no coherence figures.
  std::vector<std::vector<double>> boundaries;
  // [N, F'] per-motion feature vectors of the caller's (the encoder's mu,
  // flattened); undefined: no mu FD.
  at::Tensor mu;
};

// What every set is measured against.
struct RealismReference {
  FrechetReference features;  // MotionFeatures of real held-out motion
  FrechetReference mu;        // the caller's features of the same motion (may be unfitted)
  at::Tensor nearest_a;       // CanonicalPoseSet of reference set A (e.g. training windows)
  at::Tensor nearest_b;       // ... of reference set B (e.g. validation windows)
};

// `real`: real held-out motions for the FDs; `real_mu` [N, F'] their mu
// (undefined: no mu FD); `a`, `b`: the memorization references.
absl::StatusOr<RealismReference> PrepareRealismReference(const std::vector<at::Tensor>& real, const at::Tensor& real_mu,
                                                         const std::vector<at::Tensor>& a,
                                                         const std::vector<at::Tensor>& b,
                                                         const RealismOptions& options);

struct RealismSummary {
  std::string label;
  int64_t motions = 0;
  double frechet_features = 0.0;
  double frechet_mu = 0.0;  // NaN without mu
  PlausibilitySummary plausibility;
  CoherenceSummary coherence;  // ratio NaN without boundaries
  double diversity = 0.0;      // metres
  MemorizationSummary memorization;
  double seconds = 0.0;  // wall time of EvaluateRealism

  std::string BriefReport() const;
  static std::string MarkdownHeader();
  std::string MarkdownRow() const;
};

absl::StatusOr<RealismSummary> EvaluateRealism(const MotionSet& set, const RealismReference& reference,
                                               const RealismOptions& options);

}  // namespace motionprior::train

#endif  // MOTIONPRIOR_CORE_TRAIN_REALISM_H_
