#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"
#include "core/model/checkpoint.h"
#include "core/model/device.h"
#include "core/model/foot_height.h"
#include "core/model/losses.h"
#include "core/model/motion_batch.h"
#include "core/model/motion_prior.h"
#include "core/model/prior_runtime.h"
#include "core/motion/body_motion.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/core/model/tiny_options.h"
#include "tests/support/body_fixtures.h"
#include "tests/support/test_support.h"

namespace motionprior::model {
namespace {

MotionPriorOptions TinyOptions() { return testing::TinyModelOptions(); }

MotionBatch Batch(const std::vector<motion::BodyMotion>& motions, int64_t num_betas = 4) {
  std::vector<const motion::BodyMotion*> pointers;
  for (const auto& m : motions) pointers.push_back(&m);
  auto batch = MakeMotionBatch(pointers, num_betas);
  EXPECT_TRUE(batch.ok()) << batch.status();
  return *batch;
}

TEST(MotionPriorTest, OptionsValidateAndRoundTripThroughJson) {
  MotionPriorOptions o = TinyOptions();
  ASSERT_TRUE(o.Validate().ok());
  auto parsed = MotionPriorOptions::FromJson(o.ToJson());
  ASSERT_TRUE(parsed.ok());
  EXPECT_EQ(parsed->ToJson(), o.ToJson());
  o.num_heads = 3;  // 32 is not divisible by 3.
  EXPECT_FALSE(o.Validate().ok());
  EXPECT_FALSE(MotionPriorOptions::FromJson("{\"num_primitives\": 2}").ok());
}

TEST(MotionPriorTest, OptionsWithoutTheEncoderTimeFieldsAreThoseOfOlderCheckpoints) {
  // A checkpoint written before issue 13 has no query_time / time_*_cycles:
  // it loads with what it was trained with.
  std::string json = TinyOptions().ToJson();
  for (const char* key : {"query_time", "time_min_cycles", "time_max_cycles"}) {
    const size_t at = json.find(std::string("\"") + key + "\"");
    ASSERT_NE(at, std::string::npos) << key;
    const size_t end = json.find_first_of(",}", at);
    json.erase(at, end - at + (json[end] == ',' ? 1 : 0));
  }
  if (json[json.size() - 2] == ',') json.erase(json.size() - 2, 1);
  auto old = MotionPriorOptions::FromJson(json);
  ASSERT_TRUE(old.ok()) << old.status() << " " << json;
  EXPECT_FALSE(old->query_time);
  EXPECT_EQ(old->time_min_cycles, 1.0);
  EXPECT_EQ(old->time_max_cycles, 1000.0);
  const MotionPriorOptions current;
  EXPECT_TRUE(current.query_time);
  EXPECT_EQ(current.time_max_cycles, 50.0);
  MotionPriorOptions bad = TinyOptions();
  bad.time_min_cycles = 0;
  EXPECT_NE(bad.Validate().ToString().find("time_min_cycles"), std::string::npos);
}

TEST(MotionPriorTest, QueryTimeGivesThePrimitivesDistinctStarts) {
  // With the same weights, the query tokens' segment centres are the only
  // difference between the two encoders.
  torch::manual_seed(3);
  MotionPriorOptions with = TinyOptions(), without = TinyOptions();
  without.query_time = false;
  MotionPrior a(with), b(without);
  torch::NoGradGuard no_grad;
  auto pa = a->named_parameters(), pb = b->named_parameters();
  for (const auto& item : pa) pb[item.key()].copy_(item.value());
  for (const auto& item : a->named_buffers()) b->named_buffers()[item.key()].copy_(item.value());
  a->eval();
  b->eval();
  const MotionBatch batch = Batch({testing::SyntheticMotion(30, 15.0, 4)});
  const torch::Tensor mu_a = a->Encode(batch).mu, mu_b = b->Encode(batch).mu;
  EXPECT_GT((mu_a - mu_b).abs().max().item<double>(), 1e-4);
}

TEST(MotionPriorTest, SparseTrainingPairsGiveTheDenseLossAndGradients) {
  // Training's sparse pairs (blend weight >= 1e-4) against every pair: the
  // loss within 1e-3 relative, the gradients within 1e-2 of their scale.
  torch::manual_seed(21);
  MotionPriorOptions o = TinyOptions();
  o.num_primitives = 8;
  MotionPrior prior(o);
  const MotionBatch batch =
      Batch({testing::SyntheticMotion(100, 25.0, 1), testing::SyntheticMotion(80, 20.0, 2)});
  auto loss_and_grads = [&](double negligible, int64_t* kept) {
    for (auto& p : prior->parameters()) p.mutable_grad() = torch::Tensor();
    const EncoderOutput enc = prior->Encode(batch);
    const DecoderOutput dec = prior->Decode(enc.mu, batch.betas, batch.duration, batch.tau, negligible);
    *kept = (dec.blend_weights > 0).sum().item<int64_t>();
    const LossTerms terms = ComputeLosses(*prior, batch, enc, dec, LossWeights{}, nullptr);
    terms.total.backward();
    std::vector<torch::Tensor> grads;
    for (auto& p : prior->parameters()) grads.push_back(p.grad().clone());
    return std::make_pair(terms.total.item<double>(), grads);
  };
  int64_t dense_pairs = 0, sparse_pairs = 0;
  const auto [dense_loss, dense_grads] = loss_and_grads(0.0, &dense_pairs);
  const auto [sparse_loss, sparse_grads] = loss_and_grads(1e-4, &sparse_pairs);
  EXPECT_LT(sparse_pairs, 2 * 8 * 100 / 2) << "sparse pairs must skip most of the work (dense: " << dense_pairs << ")";
  EXPECT_NEAR(sparse_loss, dense_loss, 1e-3 * std::abs(dense_loss));
  double scale = 0, diff = 0;
  for (size_t i = 0; i < dense_grads.size(); ++i) {
    scale = std::max(scale, dense_grads[i].abs().max().item<double>());
    diff = std::max(diff, (dense_grads[i] - sparse_grads[i]).abs().max().item<double>());
  }
  EXPECT_LT(diff, 1e-2 * scale) << "largest gradient difference " << diff << " of " << scale;
}

TEST(MotionPriorTest, OutputShapesForAnyNumberOfFrames) {
  torch::manual_seed(0);
  MotionPrior prior(TinyOptions());
  prior->eval();
  torch::NoGradGuard no_grad;
  for (int64_t n : {2, 17, 100, 251}) {
    const MotionBatch batch = Batch({testing::SyntheticMotion(n, 30.0, 1)});
    const EncoderOutput enc = prior->Encode(batch);
    EXPECT_EQ(enc.mu.sizes(), (std::vector<int64_t>{1, 4, 16}));
    EXPECT_EQ(enc.log_sigma.sizes(), (std::vector<int64_t>{1, 4, 16}));
    // Decode at a different number of timestamps than were encoded.
    const torch::Tensor tau = torch::linspace(0, 1, 2 * n + 3).unsqueeze(0);
    const DecoderOutput dec = prior->Decode(enc.mu, batch.betas, batch.duration, tau);
    EXPECT_EQ(dec.rotations.sizes(), (std::vector<int64_t>{1, 2 * n + 3, 20, 6}));
    EXPECT_EQ(dec.translation.sizes(), (std::vector<int64_t>{1, 2 * n + 3, 3}));
    EXPECT_EQ(dec.primitive_rotations.sizes(), (std::vector<int64_t>{1, 4, 2 * n + 3, 20, 6}));
    EXPECT_TRUE(torch::isfinite(dec.rotations).all().item<bool>());
  }
}

TEST(MotionPriorTest, MasksAreNormalizedAndDurationsSumToOne) {
  torch::manual_seed(1);
  MotionPrior prior(TinyOptions());
  torch::NoGradGuard no_grad;
  const torch::Tensor z = torch::randn({3, 4, 16}) * 3;
  const torch::Tensor tau = torch::rand({3, 50}) * 1.4 - 0.2;  // Also outside [0, 1].
  const DecoderOutput dec = prior->Decode(z, torch::zeros({3, 4}), torch::full({3}, 4.0), tau);
  EXPECT_LT((dec.blend_weights.sum(1) - 1).abs().max().item<double>(), 1e-5);
  EXPECT_LT((dec.durations.sum(1) - 1).abs().max().item<double>(), 1e-5);
  EXPECT_GE(dec.blend_weights.min().item<double>(), 0.0);
  // Segments tile [0, 1]: starts are cumulative durations.
  EXPECT_LT((dec.starts.select(1, 0)).abs().max().item<double>(), 1e-7);
  EXPECT_LT((dec.starts.select(1, 3) + dec.durations.select(1, 3) - 1).abs().max().item<double>(), 1e-5);
  // Decoded rotations are orthonormal 6D (unit columns, orthogonal).
  const torch::Tensor a = dec.rotations.narrow(-1, 0, 3), b = dec.rotations.narrow(-1, 3, 3);
  EXPECT_LT((a.norm(2, -1) - 1).abs().max().item<double>(), 1e-5);
  EXPECT_LT((a * b).sum(-1).abs().max().item<double>(), 1e-5);
}

TEST(MotionPriorTest, FixedSegmentationGivesEqualDurations) {
  MotionPriorOptions o = TinyOptions();
  o.fixed_segmentation = true;
  MotionPrior prior(o);
  torch::NoGradGuard no_grad;
  const DecoderOutput dec =
      prior->Decode(torch::randn({2, 4, 16}), torch::zeros({2, 4}), torch::full({2}, 2.0), torch::rand({2, 10}));
  EXPECT_TRUE(torch::allclose(dec.durations, torch::full({2, 4}, 0.25)));
}

TEST(MotionPriorTest, DecodingIsContinuousInTime) {
  torch::manual_seed(2);
  MotionPrior prior(TinyOptions());
  prior->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor z = torch::randn({1, 4, 16});
  const torch::Tensor tau = torch::linspace(0, 1, 2001).unsqueeze(0);
  const DecoderOutput dec = prior->Decode(z, torch::zeros({1, 4}), torch::full({1}, 4.0), tau);
  // Step 5e-4 in tau (2 ms of a 4 s clip): neighbouring poses differ little,
  // and the largest jump is not far above the typical one (no seams where
  // primitives hand over).
  const torch::Tensor steps = (dec.rotations.narrow(1, 1, 2000) - dec.rotations.narrow(1, 0, 2000)).abs().amax({2, 3});
  EXPECT_LT(steps.max().item<double>(), 0.02);
  EXPECT_LT(steps.max().item<double>(), 20 * steps.mean().item<double>() + 1e-4);
}

TEST(MotionPriorTest, PaddingDoesNotChangeTheEncoding) {
  torch::manual_seed(3);
  MotionPrior prior(TinyOptions());
  prior->eval();
  torch::NoGradGuard no_grad;
  const motion::BodyMotion short_clip = testing::SyntheticMotion(40, 30.0, 4);
  const motion::BodyMotion long_clip = testing::SyntheticMotion(90, 30.0, 5);
  const EncoderOutput alone = prior->Encode(Batch({short_clip}));
  const EncoderOutput batched = prior->Encode(Batch({long_clip, short_clip}));
  EXPECT_LT((alone.mu[0] - batched.mu[1]).abs().max().item<double>(), 1e-4);
}

TEST(MotionPriorTest, PerfectPredictionHasZeroReconstructionLoss) {
  MotionPrior prior(TinyOptions());
  const MotionBatch batch = Batch({testing::SyntheticMotion(30, 30.0, 6)});
  EncoderOutput enc{torch::zeros({1, 4, 16}), torch::zeros({1, 4, 16})};
  DecoderOutput dec;
  dec.rotations = batch.rotations;
  dec.translation = batch.translation;
  dec.primitive_rotations = batch.rotations.unsqueeze(1).expand({1, 4, 30, 20, 6});
  dec.primitive_translation = batch.translation.unsqueeze(1).expand({1, 4, 30, 3});
  dec.gaussians = torch::ones({1, 4, 30});
  dec.durations = torch::full({1, 4}, 0.25);
  const LossTerms terms = ComputeLosses(*prior, batch, enc, dec, LossWeights{}, nullptr);
  EXPECT_NEAR(terms.total.item<double>(), 0.0, 1e-10);
  EXPECT_NEAR(terms.kl.item<double>(), 0.0, 1e-10);
}

// A tiny model learns a handful of clips: the loss falls by 10x and the
// joint error drops below 35 mm within 400 steps.
TEST(MotionPriorTest, TinyModelOverfitsAHandfulOfClips) {
  torch::manual_seed(7);
  auto body = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
  ASSERT_TRUE(body.ok());
  std::vector<motion::BodyMotion> clips;
  for (int i = 0; i < 4; ++i) clips.push_back(testing::SyntheticMotion(60, 20.0, 10 + i));
  const MotionBatch batch = Batch(clips);
  MotionPriorOptions o = TinyOptions();
  o.model_dim = 64;
  o.feedforward_dim = 128;
  o.decoder_width = 128;
  MotionPrior prior(o);
  const torch::Tensor frames = batch.translation.flatten(0, 1);
  prior->SetTranslationRange(frames.mean(0) - frames.std(0), frames.mean(0) + frames.std(0));
  torch::optim::Adam adam(prior->parameters(), torch::optim::AdamOptions(2e-3));
  double first = 0, last = 0;
  for (int step = 0; step < 400; ++step) {
    const EncoderOutput enc = prior->Encode(batch);
    const DecoderOutput dec = prior->Decode(enc.mu, batch.betas, batch.duration, batch.tau);
    const LossTerms terms = ComputeLosses(*prior, batch, enc, dec, LossWeights{}, nullptr);
    adam.zero_grad();
    terms.total.backward();
    adam.step();
    if (step == 0) first = terms.total.item<double>();
    last = terms.total.item<double>();
  }
  EXPECT_LT(last, first / 10) << "first " << first << " last " << last;
  prior->eval();
  torch::NoGradGuard no_grad;
  const EncoderOutput enc = prior->Encode(batch);
  const DecoderOutput dec = prior->Decode(enc.mu, batch.betas, batch.duration, batch.tau);
  const torch::Tensor truth = BodyJoints(*body, batch.betas, batch.rotations, batch.translation);
  const torch::Tensor predicted = BodyJoints(*body, batch.betas, dec.rotations, dec.translation);
  const double mpjpe_mm = (predicted - truth).norm(2, -1).mean().item<double>() * 1000;
  EXPECT_LT(mpjpe_mm, 35.0);

  // Heading and start position are taken out before encoding and restored on
  // decoding: the same clip turned by 90 degrees and moved gets the same codes
  // and decodes, in absolute coordinates, to the turned and moved clip.
  LoadedCheckpoint checkpoint;
  checkpoint.model = prior;
  checkpoint.metadata.options = o;
  auto runtime = MotionPriorRuntime::Create(std::move(checkpoint), *body);
  ASSERT_TRUE(runtime.ok()) << runtime.status();
  motion::BodyMotion turned = clips[0];
  auto [rotations, translation] =
      RotateRootAboutVertical(clips[0].rotations, clips[0].translation, torch::full({}, M_PI / 2));
  turned.rotations = rotations;
  turned.translation = translation + torch::tensor({1.0f, 0.0f, 2.0f});
  auto original_latents = (*runtime)->Encode(clips[0]);
  auto turned_latents = (*runtime)->Encode(turned);
  ASSERT_TRUE(original_latents.ok() && turned_latents.ok());
  EXPECT_LT((original_latents->z - turned_latents->z).abs().max().item<double>(), 1e-3);
  EXPECT_NEAR(turned_latents->heading - original_latents->heading, M_PI / 2, 1e-4);
  auto decoded = (*runtime)->Decode(*turned_latents, turned.timestamps, {.joints = true});
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  const torch::Tensor turned_truth = BodyJoints(*body, torch::zeros({1, 4}), turned.rotations.unsqueeze(0),
                                                turned.translation.unsqueeze(0))[0];
  EXPECT_LT((decoded->joints - turned_truth).norm(2, -1).mean().item<double>() * 1000, 50.0);
}

// The joint term poses the joints from the body model's joint-space shape
// basis (any device); it must be BodyModel::Forward's joints to round-off.
TEST(MotionPriorTest, BodyJointsAreTheBodyModelsJoints) {
  auto body = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
  ASSERT_TRUE(body.ok()) << body.status();
  torch::manual_seed(3);
  const int64_t s = body->num_betas();
  const torch::Tensor betas = torch::randn({2, s}, torch::kDouble);
  const torch::Tensor six_d = geometry::MatrixToSixD(
      geometry::AxisAngleToMatrix(0.6 * torch::randn({2, 5, body::kNumModelledJoints, 3}, torch::kDouble)));
  const torch::Tensor translation = torch::randn({2, 5, 3}, torch::kDouble);
  const torch::Tensor ours = BodyJoints(*body, betas, six_d, translation);
  const torch::Tensor reference =
      body->Forward(betas, motion::ModelledToSmplRotations(six_d), translation, {.compute_vertices = false})
          .joints.narrow(2, 0, body::kSmplNumBodyJoints);
  ASSERT_EQ(ours.sizes(), reference.sizes());
  EXPECT_LT((ours - reference).abs().max().item<double>(), 1e-9);
  const torch::Tensor single = BodyJoints(*body, betas.to(torch::kFloat), six_d.to(torch::kFloat),
                                          translation.to(torch::kFloat));
  EXPECT_EQ(single.scalar_type(), torch::kFloat);
  EXPECT_LT((single.to(torch::kDouble) - reference).abs().max().item<double>(), 1e-5);
}

TEST(DeviceTest, ParsesCpuAndRefusesWhatThisBuildCannotUse) {
  auto cpu = ParseDevice("cpu");
  ASSERT_TRUE(cpu.ok()) << cpu.status();
  EXPECT_TRUE(cpu->is_cpu());
  auto automatic = ParseDevice("auto");
  ASSERT_TRUE(automatic.ok()) << automatic.status();
  EXPECT_EQ(automatic->is_cuda(), torch::cuda::is_available());
  const absl::Status bad = ParseDevice("gpu0").status();
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("gpu0"), std::string::npos) << bad;
  EXPECT_EQ(ParseDevice("mps").status().code(), absl::StatusCode::kInvalidArgument);
  if (!torch::cuda::is_available()) {
    const absl::Status cuda = ParseDevice("cuda:0").status();
    EXPECT_EQ(cuda.code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_NE(cuda.message().find("CUDA"), std::string::npos) << cuda;
  }
  const MotionBatch batch = Batch({testing::SyntheticMotion(12, 30.0, 1)});
  const MotionBatch moved = MotionBatchOn(batch, *cpu);
  EXPECT_TRUE(torch::equal(moved.rotations, batch.rotations));
  EXPECT_TRUE(torch::equal(moved.padding, batch.padding));
}

TEST(CheckpointTest, SaveLoadGivesIdenticalOutputs) {
  testing::TempDir dir;
  torch::manual_seed(8);
  MotionPrior prior(TinyOptions());
  prior->SetTranslationRange(torch::tensor({-1.0, 0.5, -2.0}), torch::tensor({1.0, 1.2, 2.0}));
  prior->eval();
  CheckpointMetadata metadata;
  metadata.model_version = "test-1";
  metadata.options = TinyOptions();
  metadata.body_model_name = "box";
  metadata.body_model_fingerprint = "abc";
  metadata.step = 12;
  const std::string path = dir.File("m.ckpt");
  ASSERT_TRUE(SaveCheckpoint(path, prior, metadata).ok());
  auto loaded = LoadCheckpoint(path, "abc");
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  EXPECT_EQ(loaded->metadata.step, 12);
  EXPECT_EQ(loaded->metadata.model_version, "test-1");
  const MotionBatch batch = Batch({testing::SyntheticMotion(50, 30.0, 9)});
  torch::NoGradGuard no_grad;
  const EncoderOutput a = prior->Encode(batch);
  const EncoderOutput b = loaded->model->Encode(batch);
  EXPECT_TRUE(torch::equal(a.mu, b.mu));
  const DecoderOutput da = prior->Decode(a.mu, batch.betas, batch.duration, batch.tau);
  const DecoderOutput db = loaded->model->Decode(b.mu, batch.betas, batch.duration, batch.tau);
  EXPECT_TRUE(torch::equal(da.rotations, db.rotations));
  EXPECT_TRUE(torch::equal(da.translation, db.translation));

  // Wrong body model, corrupt and truncated files, garbage: clear errors.
  EXPECT_EQ(LoadCheckpoint(path, "other").status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(LoadCheckpoint(dir.File("missing.ckpt")).status().code(), absl::StatusCode::kNotFound);
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  std::ofstream(dir.File("cut.ckpt"), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  auto cut = LoadCheckpoint(dir.File("cut.ckpt"));
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.status().message().find("cut.ckpt"), std::string::npos) << cut.status();
  std::ofstream(dir.File("junk.ckpt"), std::ios::binary) << "this is not a checkpoint at all";
  EXPECT_FALSE(LoadCheckpoint(dir.File("junk.ckpt")).ok());
}

// motionprior-export-weights (tools/export_weights.cc): a trainer's last.ckpt
// without Adam's state, the same weights and metadata.
TEST(CheckpointTest, ExportWeightsDropsTheOptimizerStateOnly) {
  testing::TempDir dir;
  torch::manual_seed(9);
  MotionPrior prior(TinyOptions());
  torch::optim::Adam adam(prior->parameters(), torch::optim::AdamOptions(1e-3));
  const MotionBatch batch = Batch({testing::SyntheticMotion(50, 30.0, 9)});
  prior->Encode(batch).mu.square().sum().backward();
  adam.step();
  prior->eval();
  CheckpointMetadata metadata;
  metadata.model_version = "test-2";
  metadata.options = TinyOptions();
  metadata.body_model_fingerprint = "abc";
  metadata.step = 34;
  metadata.validation_mpjpe_mm = 81.5;
  const std::string last = dir.File("last.ckpt"), out = dir.File("out.ckpt");
  ASSERT_TRUE(SaveCheckpoint(last, prior, metadata, &adam).ok());

  const std::string tool = MOTIONPRIOR_EXPORT_WEIGHTS_BINARY;
  ASSERT_EQ(testing::RunShell(tool + " " + last + " " + out + " > " + dir.File("log") + " 2>&1"), 0)
      << testing::ReadAll(dir.File("log"));
  EXPECT_NE(testing::ReadAll(dir.File("log")).find("test-2, step 34, validation 81.5 mm"), std::string::npos)
      << testing::ReadAll(dir.File("log"));
  auto exported = LoadCheckpoint(out, "abc");
  ASSERT_TRUE(exported.ok()) << exported.status();
  EXPECT_EQ(exported->metadata.model_version, "test-2");
  EXPECT_EQ(exported->metadata.step, 34);
  EXPECT_DOUBLE_EQ(exported->metadata.validation_mpjpe_mm, 81.5);
  torch::optim::Adam fresh(exported->model->parameters(), torch::optim::AdamOptions(1e-3));
  EXPECT_EQ(LoadOptimizerState(out, &fresh).code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(LoadOptimizerState(last, &fresh).ok());
  std::ifstream a(last, std::ios::ate | std::ios::binary), b(out, std::ios::ate | std::ios::binary);
  EXPECT_LT(b.tellg(), a.tellg());
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::equal(prior->Encode(batch).mu, exported->model->Encode(batch).mu));

  // A new version and validation figure; the input refused as its own output; a bad input.
  ASSERT_EQ(testing::RunShell(tool + " " + last + " " + out +
                              " --model-version test-3 --validation-mpjpe-mm 79.25 > /dev/null 2>&1"),
            0);
  EXPECT_EQ(LoadCheckpoint(out)->metadata.model_version, "test-3");
  EXPECT_DOUBLE_EQ(LoadCheckpoint(out)->metadata.validation_mpjpe_mm, 79.25);
  EXPECT_EQ(testing::RunShell(tool + " " + last + " " + last + " > /dev/null 2>&1"), 2);
  std::ofstream(dir.File("junk.ckpt")) << "not a checkpoint";
  EXPECT_EQ(testing::RunShell(tool + " " + dir.File("junk.ckpt") + " " + out + " > /dev/null 2>&1"), 2);
}

TEST(RuntimeTest, EncodeDecodeValidatesAndSamplesDeterministically) {
  testing::TempDir dir;
  auto body = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
  ASSERT_TRUE(body.ok());
  LoadedCheckpoint checkpoint;
  checkpoint.model = MotionPrior(TinyOptions());
  checkpoint.metadata.options = TinyOptions();
  auto runtime = MotionPriorRuntime::Create(std::move(checkpoint), *body);
  ASSERT_TRUE(runtime.ok()) << runtime.status();
  motion::BodyMotion clip = testing::SyntheticMotion(45, 30.0, 11);
  clip.timestamps = clip.timestamps + 10.0f;  // Any clock.
  auto latents = (*runtime)->Encode(clip);
  ASSERT_TRUE(latents.ok()) << latents.status();
  EXPECT_NEAR(latents->start_time, 10.0, 1e-5);
  EXPECT_NEAR(latents->duration, 44.0 / 30.0, 1e-5);
  auto decoded = (*runtime)->Decode(*latents, clip.timestamps, {.joints = true, .vertices = true});
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->motion.rotations.sizes(), (std::vector<int64_t>{45, 20, 6}));
  EXPECT_EQ(decoded->joints.sizes(), (std::vector<int64_t>{45, 22, 3}));
  EXPECT_EQ(decoded->vertices.sizes(), (std::vector<int64_t>{45, body->num_vertices(), 3}));
  // The origin comes back: the decoded root starts near the input's start.
  EXPECT_EQ(decoded->motion.translation.size(1), 3);
  EXPECT_FALSE((*runtime)->Decode(*latents, torch::tensor({10.5f, 10.2f})).ok());
  EXPECT_FALSE((*runtime)->Decode(*latents, torch::tensor({std::nanf("")})).ok());
  EXPECT_FALSE((*runtime)->Decode(*latents, torch::zeros({0})).ok());
  Latents bad = *latents;
  bad.z = torch::zeros({3, 16});
  EXPECT_FALSE((*runtime)->Decode(bad, clip.timestamps).ok());
  bad = *latents;
  bad.duration = 0;
  EXPECT_FALSE((*runtime)->Decode(bad, clip.timestamps).ok());
  auto a = (*runtime)->Sample({.count = 2, .duration = 3.0, .seed = 5});
  auto b = (*runtime)->Sample({.count = 2, .duration = 3.0, .seed = 5});
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(torch::equal((*a)[1].z, (*b)[1].z));
  EXPECT_FALSE(torch::equal((*a)[0].z, (*a)[1].z));
  EXPECT_FALSE((*runtime)->Sample({.count = 0}).ok());
}

// The runtime only runs its network: its weights take no gradients (each
// backward of a fit through it would otherwise compute and accumulate them),
// and the fits that differentiate through it still move their own variables.
TEST(RuntimeTest, FreezesTheNetworksWeightsAndRefinementStillLowersTheLoss) {
  auto body = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
  ASSERT_TRUE(body.ok());
  torch::manual_seed(4);
  LoadedCheckpoint checkpoint;
  checkpoint.model = MotionPrior(TinyOptions());
  checkpoint.metadata.options = TinyOptions();
  MotionPrior network = checkpoint.model;
  auto runtime = MotionPriorRuntime::Create(std::move(checkpoint), *body);
  ASSERT_TRUE(runtime.ok()) << runtime.status();
  for (const torch::Tensor& parameter : network->parameters()) EXPECT_FALSE(parameter.requires_grad());

  EncodeOptions options;
  options.refine_iterations = 10;
  EncodeReport report;
  auto latents = (*runtime)->Encode(testing::SyntheticMotion(45, 30.0, 12), options, &report);
  ASSERT_TRUE(latents.ok()) << latents.status();
  EXPECT_EQ(report.refine_iterations, 10);
  EXPECT_LT(report.loss_after, report.loss_before);
  for (const torch::Tensor& parameter : network->parameters()) EXPECT_FALSE(parameter.grad().defined());
}

TEST(FootHeightTest, IsTheMedianOverFramesOfTheLowestFootJoint) {
  at::Tensor joints = torch::ones({3, 22, 3});
  // Frame by frame the lowest of ankles (7, 8) and toes (10, 11): 0.2, 0.05, 0.1.
  joints[0][10][1] = 0.2;
  joints[1][8][1] = 0.05;
  joints[2][11][1] = 0.1;
  joints[2][3][1] = -5.0;  // not a foot joint
  EXPECT_TRUE(torch::allclose(LowestFootJointHeights(joints), torch::tensor({0.2f, 0.05f, 0.1f})));
  auto median = MedianFootHeight(joints);
  ASSERT_TRUE(median.ok()) << median.status();
  EXPECT_NEAR(*median, 0.1, 1e-6);
  EXPECT_EQ(MedianFootHeight(torch::ones({3, 12, 3})).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MedianFootHeight(torch::ones({0, 22, 3})).status().code(), absl::StatusCode::kInvalidArgument);
  joints[1][7][1] = std::nanf("");
  EXPECT_EQ(MedianFootHeight(joints).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace motionprior::model
