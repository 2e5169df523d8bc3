// RefineLatents: lowers the reconstruction loss through a fixed decoder,
// honours its budgets, leaves the network untouched, refuses bad options.
#include "core/model/latent_refinement.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/model/motion_prior.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/core/model/tiny_options.h"
#include "tests/support/body_fixtures.h"
#include "tests/support/test_support.h"

namespace motionprior::model {
namespace {

struct Fixture {
  MotionPrior prior{testing::TinyModelOptions()};
  MotionBatch batch;
  torch::Tensor mu;
};

Fixture Make() {
  torch::manual_seed(11);
  Fixture f;
  f.prior->eval();
  std::vector<motion::BodyMotion> clips = {testing::SyntheticMotion(40, 20.0, 1), testing::SyntheticMotion(30, 15.0, 2)};
  std::vector<const motion::BodyMotion*> pointers = {&clips[0], &clips[1]};
  f.batch = *MakeMotionBatch(pointers, 4);
  torch::NoGradGuard no_grad;
  f.mu = f.prior->Encode(f.batch).mu;
  return f;
}

TEST(LatentRefinementTest, LowersTheLossAndStopsAtItsIterationBudget) {
  Fixture f = Make();
  auto body = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
  ASSERT_TRUE(body.ok());
  const auto before = f.prior->parameters()[0].clone();
  RefinementOptions options;
  options.max_iterations = 25;
  // The untrained decoder barely depends on z (its output layer starts small):
  // large steps make the effect visible.
  options.learning_rate = 0.3;
  RefinementSummary summary;
  auto z = RefineLatents(*f.prior, f.batch, f.mu, options, &*body, &summary);
  ASSERT_TRUE(z.ok()) << z.status();
  EXPECT_EQ(summary.iterations, 25);
  EXPECT_EQ(summary.stop_reason, "iterations");
  EXPECT_LT(summary.final_loss, 0.9 * summary.initial_loss);
  EXPECT_EQ(z->sizes(), f.mu.sizes());
  EXPECT_GT((*z - f.mu).abs().max().item<double>(), 1e-4);
  // The network is not written to: same weights, no gradients accumulated.
  EXPECT_TRUE(torch::equal(before, f.prior->parameters()[0]));
  for (const auto& p : f.prior->parameters()) EXPECT_FALSE(p.grad().defined());
  EXPECT_FALSE(z->requires_grad());

  // More budget, lower loss; no body model (no joint term) works too.
  RefinementSummary longer;
  options.max_iterations = 80;
  ASSERT_TRUE(RefineLatents(*f.prior, f.batch, f.mu, options, nullptr, &longer).ok());
  RefinementSummary shorter;
  options.max_iterations = 10;
  ASSERT_TRUE(RefineLatents(*f.prior, f.batch, f.mu, options, nullptr, &shorter).ok());
  EXPECT_LT(longer.final_loss, shorter.final_loss);
}

TEST(LatentRefinementTest, HonoursTimeAndConvergenceBudgets) {
  Fixture f = Make();
  RefinementOptions options;
  options.max_iterations = 100000;
  options.max_milliseconds = 30;
  RefinementSummary summary;
  ASSERT_TRUE(RefineLatents(*f.prior, f.batch, f.mu, options, nullptr, &summary).ok());
  EXPECT_EQ(summary.stop_reason, "time");
  EXPECT_LT(summary.iterations, 100000);
  EXPECT_LT(summary.milliseconds, 30 + 1000) << "no step begun that would end past the budget";

  options.max_milliseconds = 0;
  options.max_iterations = 5000;
  options.patience = 5;
  options.tolerance = 0.05;  // Stops soon: 5 steps without a 5 % gain.
  ASSERT_TRUE(RefineLatents(*f.prior, f.batch, f.mu, options, nullptr, &summary).ok());
  EXPECT_EQ(summary.stop_reason, "converged");
  EXPECT_LT(summary.iterations, 5000);

  options = RefinementOptions();
  ASSERT_TRUE(RefineLatents(*f.prior, f.batch, f.mu, options, nullptr, &summary).ok());
  EXPECT_EQ(summary.stop_reason, "no budget");
  EXPECT_EQ(summary.iterations, 0);
  EXPECT_DOUBLE_EQ(summary.final_loss, summary.initial_loss);
}

TEST(LatentRefinementTest, BadOptionsAreRefusedNamingTheField) {
  Fixture f = Make();
  for (auto [field, mutate] : std::vector<std::pair<std::string, std::function<void(RefinementOptions&)>>>{
           {"max_iterations", [](RefinementOptions& o) { o.max_iterations = -1; }},
           {"max_milliseconds", [](RefinementOptions& o) { o.max_milliseconds = -5; }},
           {"learning_rate", [](RefinementOptions& o) { o.learning_rate = 0; }},
           {"prior_weight", [](RefinementOptions& o) { o.prior_weight = std::nan(""); }}}) {
    RefinementOptions options;
    mutate(options);
    auto r = RefineLatents(*f.prior, f.batch, f.mu, options, nullptr, nullptr);
    ASSERT_FALSE(r.ok()) << field;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(r.status().message()).find(field), std::string::npos) << r.status();
  }
}

}  // namespace
}  // namespace motionprior::model
