// jobs_load: does a running completion job slow Decode down? Decode latency
// (1 s at 30 fps = 31 timestamps, with joint positions, as in service_load)
// of a running motionprior-server, measured through the client library:
//   idle     no completion job
//   busy     completion jobs submitted and one running the whole time
//   idle     again after cancelling them (drift from other load on the box)
// for each client count. The completion input: clouds of --points points per
// frame at 10 fps over 4 s, picked from the mesh of a motion the server
// samples and decodes (vertices), with 5 mm noise.
//
//   motionprior-server ... &
//   build/release/bench/jobs_load --target 127.0.0.1:50051 --clients 1,8
//
// Prints p50 / p99 (ms) and calls/s per row, the busy/idle p50 ratio, the
// running job's iterations per second alone and during each busy row (what
// Decode traffic leaves it), and the load average.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "client/motionprior_client.h"
#include "tools/support/program.h"

namespace {

namespace cl = ::motionprior::client;
using Clock = std::chrono::steady_clock;

struct Latency {
  double p50_ms = 0, p99_ms = 0, calls_per_s = 0;
  int errors = 0;
};

// `clients` threads, each with its own connection, make `calls` Decode calls.
Latency DecodeLatency(const cl::ClientOptions& options, int clients, int calls, const cl::Latents& latents,
                      const std::vector<double>& timestamps) {
  std::vector<std::vector<double>> ms(clients);
  std::vector<int> errors(clients, 0);
  std::vector<std::thread> threads;
  const Clock::time_point start = Clock::now();
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      auto client = cl::MotionPriorClient::Connect(options);
      if (!client.ok()) {
        errors[c] = calls;
        return;
      }
      if (!(*client)->Decode(latents, timestamps, {.joints = true}).ok()) ++errors[c];  // Warm-up, unmeasured.
      for (int i = 0; i < calls; ++i) {
        const Clock::time_point t0 = Clock::now();
        const bool ok = (*client)->Decode(latents, timestamps, {.joints = true}).ok();
        ms[c].push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        errors[c] += !ok;
      }
    });
  }
  for (std::thread& t : threads) t.join();
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  std::vector<double> all;
  Latency out;
  for (int c = 0; c < clients; ++c) {
    all.insert(all.end(), ms[c].begin(), ms[c].end());
    out.errors += errors[c];
  }
  std::sort(all.begin(), all.end());
  if (!all.empty()) {
    out.p50_ms = all[all.size() / 2];
    out.p99_ms = all[std::min(all.size() - 1, static_cast<size_t>(0.99 * all.size()))];
  }
  out.calls_per_s = all.size() / wall;
  return out;
}

}  // namespace

namespace program = motionprior::program;
constexpr char kProgram[] = "jobs_load";

int main(int argc, char** argv) {
  CLI::App app("jobs_load: Decode latency with completion jobs running vs idle");
  cl::ClientOptions options;
  options.own_connection = true;
  int calls = 300, jobs = 2, points = 1000;
  std::string clients_text = "1,8";
  app.add_option("--target", options.target, "server host:port");
  app.add_option("--clients", clients_text, "comma-separated client counts");
  app.add_option("--calls", calls, "Decode calls per client per row");
  app.add_option("--jobs", jobs, "completion jobs submitted for the busy rows (one runs, the others wait)");
  app.add_option("--points", points, "points per frame of the completion input");
  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
  std::vector<int> client_counts;
  for (absl::string_view s : absl::StrSplit(clients_text, ',')) {
    int n = 0;
    if (!absl::SimpleAtoi(s, &n) || n < 1) {
      std::fprintf(stderr, "jobs_load: --clients: \"%s\" is not a positive count\n", std::string(s).c_str());
      return 2;
    }
    client_counts.push_back(n);
  }

  auto client = cl::MotionPriorClient::Connect(options);
  if (!client.ok()) return program::Fail(absl::StrCat(kProgram, ": connect"), client.status());
  absl::StatusOr<cl::ModelInfo> model = (*client)->GetModelInfo({.timeout_s = 60});
  if (!model.ok()) return program::Fail(absl::StrCat(kProgram, ": GetModelInfo"), model.status());
  absl::StatusOr<cl::CompletionInfo> completion = (*client)->GetCompletionInfo();
  if (!completion.ok()) return program::Fail(absl::StrCat(kProgram, ": GetCompletionInfo"), completion.status());

  // Decode's input: 1 s of sampled latents, 31 timestamps.
  absl::StatusOr<cl::SampleResult> one_second = (*client)->Sample({.count = 1, .duration_s = 1.0, .seed = 1});
  if (!one_second.ok()) return program::Fail(absl::StrCat(kProgram, ": Sample"), one_second.status());
  const cl::Latents latents = one_second->latents.at(0);
  std::vector<double> timestamps;
  for (int k = 0; k <= 30; ++k) timestamps.push_back(k / 30.0);

  // Completion's input: points on the mesh of a sampled 4 s motion at 10 fps.
  absl::StatusOr<cl::SampleResult> motion = (*client)->Sample(
      {.count = 1, .duration_s = 4.0, .seed = 2, .decode_fps = 10, .decode_outputs = {.vertices = true}});
  if (!motion.ok()) return program::Fail(absl::StrCat(kProgram, ": Sample (vertices)"), motion.status());
  const cl::DecodedMotion& mesh = motion->decoded.at(0);
  const int64_t frames = mesh.vertices_m.shape.at(0), vertices = mesh.vertices_m.shape.at(1);
  std::mt19937 random(3);
  std::uniform_int_distribution<int64_t> pick(0, vertices - 1);
  std::normal_distribution<float> noise(0.0f, 0.005f);
  cl::CompleteRequest request;
  request.name = "jobs_load";
  request.options.max_iterations = completion->limits.max_iterations;  // Runs until cancelled:
  request.options.patience = request.options.max_iterations;           // never "converged" before.
  for (int64_t f = 0; f < frames; ++f) {
    cl::PointCloudFrame frame;
    frame.timestamp_s = mesh.motion.timestamps_s.at(f);
    for (int p = 0; p < points; ++p) {
      const float* v = mesh.vertices_m.values.data() + (f * vertices + pick(random)) * 3;
      for (int k = 0; k < 3; ++k) frame.points_m.push_back(v[k] + noise(random));
    }
    request.frames.push_back(std::move(frame));
  }

  std::printf(
      "jobs_load: %s, model %s, %u cores, completion %d worker(s) x %d torch thread(s), input %lld frames x "
      "%d points, load average %s\n",
      options.target.c_str(), model->model_version.c_str(), std::thread::hardware_concurrency(), completion->workers,
      completion->torch_threads, (long long)frames, points, program::LoadAverage().c_str());
  std::printf("%-6s %8s %9s %9s %10s %8s\n", "phase", "clients", "p50 ms", "p99 ms", "calls/s", "errors");
  auto print = [](const char* phase, int clients, const Latency& l) {
    std::printf("%-6s %8d %9.3f %9.3f %10.1f %8d\n", phase, clients, l.p50_ms, l.p99_ms, l.calls_per_s, l.errors);
    std::fflush(stdout);
  };

  std::vector<Latency> idle, busy, idle_after;
  for (int clients : client_counts) {
    idle.push_back(DecodeLatency(options, clients, calls, latents, timestamps));
    print("idle", clients, idle.back());
  }

  std::vector<std::string> job_ids;
  for (int j = 0; j < jobs; ++j) {
    absl::StatusOr<cl::Job> job = (*client)->Complete(request);
    if (!job.ok()) return program::Fail(absl::StrCat(kProgram, ": Complete"), job.status());
    job_ids.push_back(job->job_id);
  }
  // The running job's iteration count, to show what Decode traffic leaves it.
  auto iteration = [&]() -> int64_t {
    absl::StatusOr<cl::Job> job = (*client)->GetJob(job_ids[0]);
    return job.ok() && job->state == cl::JobState::kRunning ? job->progress.iteration : -1;
  };
  for (int i = 0; i < 60000 && iteration() < 1; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::vector<double> iterations_per_s;
  auto rate_since = [&](int64_t before, Clock::time_point start) {
    return (iteration() - before) / std::chrono::duration<double>(Clock::now() - start).count();
  };
  {
    const int64_t before = iteration();
    const Clock::time_point start = Clock::now();
    std::this_thread::sleep_for(std::chrono::seconds(5));
    std::printf("%-6s %8s %9s %9s %10s %8s   completion alone: %.2f iterations/s\n", "busy", "0", "-", "-", "-", "-",
                rate_since(before, start));
  }
  for (int clients : client_counts) {
    const int64_t before = iteration();
    const Clock::time_point start = Clock::now();
    busy.push_back(DecodeLatency(options, clients, calls, latents, timestamps));
    iterations_per_s.push_back(rate_since(before, start));
    print("busy", clients, busy.back());
  }
  for (const std::string& id : job_ids) {
    if (absl::Status s = (*client)->CancelJob(id).status(); !s.ok()) {
      return program::Fail(absl::StrCat(kProgram, ": CancelJob"), s);
    }
  }
  for (const std::string& id : job_ids) {
    if (absl::Status s = (*client)->WaitJob(id, {.timeout_s = 30}).status(); !s.ok()) {
      return program::Fail(absl::StrCat(kProgram, ": WaitJob"), s);
    }
  }

  for (int clients : client_counts) {
    idle_after.push_back(DecodeLatency(options, clients, calls, latents, timestamps));
    print("idle", clients, idle_after.back());
  }
  std::printf("\nDecode p50, busy / idle (idle = mean of before and after):\n");
  for (size_t i = 0; i < client_counts.size(); ++i) {
    const double idle_p50 = 0.5 * (idle[i].p50_ms + idle_after[i].p50_ms);
    std::printf("  %2d clients: %.3f / %.3f ms = %.2fx\n", client_counts[i], busy[i].p50_ms, idle_p50,
                busy[i].p50_ms / idle_p50);
  }
  for (size_t i = 0; i < client_counts.size(); ++i) {
    std::printf("  completion during the %d-client busy row: %.2f iterations/s\n", client_counts[i],
                iterations_per_s[i]);
  }
  std::printf("load average after: %s\n", program::LoadAverage().c_str());
  return 0;
}
