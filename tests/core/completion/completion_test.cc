// Completion (core/completion/completion.h) on the shipped prior and body
// model: the latent optimization recovers a motion from sparse clouds sampled
// from it, reports progress, honours cancellation, and rejects bad input with a
// message naming the frame; the initialization encoder's file round-trips and
// refuses a prior it was not trained for.
#include "core/completion/completion.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>
#include <functional>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/completion/init_encoder.h"
#include "core/completion/synthetic_clouds.h"
#include "core/geometry/chamfer.h"
#include "tests/support/test_support.h"

namespace motionprior::completion {
namespace {

const std::string kRoot = MOTIONPRIOR_SOURCE_DIR;

class CompletionTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto runtime = model::MotionPriorRuntime::Load(
        {.checkpoint = kRoot + "/models/prior.ckpt", .body_model = kRoot + "/models/open_body.npz"});
    ASSERT_TRUE(runtime.ok()) << runtime.status();
    runtime_ = std::move(runtime).value().release();
  }
  static void TearDownTestSuite() { delete runtime_; }

  // A motion the prior can represent: sampled latents (moderate temperature),
  // somewhere off the origin and turned.
  static model::Latents TruthLatents(double seconds, uint64_t seed) {
    auto latents = runtime_->Sample({.count = 1, .duration = seconds, .seed = seed, .temperature = 0.5});
    EXPECT_TRUE(latents.ok()) << latents.status();
    model::Latents l = (*latents)[0];
    l.origin = torch::tensor({0.7f, 0.0f, -1.2f});
    l.heading = 2.0;
    return l;
  }

  // TruthLatents decoded at `fps` over `seconds`.
  static motion::BodyMotion GroundTruth(double fps, double seconds, uint64_t seed) {
    const model::Latents l = TruthLatents(seconds, seed);
    const auto t = torch::arange(0.0, seconds + 1e-9, 1.0 / fps, torch::kDouble);
    auto decoded = runtime_->Decode(l, t);
    EXPECT_TRUE(decoded.ok()) << decoded.status();
    return decoded->motion;
  }

  static PointCloudSequence Clouds(const motion::BodyMotion& m, int64_t points, uint64_t seed) {
    auto clouds = SampleMotionClouds(runtime_->body_model(), m,
                                     {.points_per_frame = points, .noise_std = 0.002, .seed = seed});
    EXPECT_TRUE(clouds.ok()) << clouds.status();
    return *clouds;
  }

  static model::MotionPriorRuntime* runtime_;
};
model::MotionPriorRuntime* CompletionTest::runtime_ = nullptr;

// Several fits shown as one progress bar: the iteration only rises, never
// past the bar's end, which starts at `planned` and never grows beyond it.
void ExpectOneProgressBar(const std::vector<CompletionProgress>& seen, int64_t planned) {
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.front().max_iterations, planned);
  for (size_t i = 1; i < seen.size(); ++i) {
    EXPECT_GT(seen[i].iteration, seen[i - 1].iteration) << i;
    EXPECT_LE(seen[i].iteration, seen[i].max_iterations) << i;
    EXPECT_LE(seen[i].max_iterations, planned) << i;
  }
}

TEST_F(CompletionTest, RecoversSampledMotionFromSparseClouds) {
  const motion::BodyMotion truth = GroundTruth(/*fps=*/10, /*seconds=*/2.0, /*seed=*/3);
  const PointCloudSequence clouds = Clouds(truth, 400, 1);
  auto completer = MotionCompleter::Load(runtime_, "");
  ASSERT_TRUE(completer.ok()) << completer.status();
  EXPECT_FALSE((*completer)->has_init_encoder());
  CompletionOptions options;
  options.max_iterations = 80;
  int64_t calls = 0, last_iteration = 0;
  options.progress = [&](const CompletionProgress& p) {
    ++calls;
    EXPECT_EQ(p.iteration, last_iteration + 1);
    EXPECT_GE(p.eta_seconds, 0.0);
    EXPECT_TRUE(std::isfinite(p.chamfer_mm));
    last_iteration = p.iteration;
  };
  auto result = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(result.ok()) << result.status();
  const CompletionSummary& s = result->summary;
  EXPECT_EQ(calls, s.iterations);
  EXPECT_EQ(s.starts_tried, 4);  // distinct facings among the 8 candidates
  EXPECT_LE(s.best_iteration, s.iterations);
  EXPECT_LT(s.final_chamfer_mm, 0.5 * s.initial_chamfer_mm) << s.BriefReport();
  EXPECT_LT(s.final_chamfer_mm, 35.0) << s.BriefReport();
  // Per cloud, in the clouds' order; their mean is the reported fit.
  ASSERT_EQ(s.per_cloud_chamfer_mm.size(), clouds.timestamps.size());
  double sum = 0.0;
  for (double c : s.per_cloud_chamfer_mm) {
    EXPECT_GT(c, 0.0);
    sum += c;
  }
  EXPECT_NEAR(sum / s.per_cloud_chamfer_mm.size(), s.final_chamfer_mm, 1e-3 * s.final_chamfer_mm);
  // ... and they are each cloud's own: the clouds' Chamfer to the decoded mesh.
  {
    auto at_clouds = runtime_->Decode(result->latents, torch::tensor(clouds.timestamps, torch::kDouble),
                                      {.vertices = true});
    ASSERT_TRUE(at_clouds.ok()) << at_clouds.status();
    auto chamfer = geometry::PointCloudChamfer::Create(clouds.points);
    ASSERT_TRUE(chamfer.ok()) << chamfer.status();
    auto subset = ChamferVertexSubset(runtime_->body_model(), options.chamfer_vertices);
    ASSERT_TRUE(subset.ok()) << subset.status();
    at::Tensor vertices = at_clouds->vertices.to(torch::kFloat);
    if (subset->defined()) vertices = vertices.index_select(1, *subset);
    const at::Tensor direct = chamfer->Distance(vertices).to(torch::kDouble) * 1000.0;
    for (int64_t f = 0; f < direct.size(0); ++f) {
      EXPECT_NEAR(direct[f].item<double>(), s.per_cloud_chamfer_mm[f], 0.05) << "cloud " << f;
    }
  }
  EXPECT_DOUBLE_EQ(result->latents.start_time, 0.0);
  EXPECT_NEAR(result->latents.duration, 2.0, 1e-9);

  // The result decodes at 30 fps; its mesh is close to the ground truth's
  // between the observed frames too (measured at every third frame of 30 fps).
  const at::Tensor t30 = torch::arange(0.0, 2.0 + 1e-9, 1.0 / 30, torch::kDouble);
  auto decoded = runtime_->Decode(result->latents, t30, {.joints = true});
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->joints.size(0), t30.size(0));
  const motion::BodyMotion truth30 = GroundTruth(30, 2.0, 3);
  auto truth_vertices = MotionVertices(runtime_->body_model(), truth30);
  auto fit_vertices = MotionVertices(runtime_->body_model(), decoded->motion);
  ASSERT_TRUE(truth_vertices.ok() && fit_vertices.ok());
  const double vertex_error_mm = 1000.0 * ((*fit_vertices - *truth_vertices).norm(2, -1)).mean().item<double>();
  // The truth is sampled from the prior under test, so it changes with the
  // shipped weights: mp-prior-2.2 36.0 mm, mp-prior-2.3 40.4 mm (both fit
  // the clouds to 24 mm Chamfer), mp-prior-2.8 46.8 mm (27 mm Chamfer in the
  // test's 80 iterations); far from the ~120 mm of the start.
  EXPECT_LT(vertex_error_mm, 50.0);
  fprintf(stderr, "%s; mean vertex error at 30 fps %.1f mm\n", s.BriefReport().c_str(), vertex_error_mm);
}

TEST_F(CompletionTest, BadOptionsAreRefusedNamingTheOption) {
  const PointCloudSequence clouds = Clouds(GroundTruth(5, 1.0, 5), 50, 3);
  auto completer = MotionCompleter::Load(runtime_, "");
  ASSERT_TRUE(completer.ok());
  const std::vector<std::pair<std::string, std::function<void(CompletionOptions*)>>> cases = {
      {"learning_rate", [](CompletionOptions* o) { o->learning_rate = 0; }},
      {"function_tolerance", [](CompletionOptions* o) { o->function_tolerance = std::nan(""); }},
      {"learning_rate_decay", [](CompletionOptions* o) { o->learning_rate_decay = 1.5; }},
      {"learning_rate_decays", [](CompletionOptions* o) { o->learning_rate_decays = -1; }},
      {"chamfer_vertices", [](CompletionOptions* o) { o->chamfer_vertices = -1; }},
      {"starts", [](CompletionOptions* o) { o->starts = 0; }},
      {"finalists", [](CompletionOptions* o) { o->finalists = 0; }},
      {"per_frame_finalist", [](CompletionOptions* o) { o->per_frame_finalist = true; }},
      {"start_frames", [](CompletionOptions* o) { o->start_frames = -2; }},
      {"plausibility_weight", [](CompletionOptions* o) { o->plausibility_weight = -1; }},
      {"repair_passes", [](CompletionOptions* o) { o->repair_passes = -1; }},
      {"repair_window_seconds", [](CompletionOptions* o) { o->repair_window_seconds = 0; }},
      {"repair_margin_seconds", [](CompletionOptions* o) { o->repair_margin_seconds = std::nan(""); }},
      {"initial.z",
       [](CompletionOptions* o) {
         o->initial = TruthLatents(1.0, 5);
         o->initial->z = torch::zeros({3});
       }},
      {"initial.betas",
       [](CompletionOptions* o) {
         o->initial = TruthLatents(1.0, 5);
         o->initial->betas = torch::zeros({2});
       }},
      {"per_frame_start",
       [](CompletionOptions* o) {
         o->per_frame_start = PerFrameFitOptions{};
         o->per_frame_start->iterations = 0;
       }},
      {"initial.heading",
       [](CompletionOptions* o) {
         o->initial = TruthLatents(1.0, 5);
         o->initial->heading = std::nan("");
       }},
  };
  for (const auto& [name, change] : cases) {
    CompletionOptions options;
    change(&options);
    const absl::Status status = (*completer)->Complete(clouds, options).status();
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << name;
    EXPECT_EQ(status.message().rfind(name + ":", 0), 0u) << status;
  }
}

TEST_F(CompletionTest, AWarmStartBeginsAtTheGivenLatents) {
  const model::Latents truth = TruthLatents(1.0, 11);
  const PointCloudSequence clouds = Clouds(GroundTruth(5, 1.0, 11), 300, 4);
  auto completer = MotionCompleter::Load(runtime_, "");
  ASSERT_TRUE(completer.ok());
  CompletionOptions options;
  options.max_iterations = 0;
  auto cold = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(cold.ok()) << cold.status();
  options.initial = truth;
  auto warm = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(warm.ok()) << warm.status();
  // No multi-start, no step: the result is the start, the truth's latents.
  EXPECT_EQ(warm->summary.starts_tried, 1);
  EXPECT_TRUE(torch::allclose(warm->latents.z, truth.z));
  EXPECT_NEAR(warm->latents.heading, truth.heading, 1e-6);
  EXPECT_TRUE(torch::allclose(warm->latents.origin, truth.origin, 1e-6, 1e-6));
  // The truth fits its own clouds far better than the cold start does; what
  // is left is the sampling (300 points leave most vertices ~3-5 cm from the
  // nearest point) and the 2 mm noise.
  EXPECT_LT(warm->summary.initial_chamfer_mm, 30.0) << warm->summary.BriefReport();
  EXPECT_LT(warm->summary.initial_chamfer_mm, 0.5 * cold->summary.initial_chamfer_mm) << cold->summary.BriefReport();
}

TEST_F(CompletionTest, APerFrameStartJoinsTheStarts) {
  const PointCloudSequence clouds = Clouds(GroundTruth(5, 2.0, 6), 300, 8);
  auto completer = MotionCompleter::Load(runtime_, "");
  ASSERT_TRUE(completer.ok());
  CompletionOptions options;
  options.max_iterations = 20;
  options.per_frame_start = PerFrameFitOptions{};
  options.per_frame_start->iterations = 10;
  options.per_frame_start->search_iterations = 5;
  auto result = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->summary.starts_tried, 5);  // 4 facings + the per-frame fit's encoding
  EXPECT_LT(result->summary.final_chamfer_mm, result->summary.initial_chamfer_mm) << result->summary.BriefReport();
  // As a finalist, the per-frame start fits every cloud and gets a full fit
  // of its own: the result is the closer of two full fits, so it is at most
  // as far from the clouds as the best facing's fit alone.
  CompletionOptions alone = options;
  alone.per_frame_start.reset();
  auto facing_only = (*completer)->Complete(clouds, alone);
  ASSERT_TRUE(facing_only.ok()) << facing_only.status();
  options.per_frame_finalist = true;
  std::vector<CompletionProgress> seen;
  options.progress = [&](const CompletionProgress& p) { seen.push_back(p); };
  result = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->summary.starts_tried, 5);
  EXPECT_LE(result->summary.final_chamfer_mm, facing_only->summary.final_chamfer_mm + 1e-6)
      << result->summary.BriefReport() << " vs " << facing_only->summary.BriefReport();
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.front().max_iterations, 2 * options.max_iterations);  // two full fits, one bar
  EXPECT_EQ(options.PlannedIterations(), seen.front().max_iterations);  // what the service shows queued jobs
  options.progress = nullptr;
  // A warm start is taken as given: no per-frame start beside it.
  options.initial = TruthLatents(2.0, 6);
  result = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->summary.starts_tried, 1);
  EXPECT_EQ(options.PlannedIterations(), options.max_iterations);
}

TEST_F(CompletionTest, MoreFinalistsNeverFitWorseAndShowOneProgress) {
  const PointCloudSequence clouds = Clouds(GroundTruth(5, 2.0, 9), 200, 5);
  auto completer = MotionCompleter::Load(runtime_, "");
  ASSERT_TRUE(completer.ok());
  CompletionOptions options;
  options.max_iterations = 15;
  auto one = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(one.ok()) << one.status();
  std::vector<CompletionProgress> seen;
  options.finalists = 3;
  options.progress = [&](const CompletionProgress& p) { seen.push_back(p); };
  auto three = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(three.ok()) << three.status();
  // The first finalist is the single fit's start: the best of three fits is
  // at most as far from the clouds as it.
  EXPECT_LE(three->summary.final_chamfer_mm, one->summary.final_chamfer_mm + 1e-6) << three->summary.BriefReport();
  // The three fits are one bar, within the sum of the fits' budgets.
  ASSERT_GT(seen.size(), static_cast<size_t>(options.max_iterations));
  EXPECT_EQ(options.PlannedIterations(), 3 * options.max_iterations);
  ExpectOneProgressBar(seen, options.PlannedIterations());
}

// With the shipped sequence prior, a heavy plausibility weight keeps the
// finalist whose codes the prior finds likeliest: never less likely than the
// one the Chamfer alone keeps, and the summary reports its likelihood.
TEST_F(CompletionTest, PlausibilityWeightComparesTheFitsByTheirLikelihood) {
  const PointCloudSequence clouds = Clouds(GroundTruth(5, 2.0, 9), 200, 5);
  auto completer = MotionCompleter::Load(runtime_, "");
  ASSERT_TRUE(completer.ok());
  CompletionOptions options;
  options.max_iterations = 15;
  options.finalists = 3;
  options.plausibility_weight = 1e6;
  const absl::Status refused = (*completer)->Complete(clouds, options).status();
  EXPECT_EQ(refused.code(), absl::StatusCode::kFailedPrecondition) << "no sequence prior in this runtime";
  EXPECT_EQ(refused.message().rfind("plausibility_weight:", 0), 0u) << refused;

  auto with_sequence = model::MotionPriorRuntime::Load(
      {.checkpoint = kRoot + "/models/prior.ckpt", .body_model = kRoot + "/models/open_body.npz"});
  ASSERT_TRUE(with_sequence.ok()) << with_sequence.status();
  ASSERT_TRUE((*with_sequence)->LoadSequencePrior(kRoot + "/models/sequence_prior.ckpt").ok());
  auto judged = MotionCompleter::Load(with_sequence->get(), "");
  ASSERT_TRUE(judged.ok());
  auto likeliest = (*judged)->Complete(clouds, options);
  ASSERT_TRUE(likeliest.ok()) << likeliest.status();
  options.plausibility_weight = 0;
  auto closest = (*judged)->Complete(clouds, options);
  ASSERT_TRUE(closest.ok()) << closest.status();
  EXPECT_EQ(closest->summary.latent_nll, 0.0) << "not compared, not reported";

  auto nll_of = [&](const CompletionResult& r) {
    auto nll = (*with_sequence)->LatentNegativeLogLikelihood(r.latents);
    EXPECT_TRUE(nll.ok()) << nll.status();
    return nll.value_or(0.0);
  };
  EXPECT_NEAR(likeliest->summary.latent_nll, nll_of(*likeliest), 1e-5);
  EXPECT_LE(nll_of(*likeliest), nll_of(*closest) + 1e-5);
  EXPECT_GE(likeliest->summary.final_chamfer_mm, closest->summary.final_chamfer_mm - 1e-6);
}

// A segment repair completes the worst-fitted stretch on its own and fits
// the whole again from the spliced motion; the better fit is kept, so the
// result is never further from the clouds than the fit without repair, and
// the stages are one progress bar.
TEST_F(CompletionTest, SegmentRepairNeverFitsWorseAndShowsOneProgress) {
  const PointCloudSequence clouds = Clouds(GroundTruth(5, 3.0, 12), 200, 6);
  auto completer = MotionCompleter::Load(runtime_, "");
  ASSERT_TRUE(completer.ok());
  CompletionOptions options;
  options.max_iterations = 15;
  auto plain = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_EQ(plain->summary.repairs_tried, 0);

  options.repair_passes = 2;
  std::vector<CompletionProgress> seen;
  options.progress = [&](const CompletionProgress& p) { seen.push_back(p); };
  auto repaired = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(repaired.ok()) << repaired.status();
  const CompletionSummary& s = repaired->summary;
  EXPECT_GE(s.repairs_tried, 1) << s.BriefReport();
  EXPECT_LE(s.repairs_kept, s.repairs_tried);
  EXPECT_LE(s.final_chamfer_mm, plain->summary.final_chamfer_mm + 1e-6) << s.BriefReport();
  EXPECT_DOUBLE_EQ(s.initial_chamfer_mm, plain->summary.initial_chamfer_mm) << "reported from the first fit's start";
  EXPECT_NE(s.BriefReport().find("repairs kept"), std::string::npos) << s.BriefReport();
  EXPECT_DOUBLE_EQ(repaired->latents.start_time, 0.0);
  EXPECT_NEAR(repaired->latents.duration, 3.0, 1e-9);

  // One bar over the first fit and each pass's stretch and refit; clouds
  // too short for a repair plan none.
  ASSERT_GT(seen.size(), static_cast<size_t>(2 * options.max_iterations));
  EXPECT_EQ(options.PlannedIterations(), 15 + 2 * (15 + 15));
  EXPECT_EQ(options.PlannedIterations(/*duration_seconds=*/1.6), 15);
  ExpectOneProgressBar(seen, options.PlannedIterations());

  // A stretch that would hold every cloud cannot be repaired: nothing runs.
  options.repair_window_seconds = 10.0;
  options.progress = nullptr;
  auto whole = (*completer)->Complete(clouds, options);
  ASSERT_TRUE(whole.ok()) << whole.status();
  EXPECT_EQ(whole->summary.repairs_tried, 0);
  EXPECT_DOUBLE_EQ(whole->summary.final_chamfer_mm, plain->summary.final_chamfer_mm);
}

TEST_F(CompletionTest, CancellationEndsWithCancelled) {
  const PointCloudSequence clouds = Clouds(GroundTruth(5, 1.0, 4), 100, 2);
  auto completer = MotionCompleter::Load(runtime_, "");
  ASSERT_TRUE(completer.ok());
  CompletionOptions options;
  options.max_iterations = 1000;
  int64_t seen = 0;
  options.progress = [&](const CompletionProgress& p) { seen = p.iteration; };
  options.cancelled = [&] { return seen >= 3; };
  auto result = (*completer)->Complete(clouds, options);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kCancelled) << result.status();
  EXPECT_EQ(seen, 3);
}

// Cancelled inside a repair, the message names the progress bar's iteration
// (each stage counts from 1 on its own) and the pass.
TEST_F(CompletionTest, CancellationDuringARepairSaysWhereOnTheBar) {
  const PointCloudSequence clouds = Clouds(GroundTruth(5, 2.0, 4), 100, 2);
  auto completer = MotionCompleter::Load(runtime_, "");
  ASSERT_TRUE(completer.ok());
  CompletionOptions options;
  options.max_iterations = 20;
  options.repair_passes = 1;
  int64_t seen = 0;
  options.progress = [&](const CompletionProgress& p) { seen = p.iteration; };
  // The first fit (one finalist) ends within 20 iterations: stop 5 or more into the repair.
  options.cancelled = [&] { return seen >= 20 + 5; };
  auto result = (*completer)->Complete(clouds, options);
  ASSERT_EQ(result.status().code(), absl::StatusCode::kCancelled) << result.status();
  EXPECT_EQ(result.status().message(), absl::StrCat("completion cancelled at iteration ", seen + 1,
                                                    " (segment repair 1 of 1)"));
}

TEST(ValidatePointCloudsTest, NamesTheFrameAndProblem) {
  auto cloud = [](int64_t n) { return torch::rand({n, 3}); };
  PointCloudSequence ok{{cloud(10), cloud(20)}, {0.0, 0.1}};
  EXPECT_TRUE(ValidatePointClouds(ok).ok());

  auto expect = [](const PointCloudSequence& c, absl::StatusCode code, const std::string& text,
                   const CompletionLimits& limits = {}) {
    const absl::Status s = ValidatePointClouds(c, limits);
    EXPECT_EQ(s.code(), code) << s;
    EXPECT_NE(std::string(s.message()).find(text), std::string::npos) << s;
  };
  expect({}, absl::StatusCode::kInvalidArgument, "no frames");
  expect({{cloud(10)}, {0.0}}, absl::StatusCode::kInvalidArgument, "at least 2 frames");
  expect({{cloud(10), cloud(10)}, {0.0}}, absl::StatusCode::kInvalidArgument, "1 timestamps for 2");
  expect({{cloud(10), cloud(0)}, {0.0, 0.1}}, absl::StatusCode::kInvalidArgument, "points[1]: empty");
  expect({{cloud(10), torch::rand({5, 2})}, {0.0, 0.1}}, absl::StatusCode::kInvalidArgument, "points[1]: expected");
  at::Tensor nan = cloud(8);
  nan[5][1] = std::nanf("");
  expect({{cloud(10), nan}, {0.0, 0.1}}, absl::StatusCode::kInvalidArgument, "points[1]: point 5 is NaN");
  expect({{cloud(10), cloud(10)}, {0.1, 0.1}}, absl::StatusCode::kInvalidArgument, "timestamps[1] = 0.1 is not after");
  expect({{cloud(10), cloud(10), cloud(10)}, {0.0, 0.2, 0.1}}, absl::StatusCode::kInvalidArgument, "timestamps[2]");
  expect({{cloud(10), cloud(10)}, {0.0, std::nan("")}}, absl::StatusCode::kInvalidArgument, "timestamps[1]: not finite");
  expect({{cloud(10), cloud(30)}, {0.0, 0.1}}, absl::StatusCode::kResourceExhausted, "points[1]: 30 points exceed",
         {.max_points_per_frame = 20});
  expect({{cloud(10), cloud(10), cloud(10)}, {0.0, 0.1, 0.2}}, absl::StatusCode::kResourceExhausted,
         "3 frames exceed", {.max_frames = 2});
}

TEST_F(CompletionTest, InitEncoderFileRoundTripsAndChecksItsPrior) {
  testing::TempDir dir;
  const model::CheckpointMetadata& prior = runtime_->metadata();
  InitEncoderOptions o;
  o.num_primitives = prior.options.num_primitives;
  o.latent_dim = prior.options.latent_dim;
  o.num_betas = prior.options.num_betas;
  o.model_dim = 32;
  o.num_layers = 1;
  o.feedforward_dim = 64;
  o.point_width = 16;
  o.points_per_frame = 32;
  InitEncoder encoder(o);
  encoder->eval();
  InitEncoderMetadata meta;
  meta.options = o;
  meta.prior_model_version = prior.model_version;
  meta.prior_step = prior.step;
  meta.body_model_fingerprint = prior.body_model_fingerprint;
  ASSERT_TRUE(SaveInitEncoder(dir.File("init.ckpt"), encoder, meta).ok());

  const PointCloudSequence clouds = Clouds(GroundTruth(5, 1.0, 5), 200, 3);
  const InitEncoderInput input = MakeInitEncoderInput(clouds.points, clouds.timestamps, o.points_per_frame, 7);
  EXPECT_EQ(input.points.sizes(), (std::vector<int64_t>{1, 6, 32, 3}));
  {
    // Facing: clouds turned by a about the vertical, given facing a, look like
    // the originals given facing 0 (and WithFacing turns without resampling).
    const double a = 1.1;
    std::vector<at::Tensor> turned;
    for (const at::Tensor& p : clouds.points) {
      const at::Tensor x = p.select(1, 0), y = p.select(1, 1), z = p.select(1, 2);
      turned.push_back(torch::stack({std::cos(a) * x + std::sin(a) * z, y, -std::sin(a) * x + std::cos(a) * z}, 1));
    }
    const InitEncoderInput b = MakeInitEncoderInput(turned, clouds.timestamps, o.points_per_frame, 7, a);
    EXPECT_TRUE(torch::allclose(b.points, input.points, 1e-4, 1e-5));
    EXPECT_TRUE(torch::allclose(WithFacing(input, a).points, MakeInitEncoderInput(clouds.points, clouds.timestamps,
                                                                                 o.points_per_frame, 7, a).points,
                                1e-4, 1e-5));
  }
  auto loaded = LoadInitEncoder(dir.File("init.ckpt"), &prior);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  {
    torch::NoGradGuard no_grad;
    const InitEncoderOutput a = encoder->forward(input), b = loaded->encoder->forward(input);
    EXPECT_TRUE(torch::equal(a.mu, b.mu));
    EXPECT_TRUE(torch::equal(a.origin, b.origin));
    // PointNet: the order of a frame's points does not matter.
    InitEncoderInput shuffled = input;
    shuffled.points = input.points.index_select(2, torch::randperm(o.points_per_frame, torch::kLong));
    EXPECT_TRUE(torch::allclose(encoder->forward(shuffled).mu, a.mu, 1e-5, 1e-5));
  }
  // The completer uses it and still completes.
  auto completer = MotionCompleter::Load(runtime_, dir.File("init.ckpt"));
  ASSERT_TRUE(completer.ok()) << completer.status();
  EXPECT_TRUE((*completer)->has_init_encoder());
  CompletionOptions options;
  options.max_iterations = 5;
  EXPECT_TRUE((*completer)->Complete(clouds, options).ok());

  // Made for another prior (step differs) -> refused with the reason.
  meta.prior_step = prior.step + 1;
  ASSERT_TRUE(SaveInitEncoder(dir.File("other.ckpt"), encoder, meta).ok());
  auto other = MotionCompleter::Load(runtime_, dir.File("other.ckpt"));
  EXPECT_EQ(other.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(other.status().message()).find("trained for prior"), std::string::npos) << other.status();
  // Corrupt and missing files.
  std::ofstream(dir.File("bad.ckpt")) << "not a checkpoint";
  EXPECT_EQ(LoadInitEncoder(dir.File("bad.ckpt")).status().code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(LoadInitEncoder(dir.File("missing.ckpt")).status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace motionprior::completion
