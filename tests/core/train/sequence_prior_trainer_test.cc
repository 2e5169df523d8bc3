// Training the sequence prior: it learns (validation likelihood beats N(0, I)
// and the independent Gaussians), records the motion prior it belongs to, and
// a resumed run ends where an uninterrupted one does.
#include "core/train/sequence_prior_trainer.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/model/foot_height.h"
#include "core/model/joint_rig.h"
#include "core/model/motion_prior.h"
#include "core/model/sequence_prior.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/core/model/tiny_options.h"
#include "tests/support/body_fixtures.h"
#include "tests/support/test_support.h"

namespace motionprior::train {
namespace {

motion::Corpus TinyCorpus() {
  motion::Corpus corpus;
  for (int i = 0; i < 4; ++i) {
    corpus.clips.push_back(testing::SyntheticMotion(200, 20.0, 50 + i, 0.5 + 0.4 * i));
    motion::ClipInfo info;
    info.name = corpus.clips.back().name;
    info.dataset = "Synthetic";
    info.subject = std::to_string(i);
    info.split = i == 3 ? motion::Split::kValidation : motion::Split::kTrain;
    corpus.info.push_back(info);
  }
  return corpus;
}

model::LoadedCheckpoint TinyMotionPrior() {
  torch::manual_seed(4);
  model::LoadedCheckpoint prior;
  prior.model = model::MotionPrior(testing::TinyModelOptions());
  prior.model->eval();
  prior.metadata.options = testing::TinyModelOptions();
  prior.metadata.model_version = "tiny-prior";
  prior.metadata.step = 9;
  prior.metadata.body_model_fingerprint = "box";
  return prior;
}

SequencePriorTrainOptions TinyTraining(const std::string& dir) {
  SequencePriorTrainOptions o;
  o.output_dir = dir;
  o.steps = 40;
  o.batch_size = 32;
  o.warmup_steps = 5;
  o.learning_rate = 3e-3;
  o.train_windows = 256;
  o.validation_windows = 64;
  o.windows.frames = 20;
  o.windows.min_seconds = 1.0;
  o.windows.max_seconds = 4.0;
  o.eval_every = 20;
  o.show_progress = false;
  return o;
}

model::SequencePriorOptions TinyArchitecture() {
  model::SequencePriorOptions o;
  o.model_dim = 32;
  o.num_layers = 1;
  o.num_heads = 2;
  o.feedforward_dim = 64;
  o.num_components = 2;
  return o;  // m, D and S come from the motion prior.
}

TEST(SequencePriorTrainerTest, LearnsRecordsItsPriorAndResumesExactly) {
  const motion::Corpus corpus = TinyCorpus();
  auto body = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
  ASSERT_TRUE(body.ok());
  const model::LoadedCheckpoint prior = TinyMotionPrior();
  testing::TempDir straight_dir, resumed_dir;

  auto straight = TrainSequencePrior(TinyTraining(straight_dir.path()), TinyArchitecture(), prior, corpus, *body);
  ASSERT_TRUE(straight.ok()) << straight.status();
  EXPECT_EQ(straight->steps_done, 40);
  EXPECT_LT(straight->best_validation_nll, straight->gaussian_validation_nll);
  auto best = model::LoadSequencePrior(straight_dir.File("best.ckpt"), &prior.metadata);
  ASSERT_TRUE(best.ok()) << best.status();
  EXPECT_EQ(best->metadata.prior_model_version, "tiny-prior");
  EXPECT_EQ(best->metadata.prior_step, 9);
  EXPECT_EQ(best->metadata.options.latent_dim, 16);
  EXPECT_DOUBLE_EQ(best->metadata.validation_nll, straight->best_validation_nll);
  // Where the training clips' feet are, for Sample's grounding.
  auto feet = model::TypicalFootHeight(model::JointRig::FromBodyModel(*body), corpus.Clips(motion::Split::kTrain));
  ASSERT_TRUE(feet.ok()) << feet.status();
  EXPECT_NE(*feet, 0.0);
  EXPECT_DOUBLE_EQ(best->metadata.foot_height, *feet);

  SequencePriorTrainOptions interrupted = TinyTraining(resumed_dir.path());
  int polls = 0;
  interrupted.should_stop = [&polls] { return polls++ == 25; };
  auto first = TrainSequencePrior(interrupted, TinyArchitecture(), prior, corpus, *body);
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(first->steps_done, 25);
  auto second = TrainSequencePrior(TinyTraining(resumed_dir.path()), TinyArchitecture(), prior, corpus, *body);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->first_step, 25);
  auto a = model::LoadSequencePrior(straight_dir.File("last.ckpt"));
  auto b = model::LoadSequencePrior(resumed_dir.File("last.ckpt"));
  ASSERT_TRUE(a.ok() && b.ok());
  const auto pa = a->prior->named_parameters(), pb = b->prior->named_parameters();
  double largest = 0;
  for (const auto& item : pa) largest = std::max(largest, (item.value() - pb[item.key()]).abs().max().item<double>());
  EXPECT_LT(largest, 1e-6) << "the resumed run diverged from the uninterrupted one";

  // Options are checked, naming the field.
  SequencePriorTrainOptions bad = TinyTraining(straight_dir.path());
  bad.train_windows = 4;
  auto refused = TrainSequencePrior(bad, TinyArchitecture(), prior, corpus, *body);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(refused.status().message().find("train_windows"), std::string::npos) << refused.status();
}

}  // namespace
}  // namespace motionprior::train
