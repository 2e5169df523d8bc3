// LBS speed: forward and forward+backward for 16 sequences x 100 frames on a
// body model of ~7,000 vertices (the training batch of METHOD.md).
//
//   build/release/bench/lbs_bench [--model models/open_body.npz] [--mmap]
// Without --model (or when the file is missing) it uses a synthetic model of
// 6,890 vertices (SMPL's count) with SMPL-like sparse weights.
//
// *Reference rows run the dense ATen formulation (LinearBlendSkinningReference)
// for comparison. BM_LossOnly times the benchmark's own loss,
// square().mean().backward(), on a leaf of the vertices' shape: it is part of
// BM_LbsForwardBackward and is not LBS.
//
// A [16, 100, 6890, 3] float tensor is 132 MB. glibc serves such blocks with a
// fresh mmap each time, and on this VM the first write to each 4 KiB page
// (a page fault) costs about as much as skinning it. Like every motionprior
// program, the bench starts with ConfigureProcess (core/util/process_setup.h),
// which sets mallopt(M_MMAP_MAX, 0) so big blocks are reused from the heap and
// OpenMP workers wait passively; --mmap restores glibc's default mmap use to
// show the difference.
//
// "Time" is wall-clock; "CPU" is the whole process's CPU time (both threads),
// which moves less than wall time when other jobs share the 2 cores.
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <torch/torch.h>

#include <cstring>
#include <filesystem>

#include "core/body/body_model.h"
#include "core/body/lbs_kernel.h"
#include "core/body/smpl_skeleton.h"
#include "core/geometry/rotations.h"
#include "core/util/process_setup.h"

namespace {

using motionprior::body::BodyModel;

std::string g_model_path;

// A synthetic 24-joint model: random vertices near each joint, each vertex
// skinned to its joint and its parent (SMPL rows have ~2-4 influences).
motionprior::body::BodyModelData SyntheticModel(int64_t num_vertices) {
  torch::manual_seed(0);
  motionprior::body::BodyModelData d;
  const auto& parents = motionprior::body::SmplParents();
  const at::Tensor joints = torch::rand({24, 3}, torch::kDouble) + torch::tensor({0.0, 0.5, 0.0}, torch::kDouble);
  const at::Tensor owner = torch::randint(24, {num_vertices}, torch::kLong);
  d.v_template = joints.index_select(0, owner) + 0.05 * torch::randn({num_vertices, 3}, torch::kDouble);
  d.shapedirs = 0.01 * torch::randn({num_vertices, 3, 10}, torch::kDouble);
  d.weights = torch::zeros({num_vertices, 24}, torch::kDouble);
  for (int64_t v = 0; v < num_vertices; ++v) {
    const int64_t j = owner[v].item<int64_t>();
    const int64_t p = parents[j] < 0 ? j : parents[j];
    d.weights[v][j] += 0.7;
    d.weights[v][p] += 0.3;
  }
  d.j_regressor = torch::zeros({24, num_vertices}, torch::kDouble);
  for (int64_t v = 0; v < num_vertices; ++v) d.j_regressor[owner[v].item<int64_t>()][v] = 1.0;
  d.j_regressor = d.j_regressor / d.j_regressor.sum(1, true).clamp_min(1.0);
  d.faces = torch::randint(num_vertices, {2 * num_vertices, 3}, torch::kLong);
  d.parents = parents;
  return d;
}

const BodyModel& Model() {
  static const BodyModel model = [] {
    if (!g_model_path.empty() && std::filesystem::exists(g_model_path)) {
      auto loaded = BodyModel::Load(g_model_path);
      if (loaded.ok()) return *std::move(loaded);
      fprintf(stderr, "%s\n", loaded.status().ToString().c_str());
    }
    return *BodyModel::Create(SyntheticModel(6890), "synthetic-6890");
  }();
  return model;
}

struct Batch {
  at::Tensor betas, rotations, translation;
};

Batch MakeBatch(int64_t b, int64_t t, bool requires_grad) {
  torch::manual_seed(1);
  Batch batch;
  batch.betas = torch::randn({b, 8}).requires_grad_(requires_grad);
  batch.rotations = motionprior::geometry::AxisAngleToMatrix(0.3 * torch::randn({b, t, 24, 3}))
                        .detach()
                        .requires_grad_(requires_grad);
  batch.translation = torch::randn({b, t, 3}).requires_grad_(requires_grad);
  return batch;
}

void BM_LbsForward(benchmark::State& state) {
  const BodyModel& model = Model();
  const Batch batch = MakeBatch(state.range(0), state.range(1), false);
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    auto out = model.Forward(batch.betas, batch.rotations, batch.translation);
    benchmark::DoNotOptimize(out.vertices.data_ptr());
  }
  state.SetLabel(model.name() + ", " + std::to_string(model.num_vertices()) + " vertices");
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.range(0) * state.range(1)), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_LbsForwardBackward(benchmark::State& state) {
  const BodyModel& model = Model();
  const Batch batch = MakeBatch(state.range(0), state.range(1), true);
  for (auto _ : state) {
    auto out = model.Forward(batch.betas, batch.rotations, batch.translation);
    out.vertices.square().mean().backward();
  }
  state.SetLabel(model.name());
}

void BM_LbsForwardReference(benchmark::State& state) {
  const BodyModel& model = Model();
  const Batch batch = MakeBatch(state.range(0), state.range(1), false);
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    auto out = model.Forward(batch.betas, batch.rotations, batch.translation, {.reference_skinning = true});
    benchmark::DoNotOptimize(out.vertices.data_ptr());
  }
}

void BM_LbsForwardBackwardReference(benchmark::State& state) {
  const BodyModel& model = Model();
  const Batch batch = MakeBatch(state.range(0), state.range(1), true);
  for (auto _ : state) {
    auto out = model.Forward(batch.betas, batch.rotations, batch.translation, {.reference_skinning = true});
    out.vertices.square().mean().backward();
  }
}

void BM_LossOnly(benchmark::State& state) {
  const BodyModel& model = Model();
  const at::Tensor vertices =
      torch::randn({state.range(0), state.range(1), model.num_vertices(), 3}).requires_grad_(true);
  for (auto _ : state) {
    vertices.square().mean().backward();
  }
}

void BM_JointsOnly(benchmark::State& state) {
  const BodyModel& model = Model();
  const Batch batch = MakeBatch(state.range(0), state.range(1), false);
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    auto out = model.Forward(batch.betas, batch.rotations, batch.translation, {.compute_vertices = false});
    benchmark::DoNotOptimize(out.joints.data_ptr());
  }
}

BENCHMARK(BM_LbsForward)->Args({16, 100})->Args({1, 30})->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_LbsForwardBackward)->Args({16, 100})->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_LbsForwardReference)->Args({16, 100})->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_LbsForwardBackwardReference)->Args({16, 100})->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_LossOnly)->Args({16, 100})->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_JointsOnly)->Args({16, 100})->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

}  // namespace

int main(int argc, char** argv) {
  motionprior::ConfigureProcess(argc, argv, 2);
  for (int i = 1; i < argc;) {
    int consumed = 0;
    if (std::strcmp(argv[i], "--model") == 0 && i + 1 < argc) {
      g_model_path = argv[i + 1];
      consumed = 2;
    } else if (std::strcmp(argv[i], "--mmap") == 0) {
      mallopt(M_MMAP_MAX, 65536);
      consumed = 1;
    }
    if (consumed == 0) {
      ++i;
      continue;
    }
    for (int k = i; k + consumed <= argc; ++k) argv[k] = argv[k + consumed];
    argc -= consumed;
  }
  benchmark::AddCustomContext("skinning kernel", motionprior::body::SkinningKernelIsa());
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
