// The completion evaluation (core/completion/completion_evaluation.h): window
// choice, observations, the mesh Chamfer error, a whole (small) evaluation
// with the per-frame baseline, the tables and the picture, and which clouds a
// column gets.
#include "core/completion/completion_evaluation.h"

#include <torch/torch.h>

#include <cmath>
#include <map>
#include <memory>
#include <sstream>
#include <string>

#include "absl/strings/str_format.h"
#include "core/completion/synthetic_clouds.h"
#include "core/geometry/chamfer.h"
#include "gtest/gtest.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/support/body_fixtures.h"

namespace motionprior::completion {
namespace {

const std::string kBodyPath = std::string(MOTIONPRIOR_SOURCE_DIR) + "/models/open_body.npz";

std::vector<motion::BodyMotion> SomeClips() {
  return {testing::SyntheticMotion(90, 30.0, 1),    // 2.97 s: too short for 4 s windows
          testing::SyntheticMotion(200, 30.0, 2),   // 6.6 s
          testing::SyntheticMotion(400, 60.0, 3)};  // 6.65 s at another rate
}

TEST(CompletionEvaluationTest, WindowsHaveTheRequestedLengthAndRate) {
  CompletionEvaluationOptions options;
  options.num_clips = 3;
  options.seed = 5;
  absl::StatusOr<std::vector<motion::BodyMotion>> windows = SelectEvaluationClips(SomeClips(), options);
  ASSERT_TRUE(windows.ok()) << windows.status();
  ASSERT_EQ(windows->size(), 3u);
  for (const motion::BodyMotion& w : *windows) {
    ASSERT_TRUE(motion::ValidateBodyMotion(w).ok());
    EXPECT_EQ(w.num_frames(), 121) << w.name;  // 4 s at 30 fps, both ends included
    EXPECT_NEAR(w.timestamps[0].item<double>(), 0.0, 1e-9);
    EXPECT_NEAR(w.duration(), 4.0, 1e-4);
    EXPECT_EQ(w.name.rfind("synthetic_1@", 0), std::string::npos) << "the 3 s clip cannot hold a 4 s window";
  }
  // Two eligible clips for three windows: the third reuses a clip at another start.
  EXPECT_NE((*windows)[0].name, (*windows)[2].name);
  // Same seed, same windows; another seed, other windows.
  absl::StatusOr<std::vector<motion::BodyMotion>> again = SelectEvaluationClips(SomeClips(), options);
  ASSERT_TRUE(again.ok());
  for (size_t i = 0; i < windows->size(); ++i) {
    EXPECT_EQ((*windows)[i].name, (*again)[i].name);
    EXPECT_TRUE(torch::equal((*windows)[i].rotations, (*again)[i].rotations));
  }
  options.seed = 6;
  absl::StatusOr<std::vector<motion::BodyMotion>> other = SelectEvaluationClips(SomeClips(), options);
  ASSERT_TRUE(other.ok());
  bool differs = false;
  for (size_t i = 0; i < windows->size(); ++i) differs |= (*windows)[i].name != (*other)[i].name;
  EXPECT_TRUE(differs);

  options.clip_seconds = 10.0;
  EXPECT_EQ(SelectEvaluationClips(SomeClips(), options).status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST(CompletionEvaluationTest, ObservationsAreSeededSamplesOfTheTruthAtTheInputRate) {
  const motion::BodyMotion truth = testing::SyntheticMotion(121, 30.0, 4);
  const ObservationCell cell{500, 5.0};
  absl::StatusOr<PointCloudSequence> clouds = SampleObservations(testing::OpenBodyModel(), truth, cell, 0.0, 11);
  ASSERT_TRUE(clouds.ok()) << clouds.status();
  ASSERT_EQ(clouds->points.size(), 21u);  // 0, 0.2, ..., 4.0 s
  for (size_t f = 0; f < clouds->points.size(); ++f) {
    EXPECT_NEAR(clouds->timestamps[f], 0.2 * f, 1e-12);
    EXPECT_EQ(clouds->points[f].size(0), 500);
  }
  // A window cut later in a clip: float32 times span a hair under 4 s, and
  // the cloud at its end is still there (41 at 10 fps, not 40).
  motion::BodyMotion later = truth;
  later.timestamps = (truth.timestamps.to(torch::kFloat) + 13.37f).to(torch::kFloat);
  ASSERT_LT(later.duration(), 4.0);
  absl::StatusOr<PointCloudSequence> at_ten = SampleObservations(testing::OpenBodyModel(), later, {100, 10.0}, 0.0, 11);
  ASSERT_TRUE(at_ten.ok()) << at_ten.status();
  EXPECT_EQ(at_ten->points.size(), 41u);
  // Noise-free points lie on the frame's mesh: within an edge length of its
  // vertices (the mesh's vertices are ~1.5 cm apart).
  absl::StatusOr<at::Tensor> vertices = MotionVertices(testing::OpenBodyModel(), truth);
  ASSERT_TRUE(vertices.ok());
  const torch::Tensor frame_6 = (*vertices)[6];  // t = 0.2 s: observation 1
  const torch::Tensor nearest = torch::cdist(clouds->points[1], frame_6).amin(1);
  EXPECT_LT(nearest.mean().item<double>(), 0.012);
  EXPECT_LT(nearest.max().item<double>(), 0.06);
  const torch::Tensor elsewhere = torch::cdist(clouds->points[1], (*vertices)[60]).amin(1);
  EXPECT_GT(elsewhere.mean().item<double>(), nearest.mean().item<double>());

  absl::StatusOr<PointCloudSequence> same = SampleObservations(testing::OpenBodyModel(), truth, cell, 0.0, 11);
  absl::StatusOr<PointCloudSequence> noisy = SampleObservations(testing::OpenBodyModel(), truth, cell, 0.01, 11);
  ASSERT_TRUE(same.ok() && noisy.ok());
  EXPECT_TRUE(torch::equal(same->points[3], clouds->points[3]));
  // Noise moves the points off the surface (the noisy draw is another sample,
  // so compare distances to the mesh, not points).
  const double noisy_nearest = torch::cdist(noisy->points[1], frame_6).amin(1).mean().item<double>();
  EXPECT_GT(noisy_nearest, nearest.mean().item<double>() + 0.004);
}

TEST(CompletionEvaluationTest, MeshChamferIsZeroForTheTruthAndGrowsWithAnOffset) {
  const motion::BodyMotion truth = testing::SyntheticMotion(10, 30.0, 5);
  absl::StatusOr<at::Tensor> zero = MeshChamferPerFrameMm(testing::OpenBodyModel(), truth, truth);
  ASSERT_TRUE(zero.ok()) << zero.status();
  ASSERT_EQ(zero->size(0), 10);
  EXPECT_LT(zero->abs().max().item<double>(), 1e-3);

  motion::BodyMotion shifted = truth;
  std::vector<double> errors;
  for (double offset : {0.005, 0.02, 0.08}) {
    shifted.translation = truth.translation + torch::tensor({static_cast<float>(offset), 0.0f, 0.0f});
    absl::StatusOr<at::Tensor> e = MeshChamferPerFrameMm(testing::OpenBodyModel(), shifted, truth);
    ASSERT_TRUE(e.ok());
    errors.push_back(e->mean().item<double>());
    EXPECT_LE(errors.back(), offset * 1000.0 + 1e-3);  // no vertex is further from its own copy
  }
  EXPECT_GT(errors[0], 0.5);
  EXPECT_LT(errors[0], errors[1]);
  EXPECT_LT(errors[1], errors[2]);
  EXPECT_GT(errors[2], 20.0);  // well beyond the vertex spacing

  shifted = testing::SyntheticMotion(9, 30.0, 5);
  EXPECT_EQ(MeshChamferPerFrameMm(testing::OpenBodyModel(), shifted, truth).status().code(), absl::StatusCode::kInvalidArgument);
}

// A whole evaluation, small: one 2 s window, two cells, the per-frame
// baseline with and without its heading search.
TEST(CompletionEvaluationTest, EvaluatesMethodsAndWritesTablesAndAPicture) {
  CompletionEvaluationOptions options;
  options.num_clips = 1;
  options.clip_seconds = 2.0;
  options.points_per_frame = {300};
  options.input_fps = {2.0, 5.0};
  options.keep_cell = ObservationCell{300, 2.0};
  int64_t progress_calls = 0;
  options.progress = [&](const ObservationRun& run) {
    ++progress_calls;
    EXPECT_EQ(run.runs_done, progress_calls);
    EXPECT_EQ(run.runs_total, 4);
  };
  absl::StatusOr<std::vector<motion::BodyMotion>> clips = SelectEvaluationClips(SomeClips(), options);
  ASSERT_TRUE(clips.ok()) << clips.status();
  PerFrameFitOptions quick;
  quick.iterations = 30;
  quick.search_iterations = 5;
  PerFrameFitOptions no_search = quick;
  no_search.heading_candidates = 1;
  const std::vector<CompletionMethod> methods = {PerFrameFitMethod("search", &testing::OpenBodyModel(), quick),
                                                 PerFrameFitMethod("no search", &testing::OpenBodyModel(), no_search)};
  absl::StatusOr<CompletionEvaluationSummary> summary = EvaluateCompletion(testing::OpenBodyModel(), *clips, methods, options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(progress_calls, 4);
  ASSERT_EQ(summary->runs.size(), 4u);
  for (const ObservationRun& run : summary->runs) {
    EXPECT_GT(run.chamfer_mm, 1.0) << run.report;
    EXPECT_LT(run.chamfer_mm, 150.0) << run.report;
    EXPECT_GT(run.seconds, 0.0);
    EXPECT_GE(run.wrong_facing_fraction, 0.0);
    EXPECT_LE(run.wrong_facing_fraction, 1.0);
    EXPECT_FALSE(run.report.empty());
  }
  EXPECT_DOUBLE_EQ(summary->MeanChamferMm("search", {300, 5.0}), summary->runs[2].chamfer_mm);
  EXPECT_TRUE(std::isnan(summary->MeanChamferMm("search", {1000, 5.0})));

  const std::string tables = summary->MarkdownTables("search");
  EXPECT_NE(tables.find("| Chamfer (mm) | 300 pts @ 2 fps | 300 pts @ 5 fps |"), std::string::npos) << tables;
  EXPECT_NE(tables.find("| no search / search |"), std::string::npos) << tables;
  EXPECT_NE(tables.find("wall time per clip (s)"), std::string::npos);
  const std::string csv = summary->Csv();
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);  // header + 4 runs
  EXPECT_EQ(csv.rfind("method,clip,clip_name,points_per_frame,input_fps,chamfer_mm", 0), 0u);
  // Nine fields on every row: commas inside the quoted labels and reports do not split them.
  std::istringstream rows(csv);
  for (std::string row; std::getline(rows, row);) {
    int fields = 1;
    bool in_quotes = false;
    for (char ch : row) {
      if (ch == '"') in_quotes = !in_quotes;
      if (ch == ',' && !in_quotes) ++fields;
    }
    EXPECT_EQ(fields, 9) << row;
  }
  EXPECT_NE(csv.find(",\"per-frame fit: "), std::string::npos) << csv;  // each run's report

  ASSERT_TRUE(summary->kept.has_value());
  EXPECT_EQ(summary->kept->methods, (std::vector<std::string>{"search", "no search"}));
  EXPECT_EQ(summary->kept->clouds.points.size(), 5u);  // 2 s at 2 fps
  FigureOptions figure;
  figure.columns = 4;
  figure.cell_width = 60;
  figure.cell_height = 90;
  absl::StatusOr<render::Image> image = RenderCompletionFigure(testing::OpenBodyModel(), *summary->kept, figure);
  ASSERT_TRUE(image.ok()) << image.status();
  EXPECT_EQ(image->width, 4 * 60);
  EXPECT_EQ(image->height, 4 * 90);  // cloud, truth, two results
  // Column 0 shows a cloud (blue-dominant pixels); column 1 is between
  // observations, so its cloud cell stays blank.
  auto blue_pixels = [&](int column) {
    int count = 0;
    for (int y = 0; y < 90; ++y) {
      for (int x = column * 60; x < (column + 1) * 60; ++x) {
        const uint8_t* p = &image->rgb[(static_cast<size_t>(y) * image->width + x) * 3];
        count += p[2] > p[0] + 40;
      }
    }
    return count;
  };
  EXPECT_GT(blue_pixels(0), 50);
  EXPECT_EQ(blue_pixels(1), 0);
}

// The shipped prior, a completer without encoder, and one 2 s window with
// its clouds (300 points at 5 fps), for the methods that use a prior.
class PriorMethodsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto loaded = model::MotionPriorRuntime::Load(
        {.checkpoint = std::string(MOTIONPRIOR_SOURCE_DIR) + "/models/prior.ckpt", .body_model = kBodyPath});
    ASSERT_TRUE(loaded.ok()) << loaded.status();
    runtime_ = std::move(*loaded);
    auto completer = MotionCompleter::Load(runtime_.get(), "");
    ASSERT_TRUE(completer.ok()) << completer.status();
    completer_ = std::move(*completer);
    CompletionEvaluationOptions options;
    options.num_clips = 1;
    options.clip_seconds = 2.0;
    absl::StatusOr<std::vector<motion::BodyMotion>> clips = SelectEvaluationClips(SomeClips(), options);
    ASSERT_TRUE(clips.ok()) << clips.status();
    truth_ = clips->front();
    absl::StatusOr<PointCloudSequence> clouds = SampleObservations(testing::OpenBodyModel(), truth_, {300, 5.0}, 0.005, 1);
    ASSERT_TRUE(clouds.ok()) << clouds.status();
    clouds_ = std::move(*clouds);
  }

  std::unique_ptr<model::MotionPriorRuntime> runtime_;
  std::unique_ptr<MotionCompleter> completer_;
  motion::BodyMotion truth_;
  PointCloudSequence clouds_;
};

TEST_F(PriorMethodsTest, BoundsStartFromTheTruthsOwnLatents) {
  auto encoded = runtime_->Encode(truth_);
  ASSERT_TRUE(encoded.ok()) << encoded.status();
  auto expected = runtime_->Decode(*encoded, truth_.timestamps);
  ASSERT_TRUE(expected.ok()) << expected.status();

  // Both bounds, with no optimization step, give Decode(Encode(truth)).
  CompletionOptions no_steps;
  no_steps.max_iterations = 0;
  for (const CompletionMethod& bound :
       {PriorReconstructionBound("reconstruction", runtime_.get()),
        LatentOptimizationFromTruthBound("from truth", completer_.get(), runtime_.get(), no_steps)}) {
    absl::StatusOr<MethodOutput> out = bound.complete(clouds_, truth_.timestamps, truth_);
    ASSERT_TRUE(out.ok()) << bound.label << ": " << out.status();
    EXPECT_TRUE(torch::allclose(out->motion.rotations, expected->motion.rotations, 1e-4, 1e-4)) << bound.label;
    EXPECT_TRUE(torch::allclose(out->motion.translation, expected->motion.translation, 1e-4, 1e-4)) << bound.label;
  }
  // With steps, the fit from the truth moves towards the clouds.
  CompletionOptions steps;
  steps.max_iterations = 20;
  auto fitted = LatentOptimizationFromTruthBound("from truth", completer_.get(), runtime_.get(), steps)
                    .complete(clouds_, truth_.timestamps, truth_);
  ASSERT_TRUE(fitted.ok()) << fitted.status();
  EXPECT_NE(fitted->report.find("iterate"), std::string::npos) << fitted->report;
  EXPECT_FALSE(torch::allclose(fitted->motion.rotations, expected->motion.rotations, 1e-4, 1e-4));
}

TEST_F(PriorMethodsTest, APerFrameFitCanStartTheLatentOptimization) {
  PerFrameFitOptions quick;
  quick.iterations = 20;
  quick.search_iterations = 5;
  CompletionOptions latent;
  latent.max_iterations = 10;
  const CompletionMethod method =
      LatentOptimizationFromPerFrameFitMethod("from fit", &testing::OpenBodyModel(), quick, completer_.get(), runtime_.get(), latent);
  absl::StatusOr<MethodOutput> out = method.complete(clouds_, truth_.timestamps, truth_);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(out->motion.timestamps.size(0), truth_.timestamps.size(0));
  EXPECT_TRUE(torch::isfinite(out->motion.rotations).all().item<bool>());
  // Both stages ran: the per-frame fit's report, then the latent fit's (one start: the fit's encoding).
  EXPECT_NE(out->report.find("per-frame fit"), std::string::npos) << out->report;
  EXPECT_NE(out->report.find("completion:"), std::string::npos) << out->report;
  absl::StatusOr<at::Tensor> error = MeshChamferPerFrameMm(testing::OpenBodyModel(), out->motion, truth_);
  ASSERT_TRUE(error.ok()) << error.status();
  // On the body, not anywhere (a fit that lost the body is 300+ mm): on this
  // synthetic swinging motion (no real one is at hand in this test), 10 latent
  // steps from a 20-step per-frame fit gave 143 mm with mp-prior-1.1, 160 with 2.0.
  EXPECT_LT(error->mean().item<double>(), 200.0);
}

// A method that keeps the clouds it is given and answers with the truth.
CompletionMethod RecordingMethod(std::map<std::string, PointCloudSequence>* seen) {
  return {"recording", [seen](const PointCloudSequence& clouds, const at::Tensor&, const motion::BodyMotion& truth)
                           -> absl::StatusOr<MethodOutput> {
            const int64_t points = clouds.points.front().size(0);
            const double fps = 1.0 / (clouds.timestamps[1] - clouds.timestamps[0]);
            (*seen)[absl::StrFormat("%d@%.0f", points, fps)] = clouds;
            return MethodOutput{truth, "truth"};
          }};
}

TEST(CompletionEvaluationTest, AColumnGetsTheSameCloudsWhateverOtherColumnsAreAsked) {
  CompletionEvaluationOptions full;
  full.num_clips = 1;
  full.clip_seconds = 1.0;
  absl::StatusOr<std::vector<motion::BodyMotion>> clips = SelectEvaluationClips(SomeClips(), full);
  ASSERT_TRUE(clips.ok()) << clips.status();
  std::map<std::string, PointCloudSequence> in_full, in_subset, in_other;
  ASSERT_TRUE(EvaluateCompletion(testing::OpenBodyModel(), *clips, {RecordingMethod(&in_full)}, full).ok());
  ASSERT_EQ(in_full.size(), 6u);

  CompletionEvaluationOptions subset = full;
  subset.points_per_frame = {1000};
  subset.input_fps = {10.0};
  ASSERT_TRUE(EvaluateCompletion(testing::OpenBodyModel(), *clips, {RecordingMethod(&in_subset)}, subset).ok());
  ASSERT_EQ(in_subset.size(), 1u);
  const PointCloudSequence& a = in_full.at("1000@10");
  const PointCloudSequence& b = in_subset.at("1000@10");
  ASSERT_EQ(a.points.size(), b.points.size());
  for (size_t f = 0; f < a.points.size(); ++f) EXPECT_TRUE(torch::equal(a.points[f], b.points[f])) << "cloud " << f;

  // A column outside the defaults is seeded apart from them.
  CompletionEvaluationOptions other = full;
  other.points_per_frame = {100, 1000};
  other.input_fps = {3.0};
  EXPECT_EQ(other.SamplingIndex({100, 5.0}), 0);
  EXPECT_EQ(other.SamplingIndex({10000, 10.0}), 5);
  EXPECT_EQ(other.SamplingIndex({1000, 3.0}), 7);
  ASSERT_TRUE(EvaluateCompletion(testing::OpenBodyModel(), *clips, {RecordingMethod(&in_other)}, other).ok());
  EXPECT_FALSE(torch::equal(in_other.at("1000@3").points[0], in_full.at("1000@5").points[0]));
}

TEST(CompletionEvaluationTest, BadOptionsAreRefused) {
  CompletionEvaluationOptions options;
  options.points_per_frame = {};
  EXPECT_EQ(options.Validate().code(), absl::StatusCode::kInvalidArgument);
  options = {};
  options.input_fps = {0.1};  // under 2 frames in 4 s
  EXPECT_NE(options.Validate().message().find("fewer than 2"), absl::string_view::npos) << options.Validate();
  options = {};
  options.noise_std = -1;
  EXPECT_NE(options.Validate().message().find("noise_std"), absl::string_view::npos);
  options = {};
  options.keep_cell = ObservationCell{};
  options.keep_clip = options.num_clips;
  EXPECT_NE(options.Validate().message().find("keep_clip"), absl::string_view::npos);
  EXPECT_EQ(EvaluateCompletion(testing::OpenBodyModel(), SomeClips(), {}, CompletionEvaluationOptions{}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace motionprior::completion
