// Motion prior speed: training step (batch 16 x 100 frames, forward + backward
// + Adam, with the lambda_3D joint term) and single-sequence encode and decode
// latency, for the paper-sized configuration (d 256, 4 layers, decoder 3 x 512)
// and the shipped one (d 128, 3 layers, decoder 3 x 256); and the serving path:
// MotionPriorRuntime::Decode of the shipped models/prior.ckpt (1 s at 30 fps,
// poses only or with the 22 joint positions), on the calling thread.
//
//   build/release/bench/model_bench [--benchmark_filter=Encode] [--threads=1]   # from the repository root
//   OMP_WAIT_POLICY=passive build/release/bench/model_bench --keep-denormals  # as before issue 13
// bench/model_peer.py is the same training step in Python PyTorch eager
// (Debian's python3-torch), for comparison in the same minutes.
#include <benchmark/benchmark.h>
#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/torch.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "core/body/body_model.h"
#include "core/geometry/rotations.h"
#include "core/model/losses.h"
#include "core/model/motion_batch.h"
#include "core/model/motion_prior.h"
#include "core/model/prior_runtime.h"
#include "core/util/process_setup.h"

namespace {

using motionprior::model::MotionPriorOptions;

MotionPriorOptions Config(int64_t which) {
  MotionPriorOptions o;
  if (which == 1) {  // Shipped configuration.
    o.model_dim = 128;
    o.num_layers = 3;
    o.feedforward_dim = 512;
    o.decoder_width = 256;
  }
  return o;
}

std::string ConfigName(int64_t which) { return which == 1 ? "shipped d128" : "paper d256"; }

// Smooth random motions [B, n] at random sorted timestamps over 4 s.
motionprior::model::MotionBatch RandomBatch(int64_t batch, int64_t frames) {
  std::vector<motionprior::motion::BodyMotion> motions;
  for (int64_t b = 0; b < batch; ++b) {
    motionprior::motion::BodyMotion m;
    m.timestamps = std::get<0>(torch::sort(torch::rand({frames}) * 4.0));
    m.rotations = motionprior::geometry::MatrixToSixD(
        motionprior::geometry::AxisAngleToMatrix(0.3 * torch::sin(m.timestamps.view({-1, 1, 1}) + torch::randn({1, 20, 3}))));
    m.translation = torch::randn({frames, 3}) * 0.1;
    m.betas = torch::zeros({8});
    motions.push_back(m);
  }
  std::vector<const motionprior::motion::BodyMotion*> pointers;
  for (const auto& m : motions) pointers.push_back(&m);
  return *motionprior::model::MakeMotionBatch(pointers, 8);
}

const motionprior::body::BodyModel& Body() {
  static const motionprior::body::BodyModel body = [] {
    auto loaded = motionprior::body::BodyModel::Load("models/open_body.npz");
    if (!loaded.ok()) {
      fprintf(stderr, "%s (run from the repository root)\n", loaded.status().ToString().c_str());
      std::exit(1);
    }
    return *std::move(loaded);
  }();
  return body;
}

// Args: configuration, sparse pairs (0: dense; 1: blend weight >= 1e-4, as training).
void BM_TrainStep(benchmark::State& state) {
  torch::manual_seed(0);
  const double negligible = state.range(1) ? 1e-4 : 0.0;
  motionprior::model::MotionPrior prior(Config(state.range(0)));
  torch::optim::Adam adam(prior->parameters(), torch::optim::AdamOptions(1e-4));
  const auto batch = RandomBatch(16, 100);
  motionprior::model::LossWeights weights;
  weights.joints_3d = 1.0;
  for (auto _ : state) {
    const auto enc = prior->Encode(batch);
    const auto z = enc.mu + torch::randn_like(enc.mu) * enc.log_sigma.exp();
    const auto dec = prior->Decode(z, batch.betas, batch.duration, batch.tau, negligible);
    const auto terms = motionprior::model::ComputeLosses(*prior, batch, enc, dec, weights, &Body());
    adam.zero_grad();
    terms.total.backward();
    adam.step();
  }
  state.SetLabel(ConfigName(state.range(0)) + ", batch 16 x 100 frames" + (negligible > 0 ? ", sparse pairs" : ", dense"));
}

// --profile-train-step=PATH: five training steps of the shipped size (sparse
// pairs) under libtorch's autograd profiler, written as a Chrome trace (open
// it in chrome://tracing or Perfetto; bench/profile_ops.py sums it per op).
void ProfileTrainStep(const std::string& path) {
  torch::manual_seed(0);
  motionprior::model::MotionPrior prior(Config(1));
  torch::optim::Adam adam(prior->parameters(), torch::optim::AdamOptions(1e-4));
  const auto batch = RandomBatch(16, 100);
  motionprior::model::LossWeights weights;
  weights.joints_3d = 1.0;
  auto step = [&] {
    const auto enc = prior->Encode(batch);
    const auto z = enc.mu + torch::randn_like(enc.mu) * enc.log_sigma.exp();
    const auto dec = prior->Decode(z, batch.betas, batch.duration, batch.tau, 1e-4);
    const auto terms = motionprior::model::ComputeLosses(*prior, batch, enc, dec, weights, &Body());
    adam.zero_grad();
    terms.total.backward();
    adam.step();
  };
  step();  // Warm-up: first-touch allocations stay out of the trace.
  torch::autograd::profiler::RecordProfile profile(path);
  for (int i = 0; i < 5; ++i) step();
}

void BM_Encode(benchmark::State& state) {
  torch::manual_seed(0);
  motionprior::model::MotionPrior prior(Config(state.range(0)));
  prior->eval();
  const auto batch = RandomBatch(1, state.range(1));
  torch::NoGradGuard no_grad;
  for (auto _ : state) benchmark::DoNotOptimize(prior->Encode(batch).mu.data_ptr());
  state.SetLabel(ConfigName(state.range(0)) + ", 1 x " + std::to_string(state.range(1)) + " frames");
}

void BM_Decode(benchmark::State& state) {
  torch::manual_seed(0);
  motionprior::model::MotionPrior prior(Config(state.range(0)));
  prior->eval();
  torch::NoGradGuard no_grad;
  const auto z = torch::randn({1, 8, 256});
  const auto tau = torch::linspace(0, 1, state.range(1)).unsqueeze(0);
  for (auto _ : state) {
    benchmark::DoNotOptimize(prior->Decode(z, torch::zeros({1, 8}), torch::full({1}, 4.0), tau).rotations.data_ptr());
  }
  state.SetLabel(ConfigName(state.range(0)) + ", " + std::to_string(state.range(1)) + " timestamps");
}

const motionprior::model::MotionPriorRuntime& ShippedRuntime() {
  static const auto* runtime = [] {
    auto loaded = motionprior::model::MotionPriorRuntime::Load(
        {.checkpoint = "models/prior.ckpt", .body_model = "models/open_body.npz"});
    if (!loaded.ok()) {
      fprintf(stderr, "%s (run from the repository root)\n", loaded.status().ToString().c_str());
      std::exit(1);
    }
    return loaded->release();
  }();
  return *runtime;
}

// A smooth random 100-frame motion over 4 s.
motionprior::motion::BodyMotion RandomMotion(uint64_t seed) {
  torch::manual_seed(seed);
  const auto batch = RandomBatch(1, 100);
  motionprior::motion::BodyMotion m;
  m.rotations = batch.rotations[0];
  m.translation = batch.translation[0];
  m.timestamps = batch.tau[0] * 4.0;
  m.betas = batch.betas[0];
  return m;
}

// Latents of a smooth random 100-frame motion, played back over 1 s.
motionprior::model::Latents OneSecondLatents() {
  auto latents = ShippedRuntime().Encode(RandomMotion(0));
  if (!latents.ok()) std::exit(1);
  latents->duration = 1.0;
  latents->start_time = 0.0;
  return *latents;
}

// Args: timestamps, joints (0/1).
void BM_RuntimeDecode(benchmark::State& state) {
  const auto& runtime = ShippedRuntime();
  const auto latents = OneSecondLatents();
  const auto timestamps = torch::linspace(0.0, 1.0, state.range(0), torch::kDouble);
  const motionprior::model::DecodeOptions options{.joints = state.range(1) != 0};
  for (auto _ : state) {
    auto decoded = runtime.Decode(latents, timestamps, options);
    if (!decoded.ok()) state.SkipWithError(decoded.status().ToString().c_str());
  }
  state.SetLabel("shipped prior, " + std::to_string(state.range(0)) + " timestamps" +
                 (state.range(1) ? ", joints" : ", poses only"));
}

// Arg: refinement steps. One 100-frame motion (4 s) encoded by the shipped
// prior and refined (semi-amortized Encode); the label has the MPJPE gain.
void BM_RuntimeEncodeRefined(benchmark::State& state) {
  const auto& runtime = ShippedRuntime();
  const motionprior::motion::BodyMotion m = RandomMotion(1);
  motionprior::model::EncodeReport report;
  for (auto _ : state) {
    auto latents = runtime.Encode(m, {.refine_iterations = state.range(0)}, &report);
    if (!latents.ok()) state.SkipWithError(latents.status().ToString().c_str());
  }
  char label[160];
  std::snprintf(label, sizeof(label), "shipped prior, 100 frames, %ld steps: MPJPE %.1f -> %.1f mm",
                static_cast<long>(state.range(0)), report.mpjpe_before_mm, report.mpjpe_after_mm);
  state.SetLabel(label);
}

BENCHMARK(BM_TrainStep)->Args({0, 0})->Args({0, 1})->Args({1, 0})->Args({1, 1})->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);
BENCHMARK(BM_Encode)->Args({0, 100})->Args({1, 100})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Decode)->Args({0, 30})->Args({1, 30})->Args({1, 1000})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RuntimeEncodeRefined)->Arg(0)->Arg(10)->Arg(25)->Arg(50)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RuntimeDecode)->Args({31, 0})->Args({31, 1})->Args({1000, 1})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  // --threads=N: libtorch intra-op threads (default 2, the machine's cores).
  // --keep-denormals: measure without flushing denormals to zero (the
  // before of issue 13; OMP_WAIT_POLICY=passive in the environment gives the
  // other half of it).
  int threads = 2;
  bool keep_denormals = false;
  std::string profile;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--threads=", 10) == 0) threads = std::max(1, std::atoi(argv[i] + 10));
    if (std::strcmp(argv[i], "--keep-denormals") == 0) keep_denormals = true;
    if (std::strncmp(argv[i], "--profile-train-step=", 21) == 0) profile = argv[i] + 21;
  }
  motionprior::ConfigureProcess(argc, argv, threads, motionprior::WorkerWait::kActive);
  if (keep_denormals) at::globalContext().setFlushDenormal(false);
  fprintf(stderr, "model_bench: %d threads, OMP_WAIT_POLICY=%s, denormals %s\n", threads,
          std::getenv("OMP_WAIT_POLICY"), keep_denormals ? "kept" : "flushed to zero");
  if (!profile.empty()) {
    ProfileTrainStep(profile);
    fprintf(stderr, "model_bench: five training steps profiled into %s\n", profile.c_str());
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
