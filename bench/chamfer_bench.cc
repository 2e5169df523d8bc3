// Chamfer speed for completion (issue 7): 40 frames (4 s at 10 fps) of
// observed clouds with 100 / 1,000 / 10,000 points against the open body
// model's mesh (7,000 vertices). Completion runs ~100 optimizer iterations of
// Distance + backward within its 10 s budget, so forward+backward at 1,000
// points is the figure to watch.
//
//   build/release/bench/chamfer_bench [--model models/open_body.npz] [--threads 1] [--reps 20]
//
// The clouds are sampled (SampleSurface, 5 mm noise) from the rest mesh moved
// 2 cm per frame; the "current estimate" vertices are the rest mesh plus 1 cm
// noise, float32 and requiring grad as in the optimizer. Rows print the median
// wall time of --reps calls and, in brackets, the median process CPU time (all
// threads): on a shared machine the CPU time is the steadier figure. The
// brute-force reference (ChamferBruteForce, blocked, exact) runs on the first
// --brute-frames frames only and is also printed scaled to 40 frames, with its
// largest relative difference from the Distance result.
#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <optional>
#include <vector>

#include "core/body/body_model.h"
#include "core/geometry/chamfer.h"
#include "core/geometry/surface_sampling.h"
#include "core/util/process_setup.h"
#include "tools/support/program.h"

namespace {

using motionprior::geometry::ChamferBruteForce;
using motionprior::geometry::PointCloudChamfer;
using Clock = std::chrono::steady_clock;

double ProcessCpuMs() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}

// Median wall and process-CPU milliseconds of `reps` calls. CPU time (all
// threads) moves less than wall time when other jobs share the cores.
struct Timing {
  double wall_ms = 0.0, cpu_ms = 0.0;
};

template <typename Fn>
Timing Median(int reps, Fn&& fn) {
  std::vector<double> wall, cpu;
  for (int r = 0; r < reps; ++r) {
    const auto start = Clock::now();
    const double cpu_start = ProcessCpuMs();
    fn();
    cpu.push_back(ProcessCpuMs() - cpu_start);
    wall.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

}  // namespace

namespace program = motionprior::program;

int main(int argc, char** argv) {
  CLI::App app{"Chamfer distance speed: 40 frames against the body mesh"};
  std::string model_path = "models/open_body.npz";
  int threads = 0, reps = 20, brute_frames = 2;
  app.add_option("--model", model_path, "body model .npz");
  app.add_option("--threads", threads, "libtorch threads (0: libtorch's default)");
  app.add_option("--reps", reps, "calls per row (median printed)")->check(CLI::PositiveNumber);
  app.add_option("--brute-frames", brute_frames, "frames timed with the brute-force reference (0: skip)");
  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
  motionprior::ConfigureProcess(argc, argv, threads);

  auto model = motionprior::body::BodyModel::Load(model_path);
  if (!model.ok()) {
    fprintf(stderr, "%s\n", model.status().ToString().c_str());
    return 1;
  }
  constexpr int64_t kFrames = 40;
  const at::Tensor rest = model->data().v_template.to(torch::kFloat);
  const at::Tensor faces = model->data().faces;
  const int64_t num_vertices = rest.size(0);
  const at::Tensor shift = torch::arange(kFrames, torch::kFloat).view({kFrames, 1, 1}) *
                           torch::tensor({0.02f, 0.0f, 0.0f}).view({1, 1, 3});
  const at::Tensor observed_meshes = rest.unsqueeze(0) + shift;
  torch::manual_seed(0);
  const at::Tensor estimate = (observed_meshes + 0.01 * torch::randn_like(observed_meshes)).requires_grad_(true);

  printf("chamfer_bench: %lld frames, %lld vertices, %d libtorch threads, median of %d calls\n",
         static_cast<long long>(kFrames), static_cast<long long>(num_vertices), at::get_num_threads(), reps);
  printf("%8s %10s %10s %18s %18s %16s %14s %12s\n", "points", "sample ms", "create ms", "forward ms (cpu)",
         "fwd+bwd ms (cpu)", "brute ms/frame", "brute 40f ms", "max rel err");
  for (int64_t points : {int64_t{100}, int64_t{1000}, int64_t{10000}}) {
    motionprior::geometry::SurfaceSamplingOptions options;
    options.points_per_frame = points;
    options.noise_std = 0.005;
    at::Tensor clouds_tensor;
    const Timing sample = Median(std::max(1, reps / 4), [&] {
      clouds_tensor = *motionprior::geometry::SampleSurface(observed_meshes, faces, options);
    });
    const std::vector<at::Tensor> clouds = clouds_tensor.unbind(0);
    std::optional<PointCloudChamfer> chamfer;
    const Timing create =
        Median(std::max(1, reps / 4), [&] { chamfer.emplace(*PointCloudChamfer::Create(clouds)); });

    at::Tensor distance;
    const Timing forward = Median(reps, [&] {
      at::NoGradGuard no_grad;
      distance = chamfer->Distance(estimate);
    });
    const Timing backward = Median(reps, [&] {
      estimate.mutable_grad() = at::Tensor();
      chamfer->Distance(estimate).sum().backward();
    });

    double brute_ms = 0.0, max_rel_err = 0.0;
    if (brute_frames > 0) {
      const int64_t n = std::min<int64_t>(brute_frames, kFrames);
      at::NoGradGuard no_grad;
      std::vector<double> reference(n);
      brute_ms = Median(1, [&] {
                   for (int64_t f = 0; f < n; ++f) {
                     reference[f] = ChamferBruteForce(clouds[f], estimate[f]).item<double>();
                   }
                 }).wall_ms /
                 n;
      for (int64_t f = 0; f < n; ++f) {
        max_rel_err = std::max(max_rel_err, std::abs(distance[f].item<double>() - reference[f]) / reference[f]);
      }
    }
    printf("%8lld %10.2f %10.2f %9.2f (%6.2f) %9.2f (%6.2f) %16.2f %14.0f %12.1e\n", static_cast<long long>(points),
           sample.wall_ms, create.wall_ms, forward.wall_ms, forward.cpu_ms, backward.wall_ms, backward.cpu_ms,
           brute_ms, brute_ms * kFrames, max_rel_err);
    fflush(stdout);
  }
  return 0;
}
