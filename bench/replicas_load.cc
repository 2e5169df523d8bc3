// replicas_load: completion jobs through 1, 2 and 3 motionprior-server
// replicas on one PostgreSQL job store (a throwaway server from Debian's
// packages, tests/support/postgres_server.h), against one server on SQLite.
// Every job is submitted to the first replica and waited for there; the
// replicas claim them from the database. Prints per row: jobs per minute, how
// many jobs each replica ran, and the latency of GetJob of a finished job
// (p50 / p99 over --gets calls), the figure the shared store adds to every
// call that reads a job.
//
//   build/release/bench/replicas_load --replicas 1,2,3 --jobs 12 --iterations 40
//
// On a machine with fewer cores than replicas the jobs/min figure shows the
// queue's overhead and that the work spreads, not the speed-up a cluster of
// machines would give. The load average is printed with the figures.
#include <CLI/CLI.hpp>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/motionprior_client.h"
#include "core/model/prior_runtime.h"
#include "core/util/status_macros.h"
#include "tests/server/job_test_support.h"
#include "tests/server/server_process.h"
#include "tests/support/postgres_server.h"
#include "tests/support/test_support.h"
#include "tools/support/program.h"

namespace {

namespace cl = ::motionprior::client;
namespace mt = ::motionprior::testing;
using Clock = std::chrono::steady_clock;

struct Flags {
  std::string checkpoint = "models/prior.ckpt";
  std::string body_model = "models/open_body.npz";
  std::string replicas = "1,2,3";
  int jobs = 12;
  int iterations = 40;
  int gets = 300;
};

struct Row {
  std::string store;
  int replicas = 0;
  double jobs_per_min = 0;
  std::vector<int> ran;  // jobs each replica ran
  double get_p50_us = 0, get_p99_us = 0;
  int failed = 0;
};

class Servers {
 public:
  ~Servers() {
    for (pid_t pid : pids_) {
      kill(pid, SIGTERM);
      mt::WaitExit(pid, 30);
    }
  }
  // Starts one server on `store`; returns its client once it serves completion.
  absl::StatusOr<std::unique_ptr<cl::MotionPriorClient>> Start(const Flags& flags, const std::string& dir,
                                                               const std::string& store) {
    const int n = static_cast<int>(pids_.size());
    const int port = mt::FreePort();
    const std::string config = absl::StrCat(dir, "/server", n, ".json");
    std::ofstream(config) << "{\"address\": \"127.0.0.1:" << port << "\", \"workers\": 1,"
                          << " \"completion\": {\"store\": \"" << store << "\", \"init_encoder\": \"\","
                          << " \"workers\": 1, \"torch_threads\": 1, \"queue_capacity\": 1000}}";
    logs_.push_back(absl::StrCat(dir, "/server", n, ".log"));
    pids_.push_back(mt::StartProcess(MOTIONPRIOR_SERVER_BINARY,
                                     {"--config", config, "--checkpoint", flags.checkpoint, "--body_model",
                                      flags.body_model},
                                     logs_.back()));
    cl::ClientOptions options;
    options.target = absl::StrCat("127.0.0.1:", port);
    options.own_connection = true;
    MP_ASSIGN_OR_RETURN(std::unique_ptr<cl::MotionPriorClient> client, cl::MotionPriorClient::Connect(options));
    for (int i = 0; i < 1200; ++i) {
      absl::StatusOr<cl::HealthStatus> h = client->Health("motionprior.v1.MotionCompletion");
      if (h.ok() && *h == cl::HealthStatus::kServing) return client;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return absl::DeadlineExceededError(absl::StrCat("server ", n, " did not start: ", mt::ReadAll(logs_.back())));
  }
  // Jobs each server's log says it claimed or (SQLite) ran.
  std::vector<int> Ran() const {
    std::vector<int> ran;
    for (const std::string& log : logs_) {
      const std::string text = mt::ReadAll(log);
      int n = 0;
      for (size_t at = text.find(" state=SUCCEEDED"); at != std::string::npos; at = text.find(" state=SUCCEEDED", at + 1)) ++n;
      ran.push_back(n);
    }
    return ran;
  }

 private:
  std::vector<pid_t> pids_;
  std::vector<std::string> logs_;
};

absl::StatusOr<Row> Measure(const Flags& flags, const motionprior::model::MotionPriorRuntime& runtime,
                            const std::string& store, const std::string& label, int replicas) {
  mt::TempDir dir;
  Servers servers;
  std::vector<std::unique_ptr<cl::MotionPriorClient>> clients;
  for (int r = 0; r < replicas; ++r) {
    MP_ASSIGN_OR_RETURN(std::unique_ptr<cl::MotionPriorClient> client, servers.Start(flags, dir.path(), store));
    clients.push_back(std::move(client));
  }
  const cl::MotionPriorClient& front = *clients.front();
  std::vector<std::vector<cl::PointCloudFrame>> inputs;
  for (int j = 0; j < flags.jobs; ++j) {
    MP_ASSIGN_OR_RETURN(std::vector<cl::PointCloudFrame> frames,
                        mt::MakeTestClouds(runtime, {.frames = 6, .points_per_frame = 100,
                                                     .seed = static_cast<uint64_t>(j + 1)}));
    inputs.push_back(std::move(frames));
  }
  const Clock::time_point start = Clock::now();
  std::vector<std::string> ids;
  for (int j = 0; j < flags.jobs; ++j) {
    cl::CompleteRequest request;
    request.frames = inputs[j];
    request.options.max_iterations = flags.iterations;
    request.options.patience = flags.iterations;
    MP_ASSIGN_OR_RETURN(cl::Job job, front.Complete(request));
    ids.push_back(job.job_id);
  }
  Row row;
  row.store = label;
  row.replicas = replicas;
  for (const std::string& id : ids) {
    MP_ASSIGN_OR_RETURN(cl::Job job, front.WaitJob(id, {.timeout_s = 3600}));
    row.failed += job.state != cl::JobState::kSucceeded;
  }
  row.jobs_per_min = flags.jobs / std::chrono::duration<double>(Clock::now() - start).count() * 60;
  row.ran = servers.Ran();
  std::vector<double> us;
  for (int i = 0; i < flags.gets; ++i) {
    const Clock::time_point t0 = Clock::now();
    MP_RETURN_IF_ERROR(front.GetJob(ids[i % ids.size()]).status());
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  std::sort(us.begin(), us.end());
  row.get_p50_us = us[us.size() / 2];
  row.get_p99_us = us[std::min(us.size() - 1, us.size() * 99 / 100)];
  return row;
}

void Print(const Row& row) {
  std::string ran;
  for (int n : row.ran) absl::StrAppend(&ran, ran.empty() ? "" : " / ", n);
  std::printf("| %-10s | %8d | %11.1f | %-14s | %9.0f | %9.0f | %6d |\n", row.store.c_str(), row.replicas,
              row.jobs_per_min, ran.c_str(), row.get_p50_us, row.get_p99_us, row.failed);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"completion jobs per minute over 1-3 replicas on PostgreSQL vs one server on SQLite"};
  Flags flags;
  app.add_option("--checkpoint", flags.checkpoint, "the prior the servers load");
  app.add_option("--body-model", flags.body_model, "its body model");
  app.add_option("--replicas", flags.replicas, "replica counts, comma-separated");
  app.add_option("--jobs", flags.jobs, "jobs per row")->check(CLI::PositiveNumber);
  app.add_option("--iterations", flags.iterations, "optimizer iterations per job")->check(CLI::PositiveNumber);
  app.add_option("--gets", flags.gets, "GetJob calls timed per row")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  if (auto reason = mt::PostgresServer::MissingReason()) {
    std::fprintf(stderr, "replicas_load: %s\n", reason->c_str());
    return 2;
  }
  auto runtime = motionprior::model::MotionPriorRuntime::Load({.checkpoint = flags.checkpoint,
                                                                .body_model = flags.body_model});
  if (!runtime.ok()) return motionprior::program::Fail("replicas_load", runtime.status());
  std::vector<int> counts;
  for (absl::string_view part : absl::StrSplit(flags.replicas, ',')) {
    int n = 0;
    if (!absl::SimpleAtoi(part, &n) || n < 1) {
      std::fprintf(stderr, "replicas_load: --replicas: \"%s\" is not a positive count\n", std::string(part).c_str());
      return 2;
    }
    counts.push_back(n);
  }
  std::printf("%d jobs of 6 frames x 100 points, %d iterations each; 1 worker, 1 torch thread per server; "
              "%u cores\n\n", flags.jobs, flags.iterations, std::thread::hardware_concurrency());
  std::printf("| store      | replicas | jobs / min  | ran (each)     | Get p50 us | Get p99 us | failed |\n");
  std::printf("|------------|----------|-------------|----------------|-----------|-----------|--------|\n");
  std::fflush(stdout);  // Before any fork: a child leaving through exit() would print it again.
  mt::TempDir sqlite_dir;
  absl::StatusOr<Row> sqlite = Measure(flags, **runtime, sqlite_dir.File("jobs.sqlite"), "SQLite", 1);
  if (!sqlite.ok()) return motionprior::program::Fail("replicas_load", sqlite.status());
  Print(*sqlite);
  for (int n : counts) {
    absl::StatusOr<std::unique_ptr<mt::PostgresServer>> pg = mt::PostgresServer::Start();
    if (!pg.ok()) return motionprior::program::Fail("replicas_load", pg.status());
    absl::StatusOr<Row> row = Measure(flags, **runtime, (*pg)->url(), "PostgreSQL", n);
    if (!row.ok()) return motionprior::program::Fail("replicas_load", row.status());
    Print(*row);
  }
  double load[3] = {};
  if (getloadavg(load, 3) == 3) std::printf("\nload average %.2f %.2f %.2f\n", load[0], load[1], load[2]);
  return 0;
}
