// JobManager on a real SQLite store whose disk fills up (full_disk_vfs.h):
// the state a client sees never runs ahead of what is stored, a result that
// cannot be stored is retried and then given up with a stated reason, and
// WaitJob returns only final states. The runs are a gate the test opens: the
// manager is independent of what a job computes (the completion runner is
// tested end to end in completion_jobs_test.cc).
#include "server/job_manager.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <future>
#include <memory>
#include <string>
#include <thread>

#include "server/job_store.h"
#include "tests/server/full_disk_vfs.h"

namespace motionprior::server {
namespace {

using std::chrono::milliseconds;
using std::chrono::system_clock;

Deadline In(double seconds) {
  return system_clock::now() + std::chrono::duration_cast<system_clock::duration>(std::chrono::duration<double>(seconds));
}

absl::Status Alive() { return absl::OkStatus(); }

// Latents of `values` floats (their size is what the store writes).
v1::Latents LatentsOf(int values) {
  v1::Latents latents;
  latents.mutable_z()->add_shape(values);
  for (int i = 0; i < values; ++i) latents.mutable_z()->add_values(0.001f * static_cast<float>(i));
  latents.set_duration_s(1.0);
  return latents;
}

v1::CompleteRequest Input() {
  v1::CompleteRequest request;
  request.set_name("clouds");
  request.add_frames()->set_timestamp_s(0.0);
  return request;
}

class JobManagerFullDiskTest : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = std::filesystem::temp_directory_path() /
              ("motionprior_job_manager_test_" + std::to_string(getpid()) + "_" +
               ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(folder_);
    disk_ = std::make_unique<testing::FullDisk>();
    Reopen();
  }
  void TearDown() override {
    Release();  // Runs still waiting end (their results are not looked at).
    manager_.reset();
    store_.reset();
    disk_.reset();
    std::filesystem::remove_all(folder_);
  }

  // The server restarting: the manager and store closed and opened again.
  void Reopen(JobManagerOptions options = Options()) {
    manager_.reset();
    store_.reset();
    auto store = JobStore::Open((folder_ / "jobs.sqlite").string());
    ASSERT_TRUE(store.ok()) << store.status();
    store_ = std::move(*store);
    auto manager = JobManager::Open(store_.get(), options);
    ASSERT_TRUE(manager.ok()) << manager.status();
    manager_ = std::move(*manager);
  }

  static JobManagerOptions Options() {
    JobManagerOptions options;
    options.nice = 0;
    options.store_retry_pause_s = 0.02;
    return options;
  }

  // Workers whose runs wait for Release(), then succeed with `latents`.
  void StartGatedRuns(int latent_values = 16) {
    manager_->Start([this, latent_values](const v1::CompleteRequest&, JobRun* run) -> absl::StatusOr<JobOutput> {
      ++runs_started_;
      while (released_.wait_for(milliseconds(5)) != std::future_status::ready) {
        if (run->cancelled()) return absl::CancelledError("cancelled");
      }
      JobOutput output;
      output.latents = LatentsOf(latent_values);
      output.summary.set_iterations(7);
      return output;
    });
  }
  void Release() {
    if (!released_once_.exchange(true)) release_.set_value();
  }

  v1::Job Submit() {
    auto job = manager_->Submit(Input(), {.num_frames = 1, .max_iterations = 7});
    EXPECT_TRUE(job.ok()) << job.status();
    return job.ok() ? *job : v1::Job();
  }

  // A job whose run ends while every write is refused.
  v1::Job RunEndingOnAFullDisk() {
    const v1::Job job = Submit();
    StartGatedRuns();
    AwaitState(job.job_id(), v1::JOB_STATE_RUNNING);
    disk_->Fill(true);
    Release();
    return job;
  }

  v1::Job AwaitState(const std::string& job_id, v1::JobState state) {
    absl::StatusOr<v1::Job> job;
    for (int i = 0; i < 2000; ++i) {
      job = manager_->Get(job_id);
      if (job.ok() && job->state() == state) return *job;
      std::this_thread::sleep_for(milliseconds(5));
    }
    ADD_FAILURE() << job_id << " never became " << v1::JobState_Name(state) << ": "
                  << (job.ok() ? v1::JobState_Name(job->state()) : job.status().ToString());
    return {};
  }

  // What the file says, read by a store of its own after the manager closed.
  v1::Job StoredAfterRestart(const std::string& job_id) {
    manager_.reset();
    store_.reset();
    auto store = JobStore::Open((folder_ / "jobs.sqlite").string());
    EXPECT_TRUE(store.ok()) << store.status();
    if (!store.ok()) return {};
    auto job = (*store)->Get(job_id);
    EXPECT_TRUE(job.ok()) << job.status();
    return job.ok() ? *job : v1::Job();
  }

  std::filesystem::path folder_;
  std::unique_ptr<testing::FullDisk> disk_;
  std::unique_ptr<JobStore> store_;
  std::unique_ptr<JobManager> manager_;
  std::promise<void> release_;
  std::shared_future<void> released_ = release_.get_future().share();
  std::atomic<bool> released_once_{false};
  std::atomic<int> runs_started_{0};
};

TEST_F(JobManagerFullDiskTest, SubmitOnAFullDiskAnswersResourceExhaustedAndQueuesNothing) {
  disk_->Fill(true);
  auto job = manager_->Submit(Input(), {.num_frames = 1});
  EXPECT_EQ(job.status().code(), absl::StatusCode::kResourceExhausted) << job.status();
  EXPECT_NE(job.status().message().find("full"), std::string::npos) << job.status();
  EXPECT_EQ(manager_->Counts().queued, 0);
  disk_->Fill(false);
  auto listed = manager_->List({}, 10, "");
  ASSERT_TRUE(listed.ok()) << listed.status();
  EXPECT_TRUE(listed->jobs.empty());
  EXPECT_GT(testing::FullDisk::refused_writes(), 0);
}

TEST_F(JobManagerFullDiskTest, CancelRefusedByTheStoreChangesNothingBeforeOrAfterARestart) {
  const v1::Job job = Submit();  // Workers not started: it stays QUEUED.
  disk_->Fill(true);
  auto cancelled = manager_->Cancel(job.job_id());
  EXPECT_EQ(cancelled.status().code(), absl::StatusCode::kResourceExhausted) << cancelled.status();
  EXPECT_NE(cancelled.status().message().find("is not cancelled, it is still QUEUED"), std::string::npos)
      << cancelled.status();
  // GetJob and WaitJob agree with what was said: still queued.
  auto now = manager_->Get(job.job_id());
  ASSERT_TRUE(now.ok()) << now.status();
  EXPECT_EQ(now->state(), v1::JOB_STATE_QUEUED);
  EXPECT_FALSE(now->cancel_requested());
  EXPECT_EQ(manager_->Counts().queued, 1);
  EXPECT_EQ(manager_->Wait(job.job_id(), In(0.1), Alive).status().code(), absl::StatusCode::kDeadlineExceeded);
  disk_->Fill(false);

  // The file says so too: a restart queues it, and it runs.
  EXPECT_EQ(StoredAfterRestart(job.job_id()).state(), v1::JOB_STATE_QUEUED);
  Reopen();
  StartGatedRuns();
  Release();
  auto done = manager_->Wait(job.job_id(), In(10), Alive);
  ASSERT_TRUE(done.ok()) << done.status();
  EXPECT_EQ(done->state(), v1::JOB_STATE_SUCCEEDED);
}

TEST_F(JobManagerFullDiskTest, CancelOnAFreeDiskIsStoredAndFinal) {
  const v1::Job job = Submit();
  auto cancelled = manager_->Cancel(job.job_id());
  ASSERT_TRUE(cancelled.ok()) << cancelled.status();
  EXPECT_EQ(cancelled->state(), v1::JOB_STATE_CANCELLED);
  auto waited = manager_->Wait(job.job_id(), In(1), Alive);
  ASSERT_TRUE(waited.ok()) << waited.status();
  EXPECT_EQ(waited->state(), v1::JOB_STATE_CANCELLED);
  EXPECT_EQ(StoredAfterRestart(job.job_id()).state(), v1::JOB_STATE_CANCELLED);
}

TEST_F(JobManagerFullDiskTest, AJobWhoseStartIsRefusedStaysQueuedAndStartsOnceTheDiskHasRoom) {
  const v1::Job job = Submit();
  disk_->Fill(true);
  StartGatedRuns();
  std::this_thread::sleep_for(milliseconds(200));  // Several refused starts.
  EXPECT_EQ(runs_started_.load(), 0);
  auto queued = manager_->Get(job.job_id());
  ASSERT_TRUE(queued.ok()) << queued.status();
  EXPECT_EQ(queued->state(), v1::JOB_STATE_QUEUED);
  EXPECT_NE(queued->progress().stage().find("refused its start"), std::string::npos) << queued->progress().stage();
  EXPECT_EQ(manager_->Counts().queued, 1);
  EXPECT_EQ(manager_->Counts().running, 0);

  disk_->Fill(false);
  AwaitState(job.job_id(), v1::JOB_STATE_RUNNING);
  Release();
  auto done = manager_->Wait(job.job_id(), In(10), Alive);
  ASSERT_TRUE(done.ok()) << done.status();
  EXPECT_EQ(done->state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done->attempts(), 1);
  EXPECT_EQ(runs_started_.load(), 1);
}

TEST_F(JobManagerFullDiskTest, ARunEndingOnAFullDiskStaysRunningUntilItsResultIsStored) {
  const v1::Job job = RunEndingOnAFullDisk();
  // The end cannot be stored: it is still RUNNING for GetJob, WaitJob and the counts.
  std::this_thread::sleep_for(milliseconds(200));
  auto storing = manager_->Get(job.job_id());
  ASSERT_TRUE(storing.ok()) << storing.status();
  EXPECT_EQ(storing->state(), v1::JOB_STATE_RUNNING);
  EXPECT_NE(storing->progress().stage().find("storing the run's end"), std::string::npos)
      << storing->progress().stage();
  EXPECT_EQ(manager_->Counts().running, 1);
  EXPECT_EQ(manager_->Wait(job.job_id(), In(0.1), Alive).status().code(), absl::StatusCode::kDeadlineExceeded);

  disk_->Fill(false);
  auto done = manager_->Wait(job.job_id(), In(10), Alive);
  ASSERT_TRUE(done.ok()) << done.status();
  EXPECT_EQ(done->state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done->latents().z().values_size(), 16);
  EXPECT_EQ(done->summary().iterations(), 7);
  EXPECT_EQ(manager_->Counts().running, 0);
  EXPECT_EQ(StoredAfterRestart(job.job_id()).state(), v1::JOB_STATE_SUCCEEDED);
}

TEST_F(JobManagerFullDiskTest, AResultRefusedPastStoreRetryEndsTheJobFailedSayingWhy) {
  JobManagerOptions options = Options();
  options.store_retry_s = 0.3;
  Reopen(options);
  const v1::Job job = Submit();
  StartGatedRuns(/*latent_values=*/250000);  // ~1 MB of result
  AwaitState(job.job_id(), v1::JOB_STATE_RUNNING);
  disk_->LeaveFree(64 * 1024);  // Room for a record, not for the result.
  Release();
  auto done = manager_->Wait(job.job_id(), In(10), Alive);
  ASSERT_TRUE(done.ok()) << done.status();
  EXPECT_EQ(done->state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(done->error_code(), static_cast<int32_t>(absl::StatusCode::kResourceExhausted));
  EXPECT_NE(done->error_message().find("refused its result"), std::string::npos) << done->error_message();
  EXPECT_FALSE(done->has_latents());
  auto get = manager_->Get(job.job_id());
  ASSERT_TRUE(get.ok()) << get.status();
  EXPECT_EQ(get->state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(manager_->Result(job.job_id()).status().code(), absl::StatusCode::kFailedPrecondition);
  disk_->Fill(false);
  EXPECT_EQ(StoredAfterRestart(job.job_id()).state(), v1::JOB_STATE_FAILED);
}

TEST_F(JobManagerFullDiskTest, AShutdownWhileTheEndIsRefusedLeavesTheJobToRunAgain) {
  const v1::Job job = RunEndingOnAFullDisk();
  std::this_thread::sleep_for(milliseconds(100));
  manager_->Stop(In(0.2));  // Gives up the write at the deadline.
  disk_->Fill(false);
  const v1::Job stored = StoredAfterRestart(job.job_id());
  EXPECT_EQ(stored.state(), v1::JOB_STATE_RUNNING);  // A run the server did not see end...
  Reopen();
  auto again = manager_->Get(job.job_id());  // ...queued again by the restart, as after a crash.
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->state(), v1::JOB_STATE_QUEUED);
}

}  // namespace
}  // namespace motionprior::server
