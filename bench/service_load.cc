// service_load: latency and throughput of a running motionprior-server,
// measured through the client library (so it includes serialization and the
// loopback network), for
//   Decode: 1 s at 30 fps (31 timestamps) with joint positions,
//   Encode: a 100-frame motion,
// with 1, 8 and 32 concurrent clients (each its own connection and thread);
// and on request (--rows long,beside):
//   Encode of a 5,000-frame motion (the server's default refinement), and
//   the Decode row's latency while two other clients send those Encodes
//   (admission by size, server/work_limiter.h).
// With --server-pid it also prints the server's resident memory (RSS) before,
// after each row and after 3 idle seconds at the end (it should come back
// near where it started).
//
//   motionprior-server --checkpoint ... &      # or deploy/run.sh
//   build/release/bench/service_load --target 127.0.0.1:50051 --seconds 5
//   build/release/bench/service_load --rows decode --clients 8   # one row, e.g. while profiling
//   build/release/bench/service_load --server-pid $(pgrep -n motionprior-ser)
//
// Prints p50 / p99 latency (ms) and throughput (calls/s) per row, and the
// machine's load average (other processes share the cores). CPU time per call
// of this program, and of the server given --server-pid, shows what a call
// costs independently of how much of the cores others leave.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "client/motionprior_client.h"
#include "tools/support/program.h"

namespace {

namespace cl = ::motionprior::client;
using Clock = std::chrono::steady_clock;

// A smooth walk-like motion: every joint bends about x, the root moves forward.
cl::PoseSequence MakeMotion(int frames, double fps) {
  cl::PoseSequence s;
  s.rotations.shape = {frames, 20, 6};
  s.translation_m.shape = {frames, 3};
  for (int f = 0; f < frames; ++f) {
    const double t = f / fps;
    s.timestamps_s.push_back(t);
    for (int j = 0; j < 20; ++j) {
      const double a = 0.3 * std::sin(2.0 * t + j);
      const float col[6] = {1, 0, 0, 0, static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))};
      s.rotations.values.insert(s.rotations.values.end(), col, col + 6);
    }
    s.translation_m.values.insert(s.translation_m.values.end(),
                                  {static_cast<float>(0.8 * t), 0.0f, static_cast<float>(0.1 * t)});
  }
  s.fps = fps;
  return s;
}

struct Row {
  double p50_ms = 0, p99_ms = 0, throughput = 0;
  int64_t calls = 0, errors = 0;
  // CPU time per measured call (ms) of the server (when its pid is known)
  // and of this load program; -1 when not measured.
  double server_cpu_ms = -1, client_cpu_ms = -1;
};

// CPU seconds (user + system) a process has used so far, from
// /proc/PID/stat; -1 when it cannot be read. pid 0: this process.
double ProcessCpuSeconds(int pid) {
  std::ifstream in(pid == 0 ? std::string("/proc/self/stat") : "/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Fields after the command name (which may hold spaces) start after ')'.
  const size_t close = text.rfind(')');
  if (close == std::string::npos) return -1;
  std::vector<std::string> fields = absl::StrSplit(text.substr(close + 2), ' ');
  double utime = 0, stime = 0;
  if (fields.size() < 13 || !absl::SimpleAtod(fields[11], &utime) || !absl::SimpleAtod(fields[12], &stime)) return -1;
  return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

double Percentile(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// Runs `call` from `clients` threads for `seconds` (after `warmup_s`).
template <typename Call>
Row Measure(const cl::ClientOptions& options, int clients, double warmup_s, double seconds, int server_pid,
            Call call) {
  std::vector<std::vector<double>> latencies(clients);
  std::atomic<int64_t> errors{0};
  std::atomic<bool> measuring{false}, stop{false};
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      auto client = cl::MotionPriorClient::Connect(options);
      if (!client.ok()) {
        ++errors;
        return;
      }
      while (!stop.load()) {
        const auto start = Clock::now();
        const bool ok = call(**client);
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
        if (!measuring.load()) continue;
        if (ok) {
          latencies[c].push_back(ms);
        } else {
          ++errors;
        }
      }
    });
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(warmup_s));
  const double server_cpu_start = server_pid > 0 ? ProcessCpuSeconds(server_pid) : -1;
  const double client_cpu_start = ProcessCpuSeconds(0);
  measuring = true;
  const auto start = Clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  measuring = false;
  const double server_cpu = server_pid > 0 ? ProcessCpuSeconds(server_pid) - server_cpu_start : -1;
  const double client_cpu = ProcessCpuSeconds(0) - client_cpu_start;
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  stop = true;
  for (auto& t : threads) t.join();
  std::vector<double> all;
  for (auto& l : latencies) all.insert(all.end(), l.begin(), l.end());
  Row row;
  row.calls = static_cast<int64_t>(all.size());
  row.errors = errors.load();
  row.throughput = all.size() / wall;
  row.p50_ms = Percentile(all, 0.50);
  row.p99_ms = Percentile(all, 0.99);
  // Calls in flight at either end of the window make this approximate.
  if (!all.empty() && server_cpu >= 0 && server_cpu_start >= 0) row.server_cpu_ms = 1e3 * server_cpu / all.size();
  if (!all.empty() && client_cpu_start >= 0) row.client_cpu_ms = 1e3 * client_cpu / all.size();
  return row;
}

// Resident memory of a process (MB) from /proc/PID/status; -1 when unknown.
double ResidentMegabytes(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    double kb = 0;
    if (line.rfind("VmRSS:", 0) == 0 && std::sscanf(line.c_str() + 6, "%lf", &kb) == 1) return kb / 1024.0;
  }
  return -1;
}

}  // namespace

namespace program = motionprior::program;

int main(int argc, char** argv) {
  CLI::App app("service_load: Decode / Encode latency and throughput of a motionprior-server");
  cl::ClientOptions options;
  options.own_connection = true;
  options.max_attempts = 1;
  double seconds = 5.0, warmup_s = 1.0;
  std::string clients_text = "1,8,32";
  std::string rows_text = "info,decode,poses,encode";
  constexpr int kLongFrames = 5000;
  int server_pid = 0;
  app.add_option("--target", options.target, "server host:port");
  app.add_option("--seconds", seconds, "measured seconds per row");
  app.add_option("--warmup-s", warmup_s, "unmeasured seconds before each row");
  app.add_option("--clients", clients_text, "comma-separated client counts");
  app.add_option("--rows", rows_text,
                 "comma-separated rows to measure: info (GetModelInfo), decode (joints), poses (Decode without "
                 "joints), encode, long (Encode of 5,000 frames), beside (decode while two clients send long "
                 "Encodes)");
  app.add_option("--server-pid", server_pid,
                 "the server's process id, when it runs on this machine: also print its CPU time per call");
  if (std::optional<int> exit = program::ParseCommandLine(app, argc, argv)) return *exit;
  std::vector<int> client_counts;
  for (absl::string_view s : absl::StrSplit(clients_text, ',')) {
    int n = 0;
    if (!absl::SimpleAtoi(s, &n) || n < 1) {
      std::fprintf(stderr, "service_load: --clients: \"%s\" is not a positive count\n", std::string(s).c_str());
      return 2;
    }
    client_counts.push_back(n);
  }
  std::set<std::string> rows;
  for (absl::string_view s : absl::StrSplit(rows_text, ',')) {
    if (s != "info" && s != "decode" && s != "poses" && s != "encode" && s != "long" && s != "beside") {
      std::fprintf(stderr, "service_load: --rows: \"%s\" is not one of info, decode, poses, encode, long, beside\n",
                   std::string(s).c_str());
      return 2;
    }
    rows.insert(std::string(s));
  }

  // The probe retries while the server is still loading its model; the
  // measured calls make one attempt each.
  cl::ClientOptions probe_options = options;
  probe_options.max_attempts = 20;
  probe_options.max_backoff_s = 1.0;
  auto probe = cl::MotionPriorClient::Connect(probe_options);
  if (!probe.ok()) return 1;
  cl::CallOptions patient;
  patient.timeout_s = 30;  // The server may still be loading.
  absl::StatusOr<cl::ModelInfo> info = (*probe)->GetModelInfo(patient);
  if (!info.ok()) {
    std::fprintf(stderr, "service_load: %s: %s\n", options.target.c_str(), std::string(info.status().message()).c_str());
    return 1;
  }
  const cl::PoseSequence motion = MakeMotion(100, 30.0);
  absl::StatusOr<cl::Latents> latents = (*probe)->Encode(motion);
  if (!latents.ok()) {
    std::fprintf(stderr, "service_load: Encode: %s\n", std::string(latents.status().message()).c_str());
    return 1;
  }
  cl::Latents one_second = *latents;
  one_second.duration_s = 1.0;
  std::vector<double> timestamps;
  for (int k = 0; k <= 30; ++k) timestamps.push_back(latents->start_time_s + k / 30.0);
  const cl::DecodeOutputs joints{.joints = true};
  const cl::DecodeOutputs poses_only;

  std::printf("service_load: %s, model %s (m=%lld, D=%lld, body %lld vertices), %u cores, load average %s\n",
              options.target.c_str(), info->model_version.c_str(), (long long)info->num_primitives,
              (long long)info->latent_dim, (long long)info->body_model.num_vertices,
              std::thread::hardware_concurrency(), program::LoadAverage().c_str());
  std::printf("%-40s %8s %9s %9s %11s %8s %12s %12s\n", "call", "clients", "p50 ms", "p99 ms", "calls/s", "errors",
              "server CPU", "client CPU");
  auto cpu = [](double ms) {
    char text[32] = "-";
    if (ms >= 0) std::snprintf(text, sizeof(text), "%.3f ms", ms);
    return std::string(text);
  };
  auto print_rss = [&](const char* when) {
    if (server_pid > 0) std::printf("server RSS %s: %.0f MB\n", when, ResidentMegabytes(server_pid));
  };
  auto print = [&](const char* what, int clients, const Row& r) {
    std::printf("%-40s %8d %9.3f %9.3f %11.1f %8lld %12s %12s\n", what, clients, r.p50_ms, r.p99_ms, r.throughput,
                (long long)r.errors, cpu(r.server_cpu_ms).c_str(), cpu(r.client_cpu_ms).c_str());
    print_rss("after it");
    std::fflush(stdout);
  };
  print_rss("before");
  // The transport floor: a call that does no tensor work.
  if (rows.count("info")) {
    print("GetModelInfo (no tensor work)", client_counts.front(),
          Measure(options, client_counts.front(), warmup_s, seconds, server_pid, [&](const cl::MotionPriorClient& c) {
            return c.GetModelInfo().ok();
          }));
  }
  for (int clients : rows.count("decode") ? client_counts : std::vector<int>{}) {
    print("Decode 1 s @ 30 fps (31 t), joints", clients,
          Measure(options, clients, warmup_s, seconds, server_pid, [&](const cl::MotionPriorClient& c) {
            return c.Decode(one_second, timestamps, joints).ok();
          }));
  }
  // Without joint positions, to separate the decoder from forward kinematics.
  if (rows.count("poses")) {
    print("Decode 1 s @ 30 fps (31 t), poses only", client_counts.front(),
          Measure(options, client_counts.front(), warmup_s, seconds, server_pid, [&](const cl::MotionPriorClient& c) {
            return c.Decode(one_second, timestamps, poses_only).ok();
          }));
  }
  for (int clients : rows.count("encode") ? client_counts : std::vector<int>{}) {
    print("Encode 100 frames", clients, Measure(options, clients, warmup_s, seconds, server_pid, [&](const cl::MotionPriorClient& c) {
            return c.Encode(motion).ok();
          }));
  }
  const cl::PoseSequence long_motion = MakeMotion(kLongFrames, 120.0);
  auto encode_long = [&](const cl::MotionPriorClient& c) { return c.Encode(long_motion).ok(); };
  if (rows.count("long")) {
    print("Encode 5,000 frames (default refinement)", client_counts.front(),
          Measure(options, client_counts.front(), warmup_s, seconds, server_pid, encode_long));
  }
  if (rows.count("beside")) {
    // Two clients keep the server busy with long Encodes meanwhile.
    std::atomic<bool> stop{false};
    std::vector<std::thread> background;
    for (int i = 0; i < 2; ++i) {
      background.emplace_back([&] {
        auto client = cl::MotionPriorClient::Connect(options);
        while (client.ok() && !stop.load()) encode_long(**client);
      });
    }
    print("Decode 31 t, joints, beside 2 long Encodes", 1,
          Measure(options, 1, warmup_s, seconds, server_pid, [&](const cl::MotionPriorClient& c) {
            return c.Decode(one_second, timestamps, joints).ok();
          }));
    stop = true;
    for (auto& t : background) t.join();
  }
  std::this_thread::sleep_for(std::chrono::seconds(3));
  print_rss("after 3 idle seconds");
  std::printf("load average after: %s\n", program::LoadAverage().c_str());
  return 0;
}
