#include "tests/support/tiny_prior.h"

#include <torch/torch.h>

#include "core/body/body_model.h"
#include "core/geometry/rotations.h"
#include "core/model/checkpoint.h"
#include "core/model/losses.h"
#include "core/model/motion_batch.h"
#include "core/model/motion_prior.h"
#include "core/model/sequence_prior.h"
#include "core/util/status_macros.h"
#include "core/util/torch_boundary.h"
#include "tests/core/model/tiny_options.h"
#include "tests/support/body_fixtures.h"
#include "tests/support/test_support.h"

namespace motionprior::testing {

motion::BodyMotion MakeTestMotion(int64_t frames, double fps, uint64_t seed) {
  torch::manual_seed(seed);
  const torch::Tensor t = torch::arange(frames, torch::kFloat) / static_cast<float>(fps);
  const torch::Tensor amplitude = 0.1 + 0.3 * torch::rand({1, 20, 3});
  const torch::Tensor phase = 6.28 * torch::rand({1, 20, 3});
  const torch::Tensor aa = amplitude * torch::sin(2.0 * t.view({-1, 1, 1}) + phase);  // [T, 20, 3]
  motion::BodyMotion m;
  m.rotations = geometry::MatrixToSixD(geometry::AxisAngleToMatrix(aa)).contiguous();
  m.translation = torch::stack({0.8 * t, 0.02 * torch::sin(6.0 * t), 0.1 * t}, 1).contiguous();
  m.timestamps = t.contiguous();
  m.betas = 0.5 * torch::randn({4});
  m.fps = fps;
  m.name = "test_motion_" + std::to_string(seed);
  return m;
}

model::MotionPriorOptions TinyPriorOptions() {
  model::MotionPriorOptions options = TinyModelOptions();
  options.dropout = 0.1;  // Trained with the default dropout, unlike the model tests' runs.
  return options;
}

absl::StatusOr<TinyPriorFiles> WriteTinyPrior(const std::string& dir, int adam_steps) {
  TestPriorOptions options;
  options.adam_steps = adam_steps;
  return WriteTestPrior(dir, options);
}

absl::StatusOr<TinyPriorFiles> WriteTestPrior(const std::string& dir, const TestPriorOptions& test_options) {
  const int adam_steps = test_options.adam_steps;
  TinyPriorFiles files{dir + "/tiny.ckpt", dir + "/body.npz"};
  if (test_options.body_model_source.empty()) {
    BoxModelOptions box;
    box.num_betas = 4;
    MP_ASSIGN_OR_RETURN(body::BodyModel made, body::BodyModel::Create(MakeBoxBodyModelData(box), "box"));
    MP_RETURN_IF_ERROR(made.Save(files.body_model));
  } else {
    MP_ASSIGN_OR_RETURN(body::BodyModel source, body::BodyModel::Load(test_options.body_model_source));
    MP_RETURN_IF_ERROR(source.Save(files.body_model));
  }
  // The fingerprint of the file as the server will read it.
  MP_ASSIGN_OR_RETURN(body::BodyModel body, body::BodyModel::Load(files.body_model));
  return CatchTorchErrors("WriteTinyPrior", [&]() -> absl::StatusOr<TinyPriorFiles> {
    const model::MotionPriorOptions& options = test_options.model;
    MP_RETURN_IF_ERROR(options.Validate());
    torch::manual_seed(7);
    model::MotionPrior prior(options);
    std::vector<motion::BodyMotion> motions;
    for (uint64_t s = 0; s < 4; ++s) motions.push_back(MakeTestMotion(40 + 10 * s, 30.0, s));
    std::vector<const motion::BodyMotion*> pointers;
    for (const auto& m : motions) pointers.push_back(&m);
    MP_ASSIGN_OR_RETURN(model::MotionBatch batch, model::MakeMotionBatch(pointers, options.num_betas));
    prior->SetTranslationRange(std::get<0>(batch.translation.flatten(0, 1).min(0)),
                               std::get<0>(batch.translation.flatten(0, 1).max(0)));
    torch::optim::Adam optimizer(prior->parameters(), torch::optim::AdamOptions(1e-3));
    prior->train();
    for (int step = 0; step < adam_steps; ++step) {
      const model::EncoderOutput encoded = prior->Encode(batch);
      const model::DecoderOutput decoded = prior->Decode(encoded.mu, batch.betas, batch.duration, batch.tau);
      const model::LossTerms terms = model::ComputeLosses(*prior, batch, encoded, decoded, {}, nullptr);
      optimizer.zero_grad();
      terms.total.backward();
      optimizer.step();
    }
    prior->eval();
    model::CheckpointMetadata metadata;
    metadata.model_version = test_options.model_version;
    metadata.options = options;
    metadata.body_model_name = body.name();
    metadata.body_model_fingerprint = body.fingerprint();
    metadata.step = adam_steps;
    metadata.notes = "service test fixture";
    MP_RETURN_IF_ERROR(model::SaveCheckpoint(files.checkpoint, prior, metadata));
    return files;
  });
}

absl::StatusOr<std::string> WriteTinySequencePrior(const std::string& dir, const TinyPriorFiles& prior,
                                                   int adam_steps) {
  MP_ASSIGN_OR_RETURN(const model::LoadedCheckpoint motion_prior, model::LoadCheckpoint(prior.checkpoint));
  const model::MotionPriorOptions& o = motion_prior.metadata.options;
  const std::string path = dir + "/sequence.ckpt";
  MP_RETURN_IF_ERROR(CatchTorchErrors("WriteTinySequencePrior", [&]() -> absl::Status {
    torch::manual_seed(21);
    model::SequencePriorMetadata metadata;
    metadata.options.num_primitives = o.num_primitives;
    metadata.options.latent_dim = o.latent_dim;
    metadata.options.num_betas = o.num_betas;
    metadata.options.model_dim = 32;
    metadata.options.num_layers = 1;
    metadata.options.num_heads = 2;
    metadata.options.feedforward_dim = 64;
    metadata.options.num_components = 2;
    metadata.version = "test-seq-1";
    metadata.prior_model_version = motion_prior.metadata.model_version;
    metadata.prior_step = motion_prior.metadata.step;
    metadata.body_model_fingerprint = motion_prior.metadata.body_model_fingerprint;
    metadata.step = adam_steps;
    metadata.foot_height = 0.05;  // a floor, so Sample grounds its draws (SampleOptions::ground)
    model::SequencePrior sequence(metadata.options);
    // Each primitive a noisy copy of the one before.
    std::vector<torch::Tensor> chain = {torch::randn({512, o.latent_dim})};
    for (int64_t i = 1; i < o.num_primitives; ++i) chain.push_back(0.8 * chain.back() + 0.3 * torch::randn_like(chain[0]));
    const torch::Tensor z = torch::stack(chain, 1);
    sequence->SetLatentStatistics(z.mean(0), z.std(0));
    torch::optim::Adam adam(sequence->parameters(), torch::optim::AdamOptions(3e-3));
    for (int step = 0; step < adam_steps; ++step) {
      const torch::Tensor loss =
          sequence->NegativeLogLikelihood(z, torch::zeros({512, o.num_betas}), torch::full({512}, 1.0)).mean();
      adam.zero_grad();
      loss.backward();
      adam.step();
    }
    sequence->eval();
    return model::SaveSequencePrior(path, sequence, metadata);
  }));
  return path;
}

}  // namespace motionprior::testing
