// Completion scaled out: three motionprior-server processes (replicas) on one
// real PostgreSQL server (tests/support/postgres_server.h). Jobs submitted to
// one replica are run by all; kill -9 of a replica in the middle of a job
// loses nothing: another replica runs it again once its lease expired, the
// client's Wait on a surviving replica returns the result, and no job runs to
// completion twice. A Watch on one replica follows a run on another, and a
// cancel through it stops that run; a restarted PostgreSQL is reconnected to
// and the work goes on; bad input is refused as on one server.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "absl/strings/str_cat.h"
#include "client/motionprior_client.h"
#include "core/model/prior_runtime.h"
#include "tests/server/job_test_support.h"
#include "tests/server/server_process.h"
#include "tests/support/postgres_server.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_prior.h"

namespace motionprior {
namespace {

namespace cl = ::motionprior::client;
using testing::ReadAll;

constexpr double kLeaseS = 1.5;

int Occurrences(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

class ReplicasProcessTest : public ::testing::Test {
 protected:
  struct Replica {
    int port = 0;
    pid_t pid = -1;
    std::string log;
    std::unique_ptr<cl::MotionPriorClient> client;
  };

  void SetUp() override {
    if (auto reason = testing::PostgresServer::MissingReason()) GTEST_SKIP() << *reason;
    absl::StatusOr<std::unique_ptr<testing::PostgresServer>> pg = testing::PostgresServer::Start();
    ASSERT_TRUE(pg.ok()) << pg.status();
    pg_ = std::move(*pg);
    auto files = testing::WriteTinyPrior(dir_.path());
    ASSERT_TRUE(files.ok()) << files.status();
    files_ = *files;
    auto runtime = model::MotionPriorRuntime::Load({.checkpoint = files_.checkpoint, .body_model = files_.body_model});
    ASSERT_TRUE(runtime.ok()) << runtime.status();
    runtime_ = std::move(*runtime);
  }

  void TearDown() override {
    for (Replica& r : replicas_) {
      if (r.pid > 0) {
        kill(r.pid, SIGKILL);
        testing::WaitExit(r.pid, 30);
      }
    }
  }

  // Starts replica n (log: replica<n>.log) and connects once it is serving.
  void Start(int n) {
    if (static_cast<int>(replicas_.size()) <= n) replicas_.resize(n + 1);
    Replica& r = replicas_[n];
    r.port = testing::FreePort();
    const std::string config = dir_.File(absl::StrCat("replica", n, ".json"));
    std::ofstream(config) << "{\"address\": \"127.0.0.1:" << r.port << "\", \"workers\": 1, \"shutdown_grace_s\": 1,"
                          << " \"completion\": {\"store\": \"" << pg_->url() << "\", \"init_encoder\": \"\","
                          << " \"workers\": 1, \"max_iterations\": 1000000, \"lease_s\": " << kLeaseS << "}}";
    r.log = dir_.File(absl::StrCat("replica", n, ".log"));
    r.pid = testing::StartProcess(MOTIONPRIOR_SERVER_BINARY,
                                  {"--config", config, "--checkpoint", files_.checkpoint, "--body_model",
                                   files_.body_model},
                                  r.log);
    cl::ClientOptions options;
    options.target = absl::StrCat("127.0.0.1:", r.port);
    options.own_connection = true;
    options.max_attempts = 1;
    auto client = cl::MotionPriorClient::Connect(options);
    ASSERT_TRUE(client.ok());
    r.client = std::move(*client);
    for (int i = 0; i < 600; ++i) {
      absl::StatusOr<cl::HealthStatus> h = r.client->Health("motionprior.v1.MotionCompletion");
      if (h.ok() && *h == cl::HealthStatus::kServing) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    FAIL() << "replica " << n << " did not start serving: " << ReadAll(r.log);
  }

  cl::Job Submit(const cl::MotionPriorClient& client, int iterations, uint64_t seed) {
    auto frames = testing::MakeTestClouds(*runtime_, {.frames = 6, .points_per_frame = 100, .seed = seed});
    EXPECT_TRUE(frames.ok()) << frames.status();
    cl::CompleteRequest request;
    request.frames = *frames;
    request.options.max_iterations = iterations;
    request.options.patience = iterations;  // Runs to the last iteration.
    request.name = absl::StrCat("seed", seed);
    absl::StatusOr<cl::Job> job = client.Complete(request);
    EXPECT_TRUE(job.ok()) << job.status();
    return job.ok() ? *job : cl::Job{};
  }

  // The replica whose log says it claimed `job_id` last (-1: none yet).
  int Holder(const std::string& job_id) const {
    int holder = -1;
    size_t latest = 0;
    for (size_t n = 0; n < replicas_.size(); ++n) {
      const std::string log = ReadAll(replicas_[n].log);
      const size_t claims = Occurrences(log, "job id=" + job_id + " claimed");
      if (claims > latest) {
        latest = claims;
        holder = static_cast<int>(n);
      }
    }
    return holder;
  }

  // Until `job_id` runs past its first iteration (read through `client`).
  void AwaitIteration(const cl::MotionPriorClient& client, const std::string& job_id) {
    for (int i = 0; i < 6000; ++i) {
      absl::StatusOr<cl::Job> job = client.GetJob(job_id);
      ASSERT_TRUE(job.ok()) << job.status();
      if (job->state == cl::JobState::kRunning && job->progress.iteration > 0) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    FAIL() << "job " << job_id << " never ran";
  }

  std::string AllLogs() const {
    std::string all;
    for (const Replica& r : replicas_) all += ReadAll(r.log);
    return all;
  }

  testing::TempDir dir_;
  std::unique_ptr<testing::PostgresServer> pg_;
  testing::TinyPriorFiles files_;
  std::unique_ptr<model::MotionPriorRuntime> runtime_;
  std::vector<Replica> replicas_;
};

TEST_F(ReplicasProcessTest, JobsSubmittedToOneRunOnAllAndKillDashNineOfOneLosesNothing) {
  for (int n = 0; n < 3; ++n) Start(n);
  const cl::MotionPriorClient& front = *replicas_[0].client;
  std::vector<cl::Job> jobs;
  for (int i = 0; i < 6; ++i) jobs.push_back(Submit(front, 150, 100 + i));
  // Bad input is refused as on one server, whichever replica gets it.
  cl::CompleteRequest empty;
  absl::StatusOr<cl::Job> refused = replicas_[1].client->Complete(empty);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kInvalidArgument) << refused.status();

  // A job running on a replica other than the front one: that replica dies.
  std::string victim_job;
  int victim = -1;
  for (int tries = 0; tries < 3000 && victim < 1; ++tries) {
    for (const cl::Job& job : jobs) {
      absl::StatusOr<cl::Job> now = front.GetJob(job.job_id);
      ASSERT_TRUE(now.ok()) << now.status();
      const int holder = Holder(job.job_id);
      if (now->state == cl::JobState::kRunning && now->progress.iteration > 0 && holder >= 1) {
        victim_job = job.job_id;
        victim = holder;
        break;
      }
    }
    if (victim < 1) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GE(victim, 1) << "no job ran on replicas 1 or 2: " << AllLogs();
  ASSERT_EQ(kill(replicas_[victim].pid, SIGKILL), 0);
  EXPECT_EQ(testing::WaitExit(replicas_[victim].pid, 30), 128 + SIGKILL);
  replicas_[victim].pid = -1;

  for (const cl::Job& job : jobs) {
    absl::StatusOr<cl::Job> ended = front.WaitJob(job.job_id, {.timeout_s = 180});
    ASSERT_TRUE(ended.ok()) << ended.status() << AllLogs();
    EXPECT_EQ(ended->state, cl::JobState::kSucceeded) << job.job_id << ": " << ended->error;
    EXPECT_EQ(ended->summary.iterations, 150);
    EXPECT_EQ(ended->attempts, job.job_id == victim_job ? 2 : 1) << job.job_id;
    EXPECT_TRUE(front.GetJobResult(job.job_id).ok());
  }
  const std::string logs = AllLogs();
  for (const cl::Job& job : jobs) {  // Each ran to completion once, on one replica.
    EXPECT_EQ(Occurrences(logs, "job id=" + job.job_id + " state=SUCCEEDED"), 1) << job.job_id << logs;
  }
  EXPECT_NE(logs.find("job id=" + victim_job + ": the lease of run 1 expired"), std::string::npos) << logs;
  int replicas_that_ran = 0;
  for (const Replica& r : replicas_) replicas_that_ran += ReadAll(r.log).find(" claimed (") != std::string::npos;
  EXPECT_GE(replicas_that_ran, 2) << logs;
  // The killed replica comes back and sees the same jobs.
  Start(victim);
  absl::StatusOr<cl::JobList> listed = replicas_[victim].client->ListJobs({.page_size = 100});
  ASSERT_TRUE(listed.ok()) << listed.status();
  EXPECT_EQ(listed->jobs.size(), jobs.size());
}

TEST_F(ReplicasProcessTest, ACancelThroughOneReplicaStopsTheRunOnAnother) {
  Start(0);
  Start(1);
  const cl::Job job = Submit(*replicas_[0].client, 1000000, 7);
  AwaitIteration(*replicas_[0].client, job.job_id);
  const int holder = Holder(job.job_id);
  ASSERT_GE(holder, 0);
  const cl::MotionPriorClient& other = *replicas_[1 - holder].client;
  // The run's progress reaches a Watch on the other replica (through the database).
  std::vector<int64_t> seen;
  absl::StatusOr<cl::Job> watched = other.WatchJob(
      job.job_id,
      [&](const cl::Job& update) {
        seen.push_back(update.progress.iteration);
        return seen.size() < 3;
      },
      10.0, {.timeout_s = 30});
  EXPECT_EQ(watched.status().code(), absl::StatusCode::kCancelled) << watched.status();  // We stopped watching.
  ASSERT_EQ(seen.size(), 3u);
  EXPECT_LT(seen.front(), seen.back());
  const auto asked = std::chrono::steady_clock::now();
  absl::StatusOr<cl::Job> cancelling = other.CancelJob(job.job_id);
  ASSERT_TRUE(cancelling.ok()) << cancelling.status();
  EXPECT_EQ(cancelling->state, cl::JobState::kRunning);
  absl::StatusOr<cl::Job> ended = other.WaitJob(job.job_id, {.timeout_s = 30});
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - asked).count();
  ASSERT_TRUE(ended.ok()) << ended.status();
  EXPECT_EQ(ended->state, cl::JobState::kCancelled) << ended->error;
  // The holder learns it at its next renewal (every lease_s / 5), the other's
  // Wait at its next poll.
  EXPECT_LT(took_s, kLeaseS + 2.0);
  EXPECT_NE(ReadAll(replicas_[holder].log).find("cancel requested through another replica"), std::string::npos);
}

TEST_F(ReplicasProcessTest, ARestartedPostgresIsReconnectedToAndTheWorkGoesOn) {
  Start(0);
  Start(1);
  const cl::Job before = Submit(*replicas_[0].client, 20, 11);
  ASSERT_TRUE(replicas_[1].client->WaitJob(before.job_id, {.timeout_s = 60}).ok());
  ASSERT_TRUE(pg_->Stop().ok());
  absl::StatusOr<cl::Job> down = replicas_[1].client->GetJob(before.job_id);
  EXPECT_EQ(down.status().code(), absl::StatusCode::kUnavailable) << down.status();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // Workers meet the closed database too.
  ASSERT_TRUE(pg_->Resume().ok());
  const cl::Job after = Submit(*replicas_[1].client, 20, 12);
  for (const cl::Job* job : {&before, &after}) {
    absl::StatusOr<cl::Job> ended = replicas_[0].client->WaitJob(job->job_id, {.timeout_s = 60});
    ASSERT_TRUE(ended.ok()) << ended.status() << AllLogs();
    EXPECT_EQ(ended->state, cl::JobState::kSucceeded) << ended->error;
  }
  for (Replica& r : replicas_) {  // Both still up, and a SIGTERM ends each cleanly.
    ASSERT_EQ(kill(r.pid, SIGTERM), 0);
    EXPECT_EQ(testing::WaitExit(r.pid, 30), 0) << ReadAll(r.log);
    r.pid = -1;
  }
}

}  // namespace
}  // namespace motionprior
