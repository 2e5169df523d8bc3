// The serving path of the prior against the training path it replaces:
// MotionDecoderImpl::DecodeSparse against forward(), JointRig against
// BodyJoints, and MotionPriorRuntime::Decode against both put together, on
// the shipped prior and on a random tiny one.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/body/body_model.h"
#include "core/model/checkpoint.h"
#include "core/model/joint_rig.h"
#include "core/model/losses.h"
#include "core/model/motion_batch.h"
#include "core/model/motion_prior.h"
#include "core/model/prior_runtime.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/core/model/tiny_options.h"
#include "tests/support/body_fixtures.h"

namespace motionprior::model {
namespace {

const std::string kRoot = MOTIONPRIOR_SOURCE_DIR;

MotionPrior ShippedPrior() {
  auto loaded = LoadCheckpoint(kRoot + "/models/prior.ckpt");
  EXPECT_TRUE(loaded.ok()) << loaded.status();
  loaded->model->eval();
  return loaded->model;
}

MotionPrior RandomTinyPrior(uint64_t seed) {
  torch::manual_seed(seed);
  MotionPrior prior(testing::TinyModelOptions());
  prior->eval();
  return prior;
}

double MaxAbsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  EXPECT_EQ(a.sizes(), b.sizes());
  return (a.to(torch::kDouble) - b.to(torch::kDouble)).abs().max().item<double>();
}

double RmsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a.to(torch::kDouble) - b.to(torch::kDouble)).square().mean().sqrt().item<double>();
}

struct Case {
  torch::Tensor z, betas, duration, tau;
};

// Latents far wilder than trained ones (z ~ N(0, 1)), durations 0.5-5.5 s,
// sorted random tau with extrapolation on both sides.
Case RandomCase(const MotionPriorOptions& o, int64_t n) {
  Case c;
  c.z = torch::randn({o.num_primitives, o.latent_dim});
  c.betas = torch::randn({o.num_betas});
  c.duration = torch::full({}, 0.5 + 5.0 * torch::rand({}).item<double>());
  c.tau = std::get<0>(torch::sort(torch::rand({n}) * 1.4 - 0.2));
  return c;
}

DecoderOutput Forward(MotionPrior& prior, const Case& c, torch::ScalarType dtype = torch::kFloat) {
  return prior->Decode(c.z.unsqueeze(0).to(dtype), c.betas.unsqueeze(0).to(dtype), c.duration.view({1}).to(dtype),
                       c.tau.unsqueeze(0).to(dtype));
}

void ExpectSparseMatchesForward(MotionPrior prior, uint64_t seed) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(seed);
  for (double negligible : {0.0, kNegligibleBlendWeight}) {
    for (int trial = 0; trial < 10; ++trial) {
      const Case c = RandomCase(prior->options, 97);
      const DecoderOutput full = Forward(prior, c);
      const SparseDecoderOutput sparse = prior->DecodeSparse(c.z, c.betas, c.duration, c.tau, negligible);
      // Both are float32 with sums in different orders: on these wild z the
      // shipped mp-prior-2.2 differs by up to 1.5e-5 (how close each is to
      // the exact result: IsAsAccurateAsTheFloat32Forward).
      EXPECT_LT(MaxAbsDiff(sparse.rotations, full.rotations[0]), 3e-5) << "trial " << trial << ", " << negligible;
      EXPECT_LT(MaxAbsDiff(sparse.translation, full.translation[0]), 3e-5) << "trial " << trial << ", " << negligible;
    }
  }
}

TEST(SparseDecodeTest, MatchesTheTrainingForwardOnTheShippedPrior) { ExpectSparseMatchesForward(ShippedPrior(), 1); }

TEST(SparseDecodeTest, MatchesTheTrainingForwardOnARandomTinyPrior) {
  ExpectSparseMatchesForward(RandomTinyPrior(2), 3);
}

// Both are float32; against a float64 forward, the sparse path is as close
// as the training path is. Compared by RMS over all trials: the single worst
// element of either path is round-off that moves with the weights (with
// mp-prior-3.4 the sparse path's worst was 1.9x the forward's, its RMS 2.2e-7
// against 2.1e-7).
TEST(SparseDecodeTest, IsAsAccurateAsTheFloat32Forward) {
  torch::NoGradGuard no_grad;
  MotionPrior prior = ShippedPrior();
  MotionPrior exact = ShippedPrior();
  exact->to(torch::kDouble);
  torch::manual_seed(4);
  double forward_squares = 0, sparse_squares = 0;
  for (int trial = 0; trial < 10; ++trial) {
    const Case c = RandomCase(prior->options, 97);
    const torch::Tensor reference = Forward(exact, c, torch::kDouble).rotations[0];
    forward_squares += std::pow(RmsDiff(Forward(prior, c).rotations[0], reference), 2);
    sparse_squares += std::pow(
        RmsDiff(prior->DecodeSparse(c.z, c.betas, c.duration, c.tau, kNegligibleBlendWeight).rotations, reference),
        2);
  }
  const double forward_error = std::sqrt(forward_squares / 10), sparse_error = std::sqrt(sparse_squares / 10);
  EXPECT_LT(sparse_error, 1.5 * forward_error + 1e-8) << "forward() is off by " << forward_error << " RMS";
}

TEST(SparseDecodeTest, EvaluatesOnlyThePrimitivesAroundEachTimestamp) {
  torch::NoGradGuard no_grad;
  MotionPrior prior = ShippedPrior();
  const int64_t m = prior->options.num_primitives, n = 31;
  torch::manual_seed(5);
  Case c = RandomCase(prior->options, n);
  c.tau = torch::linspace(0, 1, n);  // 1 s at 30 fps, as the service benchmark decodes.
  EXPECT_EQ(prior->DecodeSparse(c.z, c.betas, c.duration, c.tau, 0.0).evaluated_pairs, m * n);
  const int64_t pairs = prior->DecodeSparse(c.z, c.betas, c.duration, c.tau, kNegligibleBlendWeight).evaluated_pairs;
  EXPECT_GE(pairs, n);          // Every timestamp keeps its own primitive...
  EXPECT_LE(pairs, m * n / 2);  // ...and a few neighbours, not all m (measured: ~3 of 8).
}

// Thousands of timestamps go through the MLP in several passes. Judged like
// IsAsAccurateAsTheFloat32Forward, against the float64 forward: on these wild
// z the float32 paths differ from each other by up to 8e-5 with mp-prior-2.3
// (summation order; 2.2 stayed under 1e-5), so a fixed bound between the two
// measured the weights, not the sparse path. The worst of 480,000 rounding
// errors is one draw, and noisy: with mp-prior-3.2 the sparse path's worst is
// 2.1x the forward's (1.3e-5 vs 6.1e-6) while their RMS errors are 1.01x
// (1.52e-7 vs 1.50e-7), so the RMS is compared. A pass that dropped or
// misplaced a primitive would be off by far more than either bound.
TEST(SparseDecodeTest, LongDecodesMatchTheTrainingForwardToo) {
  torch::NoGradGuard no_grad;
  MotionPrior prior = ShippedPrior();
  MotionPrior exact = ShippedPrior();
  exact->to(torch::kDouble);
  torch::manual_seed(9);
  const Case c = RandomCase(prior->options, 4000);
  const SparseDecoderOutput sparse = prior->DecodeSparse(c.z, c.betas, c.duration, c.tau, kNegligibleBlendWeight);
  EXPECT_GT(sparse.evaluated_pairs, 8192);
  const DecoderOutput full = Forward(prior, c);
  const DecoderOutput reference = Forward(exact, c, torch::kDouble);
  const double forward_rotation = RmsDiff(full.rotations[0], reference.rotations[0]);
  const double forward_translation = RmsDiff(full.translation[0], reference.translation[0]);
  EXPECT_LT(RmsDiff(sparse.rotations, reference.rotations[0]), 1.5 * forward_rotation + 1e-8)
      << "forward()'s RMS error is " << forward_rotation;
  EXPECT_LT(RmsDiff(sparse.translation, reference.translation[0]), 1.5 * forward_translation + 1e-8)
      << "forward()'s RMS error is " << forward_translation;
  EXPECT_LT(MaxAbsDiff(sparse.rotations, reference.rotations[0]), 3e-5);  // float32 rounding, as above
  EXPECT_LT(MaxAbsDiff(sparse.translation, reference.translation[0]), 3e-5);
  EXPECT_LT(MaxAbsDiff(sparse.rotations, full.rotations[0]), 2e-4);  // and both near each other
}

TEST(JointRigTest, MatchesBodyJoints) {
  torch::NoGradGuard no_grad;
  const body::BodyModel& body = testing::OpenBodyModel();
  const JointRig rig = JointRig::FromBodyModel(body);
  torch::manual_seed(6);
  const int64_t n = 40;
  const torch::Tensor rotations =
      geometry::MatrixToSixD(geometry::AxisAngleToMatrix(torch::randn({n, 20, 3}, torch::kDouble)));
  const torch::Tensor translation = torch::randn({n, 3}, torch::kDouble);
  for (int64_t betas_given : {int64_t{0}, int64_t{8}, body.num_betas() + 3}) {
    const torch::Tensor betas = torch::randn({betas_given}, torch::kDouble);
    const torch::Tensor fast = rig.PosedJoints(betas.to(torch::kFloat), rotations.to(torch::kFloat),
                                               translation.to(torch::kFloat));
    ASSERT_EQ(fast.sizes(), (std::vector<int64_t>{n, 22, 3}));
    // BodyJoints ignores coefficients beyond the model's, as the rig does.
    const torch::Tensor used = betas.narrow(0, 0, std::min(betas_given, body.num_betas())).unsqueeze(0);
    const torch::Tensor exact = BodyJoints(body, used, rotations.to(torch::kFloat).to(torch::kDouble).unsqueeze(0),
                                           translation.to(torch::kFloat).to(torch::kDouble).unsqueeze(0))[0];
    EXPECT_LT(MaxAbsDiff(fast, exact), 1e-6) << betas_given << " betas";
    const torch::Tensor float_path = BodyJoints(body, used.to(torch::kFloat), rotations.to(torch::kFloat).unsqueeze(0),
                                                translation.to(torch::kFloat).unsqueeze(0))[0];
    EXPECT_LT(MaxAbsDiff(fast, float_path), 2e-5) << betas_given << " betas";
  }
}

// Decode = the training forward, the heading and origin put back, and the
// body model's joints, as the runtime computed them before the serving path.
TEST(RuntimeDecodeTest, MatchesTheTrainingPathAndRepeatsBitForBit) {
  torch::NoGradGuard no_grad;
  auto runtime = MotionPriorRuntime::Load(
      {.checkpoint = kRoot + "/models/prior.ckpt", .body_model = kRoot + "/models/open_body.npz"});
  ASSERT_TRUE(runtime.ok()) << runtime.status();
  motion::BodyMotion clip = testing::SyntheticMotion(90, 30.0, 7);
  // Turned and moved away from the origin, on another clock.
  auto [turned, moved] = RotateRootAboutVertical(clip.rotations, clip.translation, torch::full({}, 2.0));
  clip.rotations = turned;
  clip.translation = moved + torch::tensor({3.0f, 0.0f, -1.5f});
  clip.timestamps = clip.timestamps + 100.0f;
  auto latents = (*runtime)->Encode(clip);
  ASSERT_TRUE(latents.ok()) << latents.status();
  const torch::Tensor t = torch::tensor({99.5, 100.0, 100.01, 100.7, 100.7, 101.3, 102.2, 102.966, 103.5}, torch::kDouble);
  auto decoded = (*runtime)->Decode(*latents, t, {.joints = true});
  ASSERT_TRUE(decoded.ok()) << decoded.status();

  MotionPrior prior = (*runtime)->checkpoint().model;
  const torch::Tensor tau = ((t - latents->start_time) / latents->duration).to(torch::kFloat).unsqueeze(0);
  const DecoderOutput full = prior->Decode(latents->z.unsqueeze(0), latents->betas.unsqueeze(0),
                                           torch::full({1}, latents->duration, torch::kFloat), tau);
  auto [rotations, translation] = RotateRootAboutVertical(full.rotations[0], full.translation[0],
                                                          torch::full({}, latents->heading, torch::kFloat));
  translation = translation + latents->origin;
  EXPECT_LT(MaxAbsDiff(decoded->motion.rotations, rotations), 1e-5);
  EXPECT_LT(MaxAbsDiff(decoded->motion.translation, translation), 1e-5);
  const torch::Tensor joints = BodyJoints((*runtime)->body_model(), latents->betas.unsqueeze(0).to(torch::kDouble),
                                          rotations.unsqueeze(0).to(torch::kDouble),
                                          translation.unsqueeze(0).to(torch::kDouble))[0];
  EXPECT_LT(MaxAbsDiff(decoded->joints, joints), 2e-5);

  // Another motion decoded in between changes nothing, to the last bit.
  motion::BodyMotion other = testing::SyntheticMotion(40, 30.0, 8);
  auto other_latents = (*runtime)->Encode(other);
  ASSERT_TRUE(other_latents.ok());
  ASSERT_TRUE((*runtime)->Decode(*other_latents, other.timestamps, {.joints = true}).ok());
  auto again = (*runtime)->Decode(*latents, t, {.joints = true});
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(torch::equal(again->motion.rotations, decoded->motion.rotations));
  EXPECT_TRUE(torch::equal(again->motion.translation, decoded->motion.translation));
  EXPECT_TRUE(torch::equal(again->joints, decoded->joints));
}

}  // namespace
}  // namespace motionprior::model
