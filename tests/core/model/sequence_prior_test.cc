// The learned sequence prior (sequence_prior.h): it learns a distribution it
// is shown, samples reproducibly, keeps given primitives, round-trips through
// its checkpoint and refuses another prior's; MotionPriorRuntime serves it.
#include "core/model/sequence_prior.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include "core/model/foot_height.h"
#include "core/model/prior_runtime.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/core/model/tiny_options.h"
#include "tests/support/body_fixtures.h"
#include "tests/support/test_support.h"

namespace motionprior::model {
namespace {

SequencePriorOptions TinySequenceOptions() {
  SequencePriorOptions o;
  o.num_primitives = 4;
  o.latent_dim = 16;
  o.num_betas = 4;
  o.model_dim = 32;
  o.num_layers = 1;
  o.num_heads = 2;
  o.feedforward_dim = 64;
  o.dropout = 0.0;
  o.num_components = 2;
  return o;
}

// A first-order chain with a duration effect: z_0 ~ N(1 + 0.5 log T, 0.5^2),
// z_i = 0.8 z_{i-1} + 0.5 i + N(0, 0.3^2).
torch::Tensor ChainLatents(const torch::Tensor& log_duration) {
  const int64_t n = log_duration.size(0);
  std::vector<torch::Tensor> z = {1.0 + 0.5 * log_duration.unsqueeze(1) + 0.5 * torch::randn({n, 16})};
  for (int64_t i = 1; i < 4; ++i) z.push_back(0.8 * z.back() + 0.5 * i + 0.3 * torch::randn({n, 16}));
  return torch::stack(z, 1);
}

SequencePrior TrainOnChain(int64_t steps) {
  torch::manual_seed(3);
  const torch::Tensor log_duration = 2.0 * torch::rand({4096});
  const torch::Tensor z = ChainLatents(log_duration);
  const torch::Tensor betas = torch::zeros({4096, 4});
  SequencePrior prior(TinySequenceOptions());
  prior->SetLatentStatistics(z.mean(0), z.std(0));
  torch::optim::Adam adam(prior->parameters(), torch::optim::AdamOptions(3e-3));
  for (int64_t step = 0; step < steps; ++step) {
    const torch::Tensor index = torch::randint(4096, {256}, torch::kLong);
    const torch::Tensor loss = prior->NegativeLogLikelihood(z.index_select(0, index), betas.index_select(0, index),
                                                            log_duration.index_select(0, index))
                                   .mean();
    adam.zero_grad();
    loss.backward();
    adam.step();
  }
  prior->eval();
  return prior;
}

TEST(SequencePriorTest, ReproducesTheMeanVarianceAndDependenceItWasTrainedOn) {
  SequencePrior prior = TrainOnChain(600);
  torch::NoGradGuard no_grad;
  const int64_t n = 4000;
  const torch::Tensor log_duration = torch::full({n}, 1.0);
  const torch::Tensor truth = ChainLatents(log_duration);
  const torch::Tensor drawn = prior->Sample(torch::zeros({n, 4}), log_duration, torch::Tensor(), 1.0,
                                            at::make_generator<at::CPUGeneratorImpl>(5));
  ASSERT_EQ(drawn.sizes(), truth.sizes());
  ASSERT_TRUE(torch::isfinite(drawn).all().item<bool>());
  // Stated tolerance: per primitive, averaged over the 16 dimensions, the mean
  // within 0.1 and the standard deviation within 15 % (the true std is
  // 0.5-0.6; 4000 samples estimate it within ~2 %).
  for (int64_t i = 0; i < 4; ++i) {
    const double mean_error = (drawn.select(1, i).mean(0) - truth.select(1, i).mean(0)).abs().mean().item<double>();
    const double std_ratio = (drawn.select(1, i).std(0) / truth.select(1, i).std(0)).mean().item<double>();
    EXPECT_LT(mean_error, 0.1) << "primitive " << i;
    EXPECT_NEAR(std_ratio, 1.0, 0.15) << "primitive " << i;
  }
  // The dependence between neighbours (true correlation ~0.8), which N(0, I)
  // per primitive cannot have.
  auto correlation = [](const torch::Tensor& a, const torch::Tensor& b) {
    const torch::Tensor ca = a - a.mean(0), cb = b - b.mean(0);
    return ((ca * cb).mean(0) / (ca.std(0) * cb.std(0))).mean().item<double>();
  };
  EXPECT_NEAR(correlation(drawn.select(1, 0), drawn.select(1, 1)),
              correlation(truth.select(1, 0), truth.select(1, 1)), 0.1);
  // Conditioning on the duration moves the first primitive as the data does.
  const torch::Tensor short_ones = prior->Sample(torch::zeros({n, 4}), torch::zeros({n}), torch::Tensor(), 1.0,
                                                 at::make_generator<at::CPUGeneratorImpl>(6));
  EXPECT_NEAR((drawn.select(1, 0).mean() - short_ones.select(1, 0).mean()).item<double>(), 0.5, 0.12);
  // And it explains held-out data far better than N(0, I).
  const double learned = prior->NegativeLogLikelihood(truth, torch::zeros({n, 4}), log_duration).mean().item<double>();
  const double gaussian = (0.5 * truth.square() + 0.5 * std::log(2 * M_PI)).sum({1, 2}).mean().item<double>();
  EXPECT_LT(learned, gaussian - 50.0);
}

TEST(SequencePriorTest, SamplesAreReproducibleDifferAcrossSeedsAndKeepGivenPrimitives) {
  torch::manual_seed(1);
  SequencePrior prior(TinySequenceOptions());
  prior->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor betas = torch::zeros({3, 4}), log_duration = torch::full({3}, 1.2);
  auto draw = [&](uint64_t seed, const torch::Tensor& given, double temperature) {
    return prior->Sample(betas, log_duration, given, temperature, at::make_generator<at::CPUGeneratorImpl>(seed));
  };
  EXPECT_TRUE(torch::equal(draw(7, {}, 1.0), draw(7, {}, 1.0)));
  EXPECT_FALSE(torch::allclose(draw(7, {}, 1.0), draw(8, {}, 1.0)));
  EXPECT_TRUE(torch::equal(draw(7, {}, 0.0), draw(8, {}, 0.0))) << "temperature 0 is the deterministic mode";
  const torch::Tensor given = torch::randn({3, 2, 16});
  const torch::Tensor continued = draw(9, given, 1.0);
  EXPECT_TRUE(torch::equal(continued.narrow(1, 0, 2), given));
  EXPECT_FALSE(torch::allclose(continued.narrow(1, 2, 2), draw(10, given, 1.0).narrow(1, 2, 2)));
}

CheckpointMetadata MotionPriorIdentity() {
  CheckpointMetadata m;
  m.model_version = "tiny-prior-1";
  m.step = 40;
  m.options = testing::TinyModelOptions();
  m.body_model_fingerprint = "fingerprint";
  return m;
}

SequencePriorMetadata SequenceIdentity() {
  SequencePriorMetadata m;
  m.options = TinySequenceOptions();
  m.version = "tiny-seq-1";
  m.prior_model_version = "tiny-prior-1";
  m.prior_step = 40;
  m.body_model_fingerprint = "fingerprint";
  m.step = 600;
  m.validation_nll = -0.5;
  return m;
}

TEST(SequencePriorTest, CheckpointRoundTripsAndRefusesAnotherPriorsLatents) {
  testing::TempDir dir;
  SequencePrior prior = TrainOnChain(20);
  const std::string path = dir.File("seq.ckpt");
  ASSERT_TRUE(SaveSequencePrior(path, prior, SequenceIdentity()).ok());
  const CheckpointMetadata identity = MotionPriorIdentity();
  auto loaded = LoadSequencePrior(path, &identity);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->metadata.version, "tiny-seq-1");
  EXPECT_EQ(loaded->metadata.step, 600);
  torch::NoGradGuard no_grad;
  const torch::Tensor z = torch::randn({5, 4, 16});
  EXPECT_TRUE(torch::equal(prior->NegativeLogLikelihood(z, torch::zeros({5, 4}), torch::ones({5})),
                           loaded->prior->NegativeLogLikelihood(z, torch::zeros({5, 4}), torch::ones({5}))));

  CheckpointMetadata retrained = identity;
  retrained.step = 41;
  auto stale = LoadSequencePrior(path, &retrained);
  ASSERT_EQ(stale.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(stale.status().message().find("motionprior-train-sequence-prior"), std::string::npos) << stale.status();
  CheckpointMetadata wider = identity;
  wider.options.latent_dim = 32;
  EXPECT_EQ(LoadSequencePrior(path, &wider).status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(LoadSequencePrior(dir.File("missing.ckpt")).status().code(), absl::StatusCode::kNotFound);
  std::ofstream(dir.File("junk.ckpt"), std::ios::binary) << "not a checkpoint";
  EXPECT_EQ(LoadSequencePrior(dir.File("junk.ckpt")).status().code(), absl::StatusCode::kDataLoss);
}

class SequenceRuntimeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto body = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
    ASSERT_TRUE(body.ok());
    torch::manual_seed(2);
    LoadedCheckpoint checkpoint;
    checkpoint.model = MotionPrior(testing::TinyModelOptions());
    checkpoint.metadata = MotionPriorIdentity();
    auto runtime = MotionPriorRuntime::Create(std::move(checkpoint), *body);
    ASSERT_TRUE(runtime.ok()) << runtime.status();
    runtime_ = std::move(*runtime);
    SequencePrior prior = TrainOnChain(20);
    path_ = dir_.File("seq.ckpt");
    ASSERT_TRUE(SaveSequencePrior(path_, prior, SequenceIdentity()).ok());
  }
  testing::TempDir dir_;
  std::string path_;
  std::unique_ptr<MotionPriorRuntime> runtime_;
};

TEST_F(SequenceRuntimeTest, SampleUsesTheLearnedPriorOnceLoadedAndValidatesItsOptions) {
  SampleOptions options;
  options.count = 3;
  options.duration = 2.5;
  options.seed = 4;
  SampleReport report;
  ASSERT_TRUE(runtime_->Sample(options, &report).ok());
  EXPECT_EQ(report.prior, SamplePrior::kGaussian) << "no learned prior loaded yet";
  options.prior = SamplePrior::kLearned;
  EXPECT_EQ(runtime_->Sample(options).status().code(), absl::StatusCode::kFailedPrecondition);

  ASSERT_TRUE(runtime_->LoadSequencePrior(path_).ok());
  options.prior = SamplePrior::kDefault;
  auto samples = runtime_->Sample(options, &report);
  ASSERT_TRUE(samples.ok()) << samples.status();
  EXPECT_EQ(report.prior, SamplePrior::kLearned);
  EXPECT_EQ(report.sequence_prior_version, "tiny-seq-1");
  ASSERT_EQ(samples->size(), 3u);
  for (const Latents& l : *samples) {
    EXPECT_TRUE(runtime_->ValidateLatents(l).ok());
    EXPECT_DOUBLE_EQ(l.duration, 2.5);
  }
  EXPECT_FALSE(torch::equal((*samples)[0].z, (*samples)[1].z));
  auto again = runtime_->Sample(options);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(torch::equal((*samples)[2].z, (*again)[2].z)) << "same seed, same latents";
  auto decoded = runtime_->Decode((*samples)[0], torch::linspace(0, 2.5, 76), {.joints = true});
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_TRUE(torch::isfinite(decoded->joints).all().item<bool>());

  // Given primitives come back unchanged; the body shape is the one asked for.
  options.given = torch::randn({2, 16});
  options.betas = torch::tensor({0.5f, -1.0f});
  auto given = runtime_->Sample(options);
  ASSERT_TRUE(given.ok()) << given.status();
  EXPECT_TRUE(torch::equal((*given)[1].z.narrow(0, 0, 2), options.given));
  EXPECT_FLOAT_EQ((*given)[0].betas[1].item<float>(), -1.0f);
  EXPECT_FLOAT_EQ((*given)[0].betas[3].item<float>(), 0.0f);

  // Bad options name their field.
  auto fails_on = [&](SampleOptions bad, const std::string& field) {
    auto result = runtime_->Sample(bad);
    EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument) << field;
    EXPECT_NE(result.status().message().find(field), std::string::npos) << result.status();
  };
  SampleOptions bad = options;
  bad.temperature = 1e308;
  fails_on(bad, "temperature");
  bad = options;
  bad.betas = torch::full({2}, 3e38f);
  fails_on(bad, "betas");
  bad = options;
  bad.betas = torch::zeros({5});
  fails_on(bad, "betas");
  bad = options;
  bad.given = torch::zeros({4, 16});
  fails_on(bad, "given");
  bad = options;
  bad.given = torch::full({1, 16}, std::nanf(""));
  fails_on(bad, "given");
  bad = options;
  bad.duration = 1e300;
  fails_on(bad, "duration");
}

// Completion compares its fits with this: nats per latent dimension, low for
// codes like the ones the prior learned, high for codes far from them.
TEST_F(SequenceRuntimeTest, LatentLikelihoodIsPerDimensionAndNeedsTheLearnedPrior) {
  Latents chain;
  chain.z = ChainLatents(torch::full({1}, std::log(2.5)))[0];
  chain.mu = chain.z;
  chain.sigma = torch::ones_like(chain.z);
  chain.betas = torch::zeros({4});
  chain.duration = 2.5;
  chain.origin = torch::zeros({3});
  EXPECT_EQ(runtime_->LatentNegativeLogLikelihood(chain).status().code(), absl::StatusCode::kFailedPrecondition);

  ASSERT_TRUE(runtime_->LoadSequencePrior(path_).ok());
  auto nll = runtime_->LatentNegativeLogLikelihood(chain);
  ASSERT_TRUE(nll.ok()) << nll.status();
  auto loaded = LoadSequencePrior(path_);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const double total = loaded->prior
                           ->NegativeLogLikelihood(chain.z.unsqueeze(0), chain.betas.unsqueeze(0),
                                                   torch::full({1}, std::log(2.5)))
                           .item<double>();
  EXPECT_NEAR(*nll, total / chain.z.numel(), 1e-5);

  Latents far = chain;
  far.z = chain.z.flip(0) * 3.0;  // the chain run backwards, and louder
  auto far_nll = runtime_->LatentNegativeLogLikelihood(far);
  ASSERT_TRUE(far_nll.ok()) << far_nll.status();
  EXPECT_GT(*far_nll, *nll + 1.0);

  Latents bad = chain;
  bad.z = torch::zeros({3, 16});
  EXPECT_EQ(runtime_->LatentNegativeLogLikelihood(bad).status().code(), absl::StatusCode::kInvalidArgument);
}

// Sample stands its draws where the sequence prior says the training
// motions' feet were: the decoded draw's median lowest foot joint is there,
// by a vertical shift alone (the same codes; ground = false keeps origin 0).
TEST_F(SequenceRuntimeTest, SampleStandsItsDrawsWhereTheTrainingMotionsFeetWere) {
  SampleOptions options;
  options.count = 2;
  options.duration = 2.5;
  options.seed = 3;
  ASSERT_TRUE(runtime_->LoadSequencePrior(path_).ok());
  auto unknown = runtime_->Sample(options);
  ASSERT_TRUE(unknown.ok()) << unknown.status();
  EXPECT_EQ((*unknown)[0].origin[1].item<double>(), 0.0) << "a sequence prior without foot_height grounds nothing";

  SequencePriorMetadata metadata = SequenceIdentity();
  metadata.foot_height = 0.05;
  SequencePrior prior = TrainOnChain(20);
  const std::string grounded_path = dir_.File("grounded.ckpt");
  ASSERT_TRUE(SaveSequencePrior(grounded_path, prior, metadata).ok());
  ASSERT_TRUE(runtime_->LoadSequencePrior(grounded_path).ok());
  auto grounded = runtime_->Sample(options);
  ASSERT_TRUE(grounded.ok()) << grounded.status();
  options.ground = false;
  auto raw = runtime_->Sample(options);
  ASSERT_TRUE(raw.ok()) << raw.status();
  for (size_t i = 0; i < grounded->size(); ++i) {
    const Latents& l = (*grounded)[i];
    EXPECT_TRUE(torch::equal(l.z, (*raw)[i].z));
    EXPECT_EQ((*raw)[i].origin[1].item<double>(), 0.0);
    auto decoded = runtime_->Decode(l, torch::linspace(0, 2.5, 76, torch::kDouble), {.joints = true});
    ASSERT_TRUE(decoded.ok()) << decoded.status();
    auto feet = MedianFootHeight(decoded->joints);
    ASSERT_TRUE(feet.ok()) << feet.status();
    EXPECT_NEAR(*feet, 0.05, 1e-4) << "draw " << i;
  }
}

// The options' own check needs no runtime: only the model's shape.
TEST(SampleOptionsTest, ValidateChecksEveryFieldAgainstTheModelShape) {
  EXPECT_TRUE(SampleOptions{}.Validate(/*num_primitives=*/4, /*latent_dim=*/16, /*num_betas=*/4).ok());
  SampleOptions bad;
  bad.count = 0;
  EXPECT_NE(bad.Validate(4, 16, 4).message().find("count"), std::string::npos);
  bad = SampleOptions{};
  bad.temperature = -1;
  EXPECT_NE(bad.Validate(4, 16, 4).message().find("temperature"), std::string::npos);
  bad = SampleOptions{};
  bad.given = torch::zeros({3, 16});
  EXPECT_TRUE(bad.Validate(4, 16, 4).ok()) << "k = 3 < m = 4";
  EXPECT_NE(bad.Validate(3, 16, 4).message().find("given"), std::string::npos) << "k = m";
  EXPECT_NE(bad.Validate(4, 8, 4).message().find("given"), std::string::npos) << "wrong D";
}

TEST_F(SequenceRuntimeTest, ContinueKeepsTheGivenMotionsClockAndRunsOnForTheExtraDuration) {
  motion::BodyMotion given = testing::SyntheticMotion(45, 30.0, 11);
  given.timestamps = given.timestamps + 3.0f;
  ContinueOptions options;
  options.extra_duration = 1.5;
  options.count = 2;
  options.fit_iterations = 10;
  EXPECT_EQ(runtime_->Continue(given, options).status().code(), absl::StatusCode::kFailedPrecondition)
      << "needs the learned prior";
  ASSERT_TRUE(runtime_->LoadSequencePrior(path_).ok());
  SampleReport report;
  auto continued = runtime_->Continue(given, options, &report);
  ASSERT_TRUE(continued.ok()) << continued.status();
  EXPECT_EQ(report.prior, SamplePrior::kLearned);
  ASSERT_EQ(continued->size(), 2u);
  const Latents& a = (*continued)[0];
  const Latents& b = (*continued)[1];
  EXPECT_NEAR(a.start_time, 3.0, 1e-5);
  EXPECT_NEAR(a.duration, 44.0 / 30.0 + 1.5, 1e-5);
  // The primitives covering the given motion (k = round(4 * 1.47 / 2.97) = 2)
  // are shared; what follows differs between the continuations.
  EXPECT_TRUE(torch::equal(a.z.narrow(0, 0, 2), b.z.narrow(0, 0, 2)));
  EXPECT_FALSE(torch::allclose(a.z.narrow(0, 2, 2), b.z.narrow(0, 2, 2)));
  auto decoded = runtime_->Decode(a, torch::linspace(3.0, 3.0 + a.duration, 90));
  ASSERT_TRUE(decoded.ok()) << decoded.status();

  options.extra_duration = -1;
  EXPECT_EQ(runtime_->Continue(given, options).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace motionprior::model
