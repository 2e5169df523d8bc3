// Baseline (a): per-frame pose fitting to point clouds + SLERP
// (core/completion/per_frame_fit.h), on the committed open body model.
#include "core/completion/per_frame_fit.h"

#include <torch/torch.h>

#include <cmath>

#include "core/geometry/chamfer.h"
#include "core/geometry/rotations.h"
#include "core/geometry/surface_sampling.h"
#include "core/model/motion_batch.h"
#include "core/motion/body_motion.h"
#include "core/completion/pose_prior.h"
#include "gtest/gtest.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/support/body_fixtures.h"

namespace motionprior::completion {
namespace {


// A known pose per frame: the root turned by `yaw` (radians), a few joints
// bent clearly (hips, knees, shoulders, elbows), moved off the origin.
motion::BodyMotion KnownPoses(const std::vector<double>& yaw, uint64_t seed) {
  torch::manual_seed(seed);
  const int64_t frames = static_cast<int64_t>(yaw.size());
  torch::Tensor axis_angle = torch::zeros({frames, 20, 3});
  axis_angle.select(1, 0).select(1, 1).copy_(torch::tensor(yaw, torch::kDouble).to(torch::kFloat));
  // Modelled-joint order 0..9, 12..21: 1/2 hips, 4/5 knees, 15/16 shoulders, 17/18 elbows.
  for (int64_t j : {1, 2, 4, 5, 15, 16, 17, 18}) {
    axis_angle.select(1, j).copy_(0.5 * torch::randn({frames, 3}).clamp(-1.5, 1.5));
  }
  motion::BodyMotion m;
  m.rotations = geometry::MatrixToSixD(geometry::AxisAngleToMatrix(axis_angle));
  m.translation = torch::tensor({0.7f, 0.05f, -1.2f}).repeat({frames, 1}) + 0.3 * torch::randn({frames, 3});
  m.betas = torch::zeros({testing::OpenBodyModel().num_betas()});
  m.betas.narrow(0, 0, 3).copy_(torch::tensor({0.8f, -0.5f, 0.3f}));
  m.timestamps = torch::arange(frames, torch::kFloat) * 0.2;
  return m;
}

torch::Tensor Vertices(const motion::BodyMotion& m) {
  return testing::OpenBodyModel()
      .Forward(m.betas.unsqueeze(0), motion::ModelledToSmplRotations(m.rotations).unsqueeze(0),
               m.translation.unsqueeze(0))
      .vertices[0];
}

PointCloudSequence DenseClouds(const motion::BodyMotion& m, int64_t points, uint64_t seed) {
  geometry::SurfaceSamplingOptions sampling;
  sampling.points_per_frame = points;
  sampling.seed = seed;
  absl::StatusOr<at::Tensor> sampled = geometry::SampleSurface(Vertices(m), testing::OpenBodyModel().data().faces, sampling);
  EXPECT_TRUE(sampled.ok()) << sampled.status();
  PointCloudSequence clouds;
  for (int64_t f = 0; f < m.num_frames(); ++f) {
    clouds.points.push_back((*sampled)[f].contiguous());
    clouds.timestamps.push_back(m.timestamps[f].item<double>());
  }
  return clouds;
}

// Mean over frames of the symmetric Chamfer (mm) between two motions' meshes.
double MeshChamferMm(const motion::BodyMotion& a, const motion::BodyMotion& b) {
  const torch::Tensor va = Vertices(a), vb = Vertices(b);
  std::vector<at::Tensor> frames;
  for (int64_t f = 0; f < va.size(0); ++f) frames.push_back(va[f]);
  absl::StatusOr<geometry::PointCloudChamfer> chamfer = geometry::PointCloudChamfer::Create(frames);
  EXPECT_TRUE(chamfer.ok()) << chamfer.status();
  return chamfer->Distance(vb).mean().item<double>() * 1000.0;
}

double AngleDifference(double a, double b) { return std::abs(std::remainder(a - b, 2 * M_PI)); }

// The Chamfer (mm) of the true poses against their own clouds: the floor any
// fit reaches (the mesh's vertices are ~1.5 cm apart, the points lie on its
// triangles).
double FloorChamferMm(const motion::BodyMotion& truth, const PointCloudSequence& clouds) {
  absl::StatusOr<geometry::PointCloudChamfer> chamfer = geometry::PointCloudChamfer::Create(clouds.points);
  EXPECT_TRUE(chamfer.ok()) << chamfer.status();
  return chamfer->Distance(Vertices(truth)).mean().item<double>() * 1000.0;
}

// Dense clouds of known poses, two of them facing away from +Z (one nearly
// backwards): the fit finds every heading and the mesh comes back to a few
// millimetres.
TEST(PerFrameFitTest, RecoversKnownPosesFromDenseClouds) {
  const motion::BodyMotion truth = KnownPoses({0.3, 2.9, -1.7}, 1);
  const PointCloudSequence clouds = DenseClouds(truth, 5000, 7);
  PerFrameFitOptions options;
  // These frames are unrelated poses, not a motion: their headings jump by
  // up to 150 degrees, which the sequence-level heading choice would resist.
  options.heading_continuity_weight = 0.0;
  int64_t last_iteration = 0, calls = 0;
  options.progress = [&](const PerFrameFitProgress& p) {
    if (p.stage == PerFrameFitProgress::Stage::kFit) {
      EXPECT_EQ(p.iteration, last_iteration + 1);
      last_iteration = p.iteration;
    }
    EXPECT_GE(p.eta_seconds, 0.0);
    ++calls;
  };
  absl::StatusOr<PerFrameFitResult> fit = FitPerFrame(testing::OpenBodyModel(), clouds, options);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_EQ(last_iteration, options.iterations);
  EXPECT_EQ(calls, options.iterations + options.search_iterations);
  ASSERT_TRUE(motion::ValidateBodyMotion(fit->motion).ok());
  EXPECT_EQ(fit->motion.num_frames(), 3);

  const torch::Tensor true_heading = model::RootHeading(truth.rotations.select(1, 0));
  const torch::Tensor fit_heading = model::RootHeading(fit->motion.rotations.select(1, 0));
  for (int64_t f = 0; f < 3; ++f) {
    EXPECT_LT(AngleDifference(true_heading[f].item<double>(), fit_heading[f].item<double>()), 0.25) << "frame " << f;
  }
  // Against the cloud the fit minimized (9.1 mm at the true poses; measured
  // 9.6 mm), and against the true mesh (measured 5.3 mm).
  const double floor = FloorChamferMm(truth, clouds);
  EXPECT_LT(fit->summary.final_chamfer_mm, floor + 2.0) << fit->summary.BriefReport();
  EXPECT_LT(fit->summary.final_chamfer_mm, fit->summary.search_chamfer_mm);
  EXPECT_LT(MeshChamferMm(truth, fit->motion), 8.0) << fit->summary.BriefReport();
}

// Bodies facing backwards: the heading search starts them facing the right
// way (within the 45-degree candidate spacing), and the starts are steady
// from frame to frame.
TEST(PerFrameFitTest, HeadingSearchFindsBackwardFacingBodies) {
  const std::vector<double> yaw = {M_PI - 0.2, M_PI - 0.1, M_PI + 0.1, M_PI + 0.3};
  const motion::BodyMotion truth = KnownPoses(yaw, 2);
  const PointCloudSequence clouds = DenseClouds(truth, 1000, 3);
  PerFrameFitOptions options;
  options.iterations = 20;
  absl::StatusOr<PerFrameFitResult> fit = FitPerFrame(testing::OpenBodyModel(), clouds, options);
  ASSERT_TRUE(fit.ok()) << fit.status();
  ASSERT_EQ(fit->summary.chosen_heading_rad.size(), yaw.size());
  for (size_t f = 0; f < yaw.size(); ++f) {
    EXPECT_LT(AngleDifference(fit->summary.chosen_heading_rad[f], yaw[f]), M_PI / 4) << "frame " << f;
  }
}

// The interpolated motion passes through the fitted frames and interpolates
// between them.
TEST(PerFrameFitTest, CompletePerFrameInterpolatesTheFits) {
  const motion::BodyMotion truth = KnownPoses({0.0, 0.4}, 3);
  const PointCloudSequence clouds = DenseClouds(truth, 1000, 4);
  PerFrameFitOptions options;
  options.iterations = 40;
  options.heading_candidates = 2;
  absl::StatusOr<PerFrameFitResult> fit = FitPerFrame(testing::OpenBodyModel(), clouds, options);
  ASSERT_TRUE(fit.ok()) << fit.status();
  const torch::Tensor times = torch::tensor({0.0, 0.05, 0.1, 0.15, 0.2}, torch::kDouble);
  absl::StatusOr<PerFrameFitResult> completed = CompletePerFrame(testing::OpenBodyModel(), clouds, times, options);
  ASSERT_TRUE(completed.ok()) << completed.status();
  const motion::BodyMotion* out = &completed->motion;
  ASSERT_EQ(out->num_frames(), 5);
  EXPECT_NEAR(completed->summary.final_chamfer_mm, fit->summary.final_chamfer_mm, 1e-6);  // deterministic
  EXPECT_TRUE(torch::allclose(out->translation[0], fit->motion.translation[0], 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(out->translation[4], fit->motion.translation[1], 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(out->translation[2], 0.5 * (fit->motion.translation[0] + fit->motion.translation[1]),
                              1e-5, 1e-5));
  const torch::Tensor heading = model::RootHeading(out->rotations.select(1, 0));
  const torch::Tensor fit_heading = model::RootHeading(fit->motion.rotations.select(1, 0));
  EXPECT_NEAR(heading[2].item<double>(), 0.5 * (fit_heading[0] + fit_heading[1]).item<double>(), 0.05);
}

TEST(PerFrameFitTest, BadInputIsRefusedWithAClearError) {
  const motion::BodyMotion truth = KnownPoses({0.0, 0.1, 0.2}, 4);
  const PointCloudSequence good = DenseClouds(truth, 100, 5);
  PerFrameFitOptions options;

  PointCloudSequence empty_frame = good;
  empty_frame.points[1] = torch::zeros({0, 3});
  absl::Status status = FitPerFrame(testing::OpenBodyModel(), empty_frame, options).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("points[1]"), std::string::npos) << status;

  PointCloudSequence nan_point = good;
  nan_point.points[2] = nan_point.points[2].clone();
  nan_point.points[2][17][1] = std::nanf("");
  status = FitPerFrame(testing::OpenBodyModel(), nan_point, options).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("point 17"), std::string::npos) << status;

  PointCloudSequence unsorted = good;
  unsorted.timestamps[2] = unsorted.timestamps[1];
  status = FitPerFrame(testing::OpenBodyModel(), unsorted, options).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("timestamps[2]"), std::string::npos) << status;

  CompletionLimits limits;
  limits.max_points_per_frame = 50;
  status = FitPerFrame(testing::OpenBodyModel(), good, options, limits).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kResourceExhausted) << status;

  PerFrameFitOptions bad_options;
  bad_options.iterations = 0;
  status = FitPerFrame(testing::OpenBodyModel(), good, bad_options).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("iterations"), std::string::npos) << status;
  bad_options = {};
  bad_options.pose_weight = -1;
  status = FitPerFrame(testing::OpenBodyModel(), good, bad_options).status();
  EXPECT_NE(status.message().find("pose_weight"), std::string::npos) << status;
}

TEST(PerFrameFitTest, CancellationEndsTheFit) {
  const motion::BodyMotion truth = KnownPoses({0.0, 0.1}, 5);
  const PointCloudSequence clouds = DenseClouds(truth, 100, 6);
  PerFrameFitOptions options;
  int64_t steps = 0;
  options.progress = [&](const PerFrameFitProgress&) { ++steps; };
  options.cancelled = [&] { return steps >= 3; };
  const absl::Status status = FitPerFrame(testing::OpenBodyModel(), clouds, options).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kCancelled) << status;
  EXPECT_EQ(steps, 3);
}

// The Gaussian pose prior: zero at the mean, about the dimension on average
// over its own data (less: the variance floor), far larger for a pose the
// data never shows, with a gradient for the fit.
TEST(PosePriorTest, ScoresPosesByTheirDistanceFromTheData) {
  std::vector<motion::BodyMotion> clips;
  for (uint64_t seed = 1; seed <= 3; ++seed) clips.push_back(testing::SyntheticMotion(600, 30.0, seed));
  absl::StatusOr<GaussianPosePrior> prior = FitGaussianPosePrior(clips);
  ASSERT_TRUE(prior.ok()) << prior.status();
  EXPECT_EQ(prior->frames, 1800);
  const torch::Tensor data = torch::cat({clips[0].rotations, clips[1].rotations, clips[2].rotations});
  const double mean_energy = prior->Energy(data).mean().item<double>();
  EXPECT_GT(mean_energy, 5.0);
  EXPECT_LT(mean_energy, 114.0 + 1e-3);
  torch::Tensor at_mean = data.narrow(0, 0, 1).clone();
  at_mean.narrow(1, 1, 19).copy_(prior->mean.reshape({1, 19, 6}));
  EXPECT_LT(prior->Energy(at_mean).item<double>(), 1e-6);
  // Both knees bent backwards by 90 degrees.
  torch::Tensor bent = data.narrow(0, 0, 1).clone();
  const torch::Tensor backwards = geometry::MatrixToSixD(geometry::AxisAngleToMatrix(torch::tensor({-1.57f, 0.0f, 0.0f})));
  bent[0][4].copy_(backwards);
  bent[0][5].copy_(backwards);
  bent.requires_grad_(true);
  const torch::Tensor energy = prior->Energy(bent).sum();
  EXPECT_GT(energy.item<double>(), 20.0 * mean_energy);  // measured 41x
  energy.backward();
  EXPECT_TRUE(torch::isfinite(bent.grad()).all().item<bool>());
  EXPECT_GT(bent.grad().abs().sum().item<double>(), 0.0);
  EXPECT_DOUBLE_EQ(bent.grad()[0][0].abs().sum().item<double>(), 0.0);  // the root is free

  EXPECT_EQ(FitGaussianPosePrior({testing::SyntheticMotion(100, 30.0, 1)}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace motionprior::completion
