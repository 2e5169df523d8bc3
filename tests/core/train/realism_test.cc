// The realism metrics (core/train/realism.h) on synthetic motions whose
// answers are known in closed form: Frechet distances of equal and shifted
// sets, a sliding and a planted foot, a body under the floor, jerks at the
// boundaries, identical and moved copies, a sample next to one reference set.
#include "core/train/realism.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <array>
#include <cmath>
#include <random>

#include "core/body/smpl_skeleton.h"

namespace motionprior::train {
namespace {

constexpr double kFps = 30.0;

// A standing body (metres, facing +Z, lowest foot joint 2 cm above y = 0).
const std::array<std::array<double, 3>, 22> kStanding = {{
    {0, 0.95, 0},   {0.09, 0.88, 0}, {-0.09, 0.88, 0},   {0, 1.05, 0},        {0.1, 0.5, 0},      {-0.1, 0.5, 0},
    {0, 1.18, 0},   {0.1, 0.08, 0},  {-0.1, 0.08, 0},    {0, 1.25, 0},        {0.11, 0.02, 0.12}, {-0.11, 0.02, 0.12},
    {0, 1.45, 0},   {0.08, 1.4, 0},  {-0.08, 1.4, 0},    {0, 1.6, 0.03},      {0.18, 1.4, 0},     {-0.18, 1.4, 0},
    {0.2, 1.12, 0}, {-0.2, 1.12, 0}, {0.22, 0.86, 0.05}, {-0.22, 0.86, 0.05},
}};

// `frames` copies of the standing body, [T, 22, 3] double.
at::Tensor Standing(int64_t frames) {
  at::Tensor pose = torch::empty({22, 3}, torch::kDouble);
  for (int j = 0; j < 22; ++j) {
    for (int a = 0; a < 3; ++a) pose[j][a] = kStanding[j][a];
  }
  return pose.unsqueeze(0).repeat({frames, 1, 1});
}

// Time of each frame, [T, 1, 1] seconds.
at::Tensor Times(int64_t frames) { return (torch::arange(frames, torch::kDouble) / kFps).view({frames, 1, 1}); }

// The whole body moved by `offset(t)` [T, 3].
at::Tensor Moved(const at::Tensor& joints, const at::Tensor& offset) { return joints + offset.unsqueeze(1); }

// Arms swinging forward and back (amplitude `amplitude` metres, `hz`) while
// walking forward at `speed`: a family of motions to draw sets from.
at::Tensor Swinging(int64_t frames, double amplitude, double hz, double phase, double speed) {
  at::Tensor joints = Standing(frames);
  const at::Tensor t = Times(frames).view({frames});
  const at::Tensor swing = amplitude * torch::sin(2 * M_PI * hz * t + phase);
  for (int64_t j : {body::kLeftWrist, body::kLeftElbow}) joints.select(1, j).select(1, 2) += swing;
  for (int64_t j : {body::kRightWrist, body::kRightElbow}) joints.select(1, j).select(1, 2) -= swing;
  joints.select(2, 2) += (speed * t).view({frames, 1});
  return joints;
}

std::vector<at::Tensor> SwingingSet(int count, double amplitude_scale, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<at::Tensor> out;
  for (int i = 0; i < count; ++i) {
    out.push_back(Swinging(121, amplitude_scale * (0.05 + 0.2 * unit(rng)), 0.5 + 1.5 * unit(rng), 2 * M_PI * unit(rng),
                           1.5 * unit(rng)));
  }
  return out;
}

// Turned by `angle` about +Y.
at::Tensor Turned(const at::Tensor& joints, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  at::Tensor r = torch::tensor({c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c}, torch::kDouble).view({3, 3});
  return joints.matmul(r.t());
}

TEST(RealismTest, GaussianFrechetDistanceMatchesTheClosedFormForDiagonalCovariances) {
  // FD = |dm|^2 + sum (sigma_a - sigma_b)^2 when the covariances commute.
  const at::Tensor ma = torch::tensor({0.0, 1.0}, torch::kDouble), mb = torch::tensor({3.0, 1.0}, torch::kDouble);
  const at::Tensor sa = torch::diag(torch::tensor({1.0, 4.0}, torch::kDouble));
  const at::Tensor sb = torch::diag(torch::tensor({4.0, 9.0}, torch::kDouble));
  auto fd = GaussianFrechetDistance(ma, sa, mb, sb);
  ASSERT_TRUE(fd.ok()) << fd.status();
  EXPECT_NEAR(*fd, 9.0 + 1.0 + 1.0, 1e-9);
  EXPECT_FALSE(GaussianFrechetDistance(ma, sa, mb, torch::eye(3, torch::kDouble)).ok());
}

TEST(RealismTest, FrechetDistanceOfASetWithItselfIsZeroAndGrowsWithAShift) {
  torch::manual_seed(3);
  const at::Tensor x = torch::randn({200, 5}, torch::kDouble);
  FrechetOptions options;
  options.standardize = false;
  auto same = FrechetDistance(x, x, options);
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_LT(*same, 1e-8);
  // A pure shift only moves the mean: FD = |shift|^2 = 5 * 0.5^2.
  auto shifted = FrechetDistance(x, x + 0.5, options);
  ASSERT_TRUE(shifted.ok());
  EXPECT_NEAR(*shifted, 1.25, 1e-6);
  auto further = FrechetDistance(x, x + 1.0, options);
  ASSERT_TRUE(further.ok());
  EXPECT_NEAR(*further, 5.0, 1e-6);
  // Standardized and projected on 2 principal axes: still 0 for the same set.
  options.standardize = true;
  options.components = 2;
  auto projected = FrechetDistance(x, x, options);
  ASSERT_TRUE(projected.ok()) << projected.status();
  EXPECT_LT(*projected, 1e-8);
  options.components = 6;
  auto too_many = FrechetDistance(x, x, options);
  EXPECT_EQ(too_many.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(too_many.status().message().find("components"), std::string::npos) << too_many.status();
}

TEST(RealismTest, MotionFeatureDistanceIsZeroForTheSameSetAndGrowsWithTheArmSwing) {
  RealismOptions options;
  auto reference = MotionSetFeatures(SwingingSet(48, 1.0, 1), options);
  ASSERT_TRUE(reference.ok()) << reference.status();
  ASSERT_EQ(reference->size(1), static_cast<int64_t>(MotionFeatureNames().size()));
  ASSERT_TRUE(torch::isfinite(*reference).all().item<bool>());
  auto fitted = FitFrechetReference(*reference, options.feature_frechet);
  ASSERT_TRUE(fitted.ok()) << fitted.status();
  auto same = FrechetDistanceTo(*fitted, *reference);
  ASSERT_TRUE(same.ok());
  EXPECT_LT(*same, 1e-6);
  double previous = *same;
  for (double scale : {1.5, 2.5}) {
    auto features = MotionSetFeatures(SwingingSet(48, scale, 1), options);
    ASSERT_TRUE(features.ok());
    auto fd = FrechetDistanceTo(*fitted, *features);
    ASSERT_TRUE(fd.ok());
    EXPECT_GT(*fd, previous + 1.0) << "arm swing x" << scale;
    previous = *fd;
  }
}

TEST(RealismTest, MotionFeaturesAreMirrorAndHeadingInvariant) {
  const at::Tensor motion = Swinging(90, 0.2, 1.0, 0.3, 1.0);
  // Mirror: x -> -x and left/right joints swapped.
  std::vector<int64_t> mirror(22);
  for (int64_t j = 0; j < 22; ++j) mirror[j] = body::SmplMirrorJoints()[j];
  at::Tensor mirrored = motion.index_select(1, torch::tensor(mirror, torch::kLong)).clone();
  mirrored.select(2, 0) *= -1;
  RealismOptions options;
  auto a = MotionFeatures(motion, options);
  auto b = MotionFeatures(mirrored, options);
  auto c = MotionFeatures(Turned(motion, 1.1) + torch::tensor({3.0, 0.0, -2.0}, torch::kDouble), options);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok()) << a.status();
  EXPECT_TRUE(torch::allclose(*a, *b, 1e-7, 1e-7)) << (*a - *b);
  EXPECT_TRUE(torch::allclose(*a, *c, 1e-7, 1e-7)) << (*a - *c);
}

TEST(RealismTest, FootSlidingOnTheFloorSkatesAtItsSpeedAndAPlantedFootNotAtAll) {
  RealismOptions options;
  const int64_t frames = 61;
  // The whole body slides along +X at 1 m/s, feet on the floor.
  at::Tensor offset = torch::zeros({frames, 3}, torch::kDouble);
  offset.select(1, 0) = Times(frames).view({frames});
  auto sliding = MeasurePlausibility({Moved(Standing(frames), offset)}, options);
  ASSERT_TRUE(sliding.ok()) << sliding.status();
  EXPECT_NEAR(sliding->foot_skating, 1.0, 1e-9);
  EXPECT_NEAR(sliding->contact_fraction, 1.0, 1e-12);

  auto planted = MeasurePlausibility({Standing(frames)}, options);
  ASSERT_TRUE(planted.ok());
  EXPECT_NEAR(planted->foot_skating, 0.0, 1e-12);

  // One foot planted, the other swinging up to 30 cm and forward at 2 m/s:
  // only the frames near the bottom of the swing are contact, and there the
  // swinging toe moves; the mean stays well under the swing speed.
  at::Tensor walking = Standing(frames);
  const at::Tensor t = Times(frames).view({frames});
  const at::Tensor lift = 0.15 * (1 - torch::cos(2 * M_PI * t));
  for (int64_t j : {body::kRightAnkle, body::kRightFoot}) {
    walking.select(1, j).select(1, 1) += lift;
    walking.select(1, j).select(1, 2) += 2.0 * t;
  }
  auto walk = MeasurePlausibility({walking}, options);
  ASSERT_TRUE(walk.ok());
  EXPECT_GT(walk->foot_skating, 0.05);
  EXPECT_LT(walk->foot_skating, 1.0);
  EXPECT_LT(walk->contact_fraction, 0.9);
}

TEST(RealismTest, PenetrationIsTheDepthOfTheLowestFootJointBelowTheFloor) {
  RealismOptions options;
  options.floor_height = 0.0;
  const int64_t frames = 31;
  // Lowest foot joint at y = 0.02; moved down 5 cm it is 3 cm under the floor.
  at::Tensor down = torch::zeros({frames, 3}, torch::kDouble);
  down.select(1, 1).fill_(-0.05);
  auto sunk = MeasurePlausibility({Moved(Standing(frames), down)}, options);
  ASSERT_TRUE(sunk.ok()) << sunk.status();
  EXPECT_NEAR(sunk->penetration, 0.03, 1e-9);
  EXPECT_NEAR(sunk->penetrating_fraction, 1.0, 1e-12);
  EXPECT_EQ(sunk->floating, 0.0);
  auto standing = MeasurePlausibility({Standing(frames)}, options);
  ASSERT_TRUE(standing.ok());
  EXPECT_EQ(standing->penetration, 0.0);
  EXPECT_EQ(standing->penetrating_fraction, 0.0);
  EXPECT_NEAR(standing->floating, 0.02, 1e-12);  // the toe joints 2 cm above y = 0

  // The floor of real motion: the median of each motion's lowest foot joint.
  std::vector<at::Tensor> motions;
  for (double dy : {-0.01, 0.0, 0.03}) motions.push_back(Standing(5) + torch::tensor({0.0, dy, 0.0}, torch::kDouble));
  auto floor = EstimateFloorHeight(motions, options);
  ASSERT_TRUE(floor.ok());
  EXPECT_NEAR(*floor, 0.02, 1e-12);
}

TEST(RealismTest, AJointJumpingAMetreInOneFrameIsTheOnlyVelocityOutlier) {
  RealismOptions options;
  const int64_t frames = 41;
  at::Tensor motion = Standing(frames);
  motion.narrow(0, 20, frames - 20).select(1, body::kLeftWrist).select(1, 0) += 1.0;  // 30 m/s between 19 and 20
  auto result = MeasurePlausibility({motion}, options);
  ASSERT_TRUE(result.ok());
  EXPECT_NEAR(result->velocity_outlier_fraction, 1.0 / (22 * (frames - 1)), 1e-12);
  EXPECT_NEAR(result->max_joint_speed, 30.0, 1e-9);
}

TEST(RealismTest, JerksAtThePrimitiveBoundariesRaiseTheBoundaryRatio) {
  RealismOptions options;
  const int64_t frames = 121;  // 4 s
  const std::vector<double> boundaries = EqualSegmentBoundaries(4.0, 8);
  ASSERT_EQ(boundaries.size(), 7u);
  EXPECT_DOUBLE_EQ(boundaries[0], 0.5);
  // Constant acceleration: boundaries are not special, ratio 1.
  const at::Tensor t = Times(frames).view({frames});
  at::Tensor smooth = torch::zeros({frames, 3}, torch::kDouble);
  smooth.select(1, 0) = 0.5 * t * t;
  auto even = MeasureBoundaryCoherence({Moved(Standing(frames), smooth)}, {boundaries}, options);
  ASSERT_TRUE(even.ok()) << even.status();
  EXPECT_NEAR(even->ratio, 1.0, 1e-6);
  EXPECT_NEAR(even->inside_acceleration, 1.0, 1e-6);
  // The same plus a velocity that flips between +-0.5 m/s at each boundary.
  at::Tensor jerky = smooth.clone();
  const at::Tensor segment = torch::floor(t / 0.5);
  const at::Tensor phase = t - 0.5 * segment;
  const at::Tensor sign = 1 - 2 * torch::remainder(segment, 2);
  // Triangle wave: integral of the alternating velocity.
  jerky.select(1, 2) = 0.25 * (1 - sign) / 2 + sign * 0.5 * phase;
  auto jerks = MeasureBoundaryCoherence({Moved(Standing(frames), jerky)}, {boundaries}, options);
  ASSERT_TRUE(jerks.ok());
  EXPECT_GT(jerks->ratio, 2.0) << jerks->boundary_acceleration << " / " << jerks->inside_acceleration;
  EXPECT_GT(jerks->boundary_frames, 0);
  EXPECT_GT(jerks->inside_frames, jerks->boundary_frames);

  auto mismatched = MeasureBoundaryCoherence({Standing(frames), Standing(frames)}, {boundaries}, options);
  EXPECT_EQ(mismatched.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(mismatched.status().message().find("boundaries"), std::string::npos);
}

TEST(RealismTest, DiversityIsZeroForCopiesAndIgnoresWhereAndWhichWayTheyFace) {
  RealismOptions options;
  const at::Tensor motion = Swinging(121, 0.2, 1.0, 0.0, 1.0);
  auto copies = MeanPairwiseDistance({motion, motion, motion}, options);
  ASSERT_TRUE(copies.ok()) << copies.status();
  EXPECT_NEAR(*copies, 0.0, 1e-12);
  // Moved and turned: the same canonical poses.
  auto moved =
      MeanPairwiseDistance({motion, Turned(motion, 2.0) + torch::tensor({5.0, 0.0, 1.0}, torch::kDouble)}, options);
  ASSERT_TRUE(moved.ok());
  EXPECT_NEAR(*moved, 0.0, 1e-9);
  // One joint of 22 raised by 22 cm: a mean per-joint distance of 1 cm.
  at::Tensor raised = motion.clone();
  raised.select(1, body::kHead).select(1, 1) += 0.22;
  auto different = MeanPairwiseDistance({motion, raised}, options);
  ASSERT_TRUE(different.ok());
  EXPECT_NEAR(*different, 0.01, 1e-9);
  EXPECT_FALSE(MeanPairwiseDistance({motion}, options).ok());
}

TEST(RealismTest, MemorizationFindsTheNearerReferenceSet) {
  RealismOptions options;
  const std::vector<at::Tensor> a = SwingingSet(10, 1.0, 11);
  const std::vector<at::Tensor> b = SwingingSet(10, 1.0, 12);
  auto canonical_a = CanonicalPoseSet(a, options.resample_frames);
  auto canonical_b = CanonicalPoseSet(b, options.resample_frames);
  ASSERT_TRUE(canonical_a.ok() && canonical_b.ok());
  // Samples: copies of A's motions, moved and turned, with a little noise.
  torch::manual_seed(4);
  std::vector<at::Tensor> samples;
  for (int i = 0; i < 4; ++i) {
    samples.push_back(Turned(a[i], 0.5 * i) + 0.0002 * torch::randn_like(a[i]));
  }
  auto result = MeasureMemorization(samples, *canonical_a, *canonical_b, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_LT(result->nearest_a, 0.001);
  EXPECT_GT(result->nearest_b, 2 * result->nearest_a);
  EXPECT_EQ(result->fraction_nearer_a, 1.0);
  auto swapped = MeasureMemorization(samples, *canonical_b, *canonical_a, options);
  ASSERT_TRUE(swapped.ok());
  EXPECT_EQ(swapped->fraction_nearer_a, 0.0);
}

TEST(RealismTest, EvaluateRealismOfTheReferenceItselfAndClearErrors) {
  RealismOptions options;
  const std::vector<at::Tensor> real = SwingingSet(40, 1.0, 21);
  const at::Tensor mu = torch::randn({40, 64}, torch::kDouble);
  auto reference = PrepareRealismReference(real, mu, SwingingSet(20, 1.0, 22), real, options);
  ASSERT_TRUE(reference.ok()) << reference.status();
  MotionSet set{"real", real, std::vector<std::vector<double>>(real.size(), EqualSegmentBoundaries(4.0, 8)), mu};
  auto summary = EvaluateRealism(set, *reference, options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_LT(summary->frechet_features, 1e-6);
  EXPECT_LT(summary->frechet_mu, 1e-6);
  EXPECT_NEAR(summary->memorization.nearest_b, 0.0, 1e-12);  // B is the set itself
  EXPECT_GT(summary->diversity, 0.0);
  EXPECT_NE(summary->MarkdownRow().find("| real | 40 |"), std::string::npos) << summary->MarkdownRow();

  set.joints[3] = torch::zeros({121, 24, 3}, torch::kDouble);
  auto bad_shape = EvaluateRealism(set, *reference, options);
  EXPECT_EQ(bad_shape.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad_shape.status().message().find("motion 3"), std::string::npos) << bad_shape.status();
  EXPECT_NE(bad_shape.status().message().find("[T, 22, 3]"), std::string::npos) << bad_shape.status();

  options.contact_height = 0;
  auto bad_option = MeasurePlausibility(real, options);
  EXPECT_NE(bad_option.status().message().find("contact_height"), std::string::npos) << bad_option.status();
}

}  // namespace
}  // namespace motionprior::train
