// Completion jobs survive kill -9: a real motionprior-server process with a
// finished, a cancelled, a running and queued jobs is killed with SIGKILL and
// restarted on the same job store. No job is lost: the finished one keeps its
// result, the queued ones run, the interrupted one runs again (or, once it has
// used its attempts, ends FAILED saying why).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <fstream>
#include <map>
#include <thread>

#include "client/motionprior_client.h"
#include "core/model/prior_runtime.h"
#include "tests/server/job_test_support.h"
#include "tests/server/server_process.h"
#include "tests/support/tiny_prior.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

namespace cl = ::motionprior::client;
using testing::ReadAll;

class JobsProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto files = testing::WriteTinyPrior(dir_.path());
    ASSERT_TRUE(files.ok()) << files.status();
    files_ = *files;
    auto runtime = model::MotionPriorRuntime::Load({.checkpoint = files_.checkpoint, .body_model = files_.body_model});
    ASSERT_TRUE(runtime.ok()) << runtime.status();
    runtime_ = std::move(*runtime);
    port_ = testing::FreePort();
  }

  void TearDown() override {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      testing::WaitExit(pid_, 30);
    }
  }

  void WriteConfig(int max_attempts) {
    std::ofstream(dir_.File("server.json"))
        << "{\"address\": \"127.0.0.1:" << port_ << "\", \"workers\": 1, \"shutdown_grace_s\": 1,"
        << " \"completion\": {\"store\": \"" << dir_.File("jobs.sqlite") << "\", \"init_encoder\": \"\","
        << " \"workers\": 1, \"max_iterations\": 1000000, \"max_attempts\": " << max_attempts << "}}";
  }

  // Starts the server (log: log.<n>) and connects once it is serving.
  void Start(int n) {
    log_ = dir_.File("log." + std::to_string(n));
    pid_ = testing::StartProcess(MOTIONPRIOR_SERVER_BINARY,
                                 {"--config", dir_.File("server.json"), "--checkpoint", files_.checkpoint,
                                  "--body_model", files_.body_model},
                                 log_);
    cl::ClientOptions options;
    options.target = "127.0.0.1:" + std::to_string(port_);
    options.own_connection = true;
    options.max_attempts = 1;
    auto client = cl::MotionPriorClient::Connect(options);
    ASSERT_TRUE(client.ok());
    client_ = std::move(*client);
    for (int i = 0; i < 600; ++i) {
      absl::StatusOr<cl::HealthStatus> h = client_->Health("motionprior.v1.MotionCompletion");
      if (h.ok() && *h == cl::HealthStatus::kServing) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    FAIL() << "the server did not start serving: " << ReadAll(log_);
  }

  void KillHard() {
    ASSERT_EQ(kill(pid_, SIGKILL), 0);
    EXPECT_EQ(testing::WaitExit(pid_, 30), 128 + SIGKILL);
    pid_ = -1;
    client_.reset();
  }

  cl::Job Submit(int iterations, bool until_max, uint64_t seed) {
    auto frames = testing::MakeTestClouds(*runtime_, {.frames = 6, .points_per_frame = 100, .seed = seed});
    EXPECT_TRUE(frames.ok()) << frames.status();
    cl::CompleteRequest request;
    request.frames = *frames;
    request.options.max_iterations = iterations;
    if (until_max) request.options.patience = iterations;  // Never "converged" before the end.
    request.name = "seed" + std::to_string(seed);
    absl::StatusOr<cl::Job> job = client_->Complete(request);
    EXPECT_TRUE(job.ok()) << job.status();
    return job.ok() ? *job : cl::Job{};
  }

  void AwaitIteration(const std::string& job_id) {
    for (int i = 0; i < 3000; ++i) {
      absl::StatusOr<cl::Job> job = client_->GetJob(job_id);
      ASSERT_TRUE(job.ok()) << job.status();
      if (job->state == cl::JobState::kRunning && job->progress.iteration > 0) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    FAIL() << "job " << job_id << " never ran";
  }

  std::map<std::string, cl::Job> ListAll() {
    std::map<std::string, cl::Job> jobs;
    cl::ListJobsRequest request{.page_size = 2};
    while (true) {
      absl::StatusOr<cl::JobList> page = client_->ListJobs(request);
      EXPECT_TRUE(page.ok()) << page.status();
      if (!page.ok()) break;
      for (const cl::Job& j : page->jobs) jobs[j.job_id] = j;
      if (page->next_page_token.empty()) break;
      request.page_token = page->next_page_token;
    }
    return jobs;
  }

  testing::TempDir dir_;
  testing::TinyPriorFiles files_;
  std::unique_ptr<model::MotionPriorRuntime> runtime_;
  int port_ = 0;
  pid_t pid_ = -1;
  std::string log_;
  std::unique_ptr<cl::MotionPriorClient> client_;
};

TEST_F(JobsProcessTest, KillDashNineLosesNoJob) {
  WriteConfig(/*max_attempts=*/2);
  Start(1);
  const cl::Job finished = Submit(5, false, 1);
  absl::StatusOr<cl::Job> done = client_->WaitJob(finished.job_id, {.timeout_s = 60});
  ASSERT_TRUE(done.ok() && done->state == cl::JobState::kSucceeded) << done.status();
  absl::StatusOr<cl::JobResult> result_before = client_->GetJobResult(finished.job_id);
  ASSERT_TRUE(result_before.ok());
  const cl::Job running = Submit(300, true, 2);
  const cl::Job queued_1 = Submit(5, false, 3);
  const cl::Job cancelled = Submit(5, false, 4);
  const cl::Job queued_2 = Submit(5, false, 5);
  AwaitIteration(running.job_id);
  ASSERT_EQ(client_->CancelJob(cancelled.job_id)->state, cl::JobState::kCancelled);
  KillHard();

  Start(2);
  std::map<std::string, cl::Job> jobs = ListAll();
  ASSERT_EQ(jobs.size(), 5u) << ReadAll(log_);
  EXPECT_EQ(jobs.at(finished.job_id).state, cl::JobState::kSucceeded);
  EXPECT_EQ(jobs.at(cancelled.job_id).state, cl::JobState::kCancelled);
  // The restarted server runs them at once, so by now each may be queued,
  // running or even done, but none failed or was dropped.
  for (const cl::Job* job : {&running, &queued_1, &queued_2}) {
    const cl::JobState state = jobs.at(job->job_id).state;
    EXPECT_TRUE(!cl::IsFinal(state) || state == cl::JobState::kSucceeded) << job->job_id;
  }
  absl::StatusOr<cl::JobResult> result_after = client_->GetJobResult(finished.job_id);
  ASSERT_TRUE(result_after.ok()) << result_after.status();
  EXPECT_EQ(result_after->latents.z.values, result_before->latents.z.values);
  for (const cl::Job* job : {&running, &queued_1, &queued_2}) {
    absl::StatusOr<cl::Job> ended = client_->WaitJob(job->job_id, {.timeout_s = 120});
    ASSERT_TRUE(ended.ok()) << ended.status();
    EXPECT_EQ(ended->state, cl::JobState::kSucceeded) << job->job_id << ": " << ended->error;
    EXPECT_EQ(ended->attempts, job == &running ? 2 : 1) << job->job_id;
    if (job == &running) {
      EXPECT_EQ(ended->summary.iterations, 300);
    }
  }
  const std::string log = ReadAll(log_);
  EXPECT_NE(log.find("job id=" + running.job_id + " was RUNNING when the server stopped: now QUEUED"),
            std::string::npos) << log;
  EXPECT_NE(log.find("job id=" + running.job_id + " state=SUCCEEDED attempt=2"), std::string::npos) << log;
  EXPECT_NE(log.find("final_chamfer_mm="), std::string::npos) << log;
}

TEST_F(JobsProcessTest, AJobInterruptedOnItsLastAttemptEndsFailedWithTheReason) {
  WriteConfig(/*max_attempts=*/1);
  Start(1);
  const cl::Job running = Submit(1000000, true, 7);
  const cl::Job queued = Submit(5, false, 8);
  AwaitIteration(running.job_id);
  KillHard();

  Start(2);
  absl::StatusOr<cl::Job> failed = client_->GetJob(running.job_id);
  ASSERT_TRUE(failed.ok()) << failed.status();
  EXPECT_EQ(failed->state, cl::JobState::kFailed);
  EXPECT_EQ(failed->error.code(), absl::StatusCode::kAborted);
  EXPECT_NE(failed->error.message().find("the server stopped during each of the job's 1 runs"),
            absl::string_view::npos) << failed->error;
  absl::StatusOr<cl::Job> ran = client_->WaitJob(queued.job_id, {.timeout_s = 60});
  ASSERT_TRUE(ran.ok()) << ran.status();
  EXPECT_EQ(ran->state, cl::JobState::kSucceeded);
  // Stopped with SIGTERM now, the store is released for the next server.
  ASSERT_EQ(kill(pid_, SIGTERM), 0);
  EXPECT_EQ(testing::WaitExit(pid_, 30), 0) << ReadAll(log_);
  pid_ = -1;
}

}  // namespace
}  // namespace motionprior
