// Training: the learning-rate schedule, per-dataset sampling weights, and a
// resumed run that continues exactly as an uninterrupted one (tiny model,
// synthetic clips, the box body model).
#include "core/train/trainer.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <set>

#include "core/model/checkpoint.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/core/model/tiny_options.h"
#include "tests/support/body_fixtures.h"
#include "tests/support/test_support.h"

namespace motionprior::train {
namespace {

motion::Corpus TinyCorpus() {
  motion::Corpus corpus;
  for (int i = 0; i < 4; ++i) {
    corpus.clips.push_back(testing::SyntheticMotion(120, 20.0, 30 + i));
    motion::ClipInfo info;
    info.name = corpus.clips.back().name;
    info.dataset = i == 1 ? "Idle" : "Synthetic";
    info.subject = std::to_string(i);
    info.split = i == 3 ? motion::Split::kValidation : motion::Split::kTrain;
    corpus.info.push_back(info);
  }
  return corpus;
}

body::BodyModel Box() {
  auto body = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
  EXPECT_TRUE(body.ok()) << body.status();
  return *body;
}

TrainOptions TinyTraining(const std::string& dir) {
  TrainOptions o;
  o.output_dir = dir;
  o.steps = 6;
  o.batch_size = 2;
  o.warmup_steps = 2;
  o.learning_rate = 1e-3;
  o.joints_3d_start = 0.5;
  o.windows.frames = 20;
  o.windows.min_seconds = 2.0;
  o.windows.max_seconds = 3.0;
  o.windows.betas_noise = 0.1;
  o.windows.pose_offset_degrees = 5.0;
  o.encoder_rotation_noise = 0.02;  // Drawn from the step's seed: resuming stays exact.
  o.eval_every = 3;
  o.checkpoint_every = 3;
  o.validation_windows = 2;
  o.show_progress = false;
  return o;
}

TEST(ScheduleTest, WarmsUpLinearlyThenFollowsAHalfCosineToTheFloor) {
  TrainOptions o;
  o.steps = 1050;
  o.warmup_steps = 50;
  o.learning_rate = 1e-3;
  o.min_learning_rate = 1e-5;
  EXPECT_NEAR(ScheduledLearningRate(o, 0), 1e-3 / 50, 1e-12);
  EXPECT_NEAR(ScheduledLearningRate(o, 24), 1e-3 / 2, 1e-12);
  EXPECT_NEAR(ScheduledLearningRate(o, 50), 1e-3, 1e-12);
  EXPECT_NEAR(ScheduledLearningRate(o, 550), (1e-3 + 1e-5) / 2, 1e-9);
  EXPECT_NEAR(ScheduledLearningRate(o, 1050), 1e-5, 1e-12);
  for (int64_t s = 51; s < 1050; s += 50) EXPECT_LT(ScheduledLearningRate(o, s), ScheduledLearningRate(o, s - 1));
  o.schedule = LearningRateSchedule::kPlateau;
  EXPECT_NEAR(ScheduledLearningRate(o, 800), 1e-3, 1e-12);
}

TEST(DatasetWeightsTest, ParseAndApplyPerClip) {
  auto parsed = ParseDatasetWeights({"Idle=0.25", "CMU=1"});
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_DOUBLE_EQ(parsed->at("Idle"), 0.25);
  for (const char* bad : {"Idle", "=1", "Idle=-1", "Idle=x", "Idle=", "Idle=nan"}) {
    auto r = ParseDatasetWeights({bad});
    EXPECT_FALSE(r.ok()) << bad;
    EXPECT_NE(std::string(r.status().message()).find(bad), std::string::npos) << r.status();
  }
  const motion::Corpus corpus = TinyCorpus();
  const std::vector<double> w = ClipWeights(corpus, motion::Split::kTrain, {{"Idle", 0.0}});
  EXPECT_EQ(w, (std::vector<double>{1.0, 0.0, 1.0}));

  // A weight of 0 keeps a clip out of training windows altogether.
  const body::BodyModel body = Box();
  const std::vector<motion::BodyMotion> clips = corpus.Clips(motion::Split::kTrain);
  WindowOptions options;
  options.min_seconds = 2.0;
  options.max_seconds = 3.0;
  WindowSampler sampler(&clips, &body, options, /*seed=*/3, w);
  std::set<std::string> seen;
  for (int i = 0; i < 60; ++i) {
    auto window = sampler.Sample();
    ASSERT_TRUE(window.ok()) << window.status();
    seen.insert(window->name);
  }
  EXPECT_EQ(seen.count(clips[1].name), 0u);
  EXPECT_EQ(seen.size(), 2u);
}

// A window is n frames at random, increasing timestamps within a span of
// random length (at most max_seconds once played at its speed factor), so the
// encoder sees irregular sampling rather than a fixed frame rate; its betas
// carry the shape noise.
TEST(WindowSamplerTest, WindowsAreRandomSortedFramesOfSpansOfRandomLength) {
  const motion::Corpus corpus = TinyCorpus();
  const body::BodyModel body = Box();
  const std::vector<motion::BodyMotion> clips = corpus.Clips(motion::Split::kTrain);
  const WindowOptions options = TinyTraining("unused").windows;
  WindowSampler sampler(&clips, &body, options, /*seed=*/9);
  bool irregular = false;
  double shortest = 1e9, longest = 0.0;
  for (int i = 0; i < 40; ++i) {
    absl::StatusOr<motion::BodyMotion> window = sampler.Sample();
    ASSERT_TRUE(window.ok()) << window.status();
    ASSERT_EQ(window->num_frames(), options.frames);
    const torch::Tensor t = window->timestamps.to(torch::kDouble);
    const torch::Tensor gaps = t.slice(0, 1) - t.slice(0, 0, -1);
    EXPECT_GT(gaps.min().item<double>(), 0.0) << "window " << i << ": times not increasing";
    const double span = (t[-1] - t[0]).item<double>();
    EXPECT_LE(span, options.max_seconds + 1e-4) << "window " << i;
    shortest = std::min(shortest, span);
    longest = std::max(longest, span);
    irregular = irregular || gaps.max().item<double>() > 1.5 * gaps.min().item<double>();
    EXPECT_FALSE(torch::allclose(window->betas.to(torch::kFloat), clips[0].betas.to(torch::kFloat)))
        << "window " << i << ": betas without noise";
  }
  EXPECT_TRUE(irregular) << "every window was sampled at a fixed rate";
  EXPECT_GT(longest - shortest, 0.2) << "window spans do not vary (" << shortest << " to " << longest << " s)";
  EXPECT_GE(shortest, 0.5 * options.min_seconds);
}

// A step's windows depend on its seed alone: drawn on one thread or several
// (a GPU run samples on all cores), they are the same windows.
TEST(WindowSamplerTest, ABatchIsTheSameOnAnyNumberOfThreads) {
  const motion::Corpus corpus = TinyCorpus();
  const body::BodyModel body = Box();
  const std::vector<motion::BodyMotion> clips = corpus.Clips(motion::Split::kTrain);
  WindowOptions options = TinyTraining("unused").windows;
  const WindowSampler sampler(&clips, &body, options, /*seed=*/5);
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  auto serial = sampler.SampleBatch(/*seed=*/77, 6);
  at::set_num_threads(2);
  auto parallel = sampler.SampleBatch(77, 6);
  auto other = sampler.SampleBatch(78, 6);
  at::set_num_threads(threads);
  ASSERT_TRUE(serial.ok() && parallel.ok() && other.ok());
  ASSERT_EQ(serial->size(), 6u);
  bool differs = false;
  for (size_t i = 0; i < serial->size(); ++i) {
    EXPECT_TRUE(torch::equal((*serial)[i].rotations, (*parallel)[i].rotations)) << "window " << i;
    EXPECT_TRUE(torch::equal((*serial)[i].timestamps, (*parallel)[i].timestamps)) << "window " << i;
    EXPECT_TRUE(torch::equal((*serial)[i].betas, (*parallel)[i].betas)) << "window " << i;
    differs = differs || !torch::equal((*serial)[i].timestamps, (*other)[i].timestamps);
  }
  EXPECT_TRUE(differs) << "another seed drew the same windows";
}

TEST(TrainTest, AResumedRunTakesTheStepsAnUninterruptedRunTakes) {
  const motion::Corpus corpus = TinyCorpus();
  const body::BodyModel body = Box();
  const model::MotionPriorOptions model_options = testing::TinyModelOptions();
  testing::TempDir straight_dir, resumed_dir;

  auto straight = Train(TinyTraining(straight_dir.path()), model_options, corpus, body);
  ASSERT_TRUE(straight.ok()) << straight.status();
  EXPECT_EQ(straight->steps_done, 6);

  // Interrupted after 4 steps (between checkpoints), then the same command again.
  TrainOptions interrupted = TinyTraining(resumed_dir.path());
  int polls = 0;
  interrupted.should_stop = [&polls] { return polls++ == 4; };
  auto first = Train(interrupted, model_options, corpus, body);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(first->steps_done, 4);
  EXPECT_EQ(first->stop_reason, "interrupted");
  auto second = Train(TinyTraining(resumed_dir.path()), model_options, corpus, body);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->first_step, 4);
  EXPECT_EQ(second->steps_done, 6);

  auto a = model::LoadCheckpoint(straight_dir.File("last.ckpt"));
  auto b = model::LoadCheckpoint(resumed_dir.File("last.ckpt"));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->metadata.step, b->metadata.step);
  const auto pa = a->model->named_parameters(), pb = b->model->named_parameters();
  ASSERT_EQ(pa.size(), pb.size());
  double largest = 0, moved = 0;
  torch::manual_seed(0);
  model::MotionPrior fresh(model_options);
  for (const auto& item : pa) {
    largest = std::max(largest, (item.value() - pb[item.key()]).abs().max().item<double>());
    moved = std::max(moved, (item.value() - fresh->named_parameters()[item.key()]).abs().max().item<double>());
  }
  EXPECT_LT(largest, 1e-6) << "the resumed run diverged from the uninterrupted one";
  EXPECT_GT(moved, 1e-4) << "training changed nothing, so the comparison says nothing";
}

// Dropout is a training setting: a run may go on with another one (and it
// takes effect: the steps differ from going on with the old one); any other
// change of architecture is still refused.
TEST(TrainTest, AResumedRunMayChangeItsDropoutButNotItsArchitecture) {
  const motion::Corpus corpus = TinyCorpus();
  const body::BodyModel body = Box();
  const model::MotionPriorOptions model_options = testing::TinyModelOptions();
  testing::TempDir same_dir, changed_dir, other_dir;
  for (const testing::TempDir* dir : {&same_dir, &changed_dir, &other_dir}) {
    TrainOptions first = TinyTraining(dir->path());
    first.steps = 3;
    ASSERT_TRUE(Train(first, model_options, corpus, body).ok());
  }
  ASSERT_TRUE(Train(TinyTraining(same_dir.path()), model_options, corpus, body).ok());
  model::MotionPriorOptions more_dropout = model_options;
  more_dropout.dropout = 0.5;
  auto changed = Train(TinyTraining(changed_dir.path()), more_dropout, corpus, body);
  ASSERT_TRUE(changed.ok()) << changed.status();
  EXPECT_EQ(changed->first_step, 3);

  auto same = model::LoadCheckpoint(same_dir.File("last.ckpt"));
  auto with_more = model::LoadCheckpoint(changed_dir.File("last.ckpt"));
  ASSERT_TRUE(same.ok() && with_more.ok());
  EXPECT_DOUBLE_EQ(with_more->metadata.options.dropout, 0.5);
  double differs = 0;
  const auto pa = same->model->named_parameters(), pb = with_more->model->named_parameters();
  for (const auto& item : pa) differs = std::max(differs, (item.value() - pb[item.key()]).abs().max().item<double>());
  EXPECT_GT(differs, 1e-6) << "the new dropout did not change the steps";

  model::MotionPriorOptions wider = model_options;
  wider.model_dim *= 2;
  auto refused = Train(TinyTraining(other_dir.path()), wider, corpus, body);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(refused.status().message().find("other model options"), std::string::npos) << refused.status();
}

TEST(TrainTest, BadOptionsAreRefusedNamingTheField) {
  const motion::Corpus corpus = TinyCorpus();
  const body::BodyModel body = Box();
  testing::TempDir dir;
  TrainOptions o = TinyTraining(dir.path());
  o.warmup_steps = -1;
  auto r = Train(o, testing::TinyModelOptions(), corpus, body);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.status().message()).find("warmup_steps"), std::string::npos);
  o = TinyTraining(dir.path());
  o.dataset_weights = {{"Synthetic", 0.0}, {"Idle", 0.0}};
  r = Train(o, testing::TinyModelOptions(), corpus, body);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.status().message()).find("dataset weights"), std::string::npos);
  o = TinyTraining(dir.path());
  o.encoder_rotation_noise = -0.1;
  r = Train(o, testing::TinyModelOptions(), corpus, body);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.status().message()).find("encoder_rotation_noise"), std::string::npos);
  o = TinyTraining(dir.path());
  o.windows.pose_offset_degrees = 45.0;
  r = Train(o, testing::TinyModelOptions(), corpus, body);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.status().message()).find("pose_offset_degrees"), std::string::npos);
}

}  // namespace
}  // namespace motionprior::train
