// Completion jobs end to end: a real motionprior server on an ephemeral
// loopback port (its real completer over a tiny trained prior), a real SQLite
// job store, the real client library. Point clouds are sampled from the posed
// body of motions the prior decodes.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include "absl/strings/match.h"
#include "client/motionprior_client.h"
#include "core/model/prior_runtime.h"
#include "server/server.h"
#include "tests/server/job_test_support.h"
#include "tests/server/raw_call.h"
#include "tests/support/tiny_prior.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

namespace cl = ::motionprior::client;
using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// The tiny prior, written once for the whole suite.
class CompletionJobsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    auto files = testing::WriteTinyPrior(dir_->path());
    ASSERT_TRUE(files.ok()) << files.status();
    files_ = new testing::TinyPriorFiles(*files);
    auto runtime = model::MotionPriorRuntime::Load({.checkpoint = files_->checkpoint, .body_model = files_->body_model});
    ASSERT_TRUE(runtime.ok()) << runtime.status();
    runtime_ = runtime->release();
  }
  static void TearDownTestSuite() {
    delete runtime_;
    delete files_;
    delete dir_;
  }

  // A server with `completion` (store in this test's folder unless set).
  void StartServer(server::CompletionConfig completion) {
    server::ServerConfig config;
    config.address = "127.0.0.1:0";
    config.checkpoint = files_->checkpoint;
    config.body_model = files_->body_model;
    config.log_level = "warn";
    config.workers = 2;
    config.torch_threads = 1;
    completion.init_encoder = "";  // The tiny prior has none: z_init = 0.
    config.completion = completion;
    auto server = server::MotionPriorServer::Start(config);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = std::move(*server);
    auto runtime = model::MotionPriorRuntime::Load({.checkpoint = files_->checkpoint, .body_model = files_->body_model});
    ASSERT_TRUE(runtime.ok()) << runtime.status();
    server_->SetModel(std::shared_ptr<const model::MotionPriorRuntime>(std::move(*runtime)));
    cl::ClientOptions options;
    options.target = "127.0.0.1:" + std::to_string(server_->port());
    options.own_connection = true;
    auto client = cl::MotionPriorClient::Connect(options);
    ASSERT_TRUE(client.ok()) << client.status();
    client_ = std::move(*client);
  }

  // Limits roomy enough for jobs that run until cancelled.
  static server::CompletionConfig LongJobsConfig() {
    server::CompletionConfig c;
    c.max_iterations = 1000000;
    return c;
  }

  static cl::CompleteRequest Request(const testing::TestCloudOptions& clouds, int64_t iterations,
                                     bool until_max_iterations = false) {
    auto frames = testing::MakeTestClouds(*runtime_, clouds);
    EXPECT_TRUE(frames.ok()) << frames.status();
    cl::CompleteRequest request;
    if (frames.ok()) request.frames = std::move(*frames);
    request.options.max_iterations = iterations;
    if (until_max_iterations) request.options.patience = iterations;  // Never "converged" before the end.
    return request;
  }

  // Submits `request` and waits for it to succeed: the job as accepted (its
  // planned progress) in `*submitted`, as it ended in `*done`. Call it inside
  // ASSERT_NO_FATAL_FAILURE.
  void CompleteAndWait(const cl::CompleteRequest& request, cl::Job* submitted, cl::Job* done) {
    absl::StatusOr<cl::Job> job = client_->Complete(request);
    ASSERT_TRUE(job.ok()) << job.status();
    *submitted = *job;
    absl::StatusOr<cl::Job> ended = client_->WaitJob(job->job_id, {.timeout_s = 120});
    ASSERT_TRUE(ended.ok()) << ended.status();
    ASSERT_EQ(ended->state, cl::JobState::kSucceeded) << ended->error;
    *done = *ended;
  }

  // Blocks until the job reports `state` (and, when running, an iteration).
  cl::Job AwaitState(const std::string& job_id, cl::JobState state, double timeout_s = 60) {
    const Clock::time_point start = Clock::now();
    absl::StatusOr<cl::Job> job;
    while (SecondsSince(start) < timeout_s) {
      job = client_->GetJob(job_id);
      EXPECT_TRUE(job.ok()) << job.status();
      if (!job.ok()) return {};
      if (job->state == state && (state != cl::JobState::kRunning || job->progress.iteration > 0)) return *job;
      if (cl::IsFinal(job->state)) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ADD_FAILURE() << "job " << job_id << " never reached " << cl::JobStateName(state) << "; it is "
                  << cl::JobStateName(job->state) << " " << job->error;
    return {};
  }

  void TearDown() override {
    client_.reset();
    if (server_) server_->Shutdown(0);
    server_.reset();
  }

  static testing::TempDir* dir_;
  static testing::TinyPriorFiles* files_;
  static const model::MotionPriorRuntime* runtime_;
  testing::TempDir test_dir_;
  std::unique_ptr<server::MotionPriorServer> server_;
  std::unique_ptr<cl::MotionPriorClient> client_;
};

testing::TempDir* CompletionJobsTest::dir_ = nullptr;
testing::TinyPriorFiles* CompletionJobsTest::files_ = nullptr;
const model::MotionPriorRuntime* CompletionJobsTest::runtime_ = nullptr;

TEST_F(CompletionJobsTest, SubmitWatchProgressThenResult) {
  server::CompletionConfig config;
  config.store = test_dir_.File("jobs.sqlite");
  StartServer(config);
  cl::CompleteRequest request = Request({.frames = 8, .fps = 10, .start_time_s = 2.0}, 40, true);
  request.name = "walk";
  absl::StatusOr<cl::Job> job = client_->Complete(request);
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->job_id.rfind("job-", 0), 0u) << job->job_id;
  EXPECT_EQ(job->state, cl::JobState::kQueued);
  EXPECT_EQ(job->name, "walk");
  EXPECT_EQ(job->num_frames, 8);
  EXPECT_EQ(job->num_points, 800);
  EXPECT_NEAR(job->duration_s, 0.7, 1e-9);
  // The service's default adds the per-frame start: its full fit follows the
  // facings' on the same progress bar.
  EXPECT_EQ(job->progress.max_iterations, 80);

  std::vector<cl::Job> updates;
  absl::StatusOr<cl::Job> final_job = client_->WatchJob(
      job->job_id,
      [&](const cl::Job& update) {
        updates.push_back(update);
        return true;
      },
      1000.0, {.timeout_s = 120});
  ASSERT_TRUE(final_job.ok()) << final_job.status();
  EXPECT_EQ(final_job->state, cl::JobState::kSucceeded) << final_job->error;
  // Progress came while it ran: increasing iterations with a loss and an ETA.
  // Before the full fits the per-frame start says which of its stages runs.
  int64_t last_iteration = 0, running_updates = 0, per_frame_updates = 0;
  for (const cl::Job& u : updates) {
    if (u.state == cl::JobState::kRunning && u.progress.stage.rfind("per-frame start: ", 0) == 0) {
      ++per_frame_updates;
      EXPECT_EQ(u.progress.iteration, 0) << u.progress.stage;
      EXPECT_EQ(u.progress.fraction, 0.0) << u.progress.stage;
      EXPECT_TRUE(absl::StrContains(u.progress.stage, "heading search ") ||
                  absl::StrContains(u.progress.stage, "fit "))
          << u.progress.stage;
      EXPECT_EQ(last_iteration, 0) << "the per-frame start runs before the full fits";
    }
    if (u.state != cl::JobState::kRunning || u.progress.iteration == 0) continue;
    ++running_updates;
    EXPECT_GT(u.progress.iteration, last_iteration);
    EXPECT_LE(u.progress.iteration, 80);
    EXPECT_GT(u.progress.loss, 0);
    EXPECT_GT(u.progress.chamfer_mm, 0);
    EXPECT_GE(u.progress.eta_s, 0);
    EXPECT_EQ(u.progress.max_iterations, 80);
    EXPECT_NEAR(u.progress.fraction, u.progress.iteration / 80.0, 1e-9);
    last_iteration = u.progress.iteration;
  }
  EXPECT_GE(running_updates, 2);
  EXPECT_GE(per_frame_updates, 1);
  EXPECT_TRUE(cl::IsFinal(updates.back().state));

  const cl::CompletionSummary& s = final_job->summary;
  EXPECT_EQ(s.iterations, 40);  // the chosen fit's
  EXPECT_EQ(s.termination, "max_iterations");
  EXPECT_FALSE(s.used_init_encoder);
  EXPECT_LT(s.final_chamfer_mm, s.initial_chamfer_mm);  // The optimization fitted something.
  EXPECT_EQ(s.starts_tried, 5);  // core's default multi-start (4 facings) and the per-frame start
  EXPECT_GE(s.best_iteration, 0);
  EXPECT_LE(s.best_iteration, 40);
  EXPECT_EQ(final_job->attempts, 1);
  EXPECT_GE(final_job->queue_wait_s, 0);
  EXPECT_GT(final_job->expire_time_s, final_job->end_time_s);
  ASSERT_TRUE(final_job->latents.has_value());
  EXPECT_NEAR(final_job->latents->start_time_s, 2.0, 1e-6);
  EXPECT_NEAR(final_job->latents->duration_s, 0.7, 1e-6);

  // The result at 30 fps, decoded like Decode decodes the same latents.
  absl::StatusOr<cl::JobResult> result = client_->GetJobResult(job->job_id, {.fps = 30, .outputs = {.joints = true}});
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_TRUE(result->decoded.has_value());
  EXPECT_FALSE(result->job.latents.has_value());  // Sent once, in result->latents.
  EXPECT_EQ(result->decoded->motion.timestamps_s.size(), 22u);  // floor(0.7 * 30) + 1
  EXPECT_NEAR(result->decoded->motion.timestamps_s.front(), 2.0, 1e-6);
  EXPECT_EQ(result->decoded->joints_m.shape, (std::vector<int64_t>{22, 22, 3}));
  absl::StatusOr<cl::DecodedMotion> decoded = client_->DecodeAtFps(result->latents, 30, {.joints = true});
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->motion.rotations.values, result->decoded->motion.rotations.values);
  EXPECT_EQ(decoded->joints_m.values, result->decoded->joints_m.values);
  absl::StatusOr<cl::JobResult> at_times =
      client_->GetJobResult(job->job_id, {.timestamps_s = {2.0, 2.05, 2.7}, .outputs = {.bvh = true}});
  ASSERT_TRUE(at_times.ok()) << at_times.status();
  EXPECT_EQ(at_times->decoded->motion.timestamps_s, (std::vector<double>{2.0, 2.05, 2.7}));
  EXPECT_NE(at_times->decoded->bvh.find("HIERARCHY"), std::string::npos);
  absl::StatusOr<cl::JobResult> latents_only = client_->GetJobResult(job->job_id);
  ASSERT_TRUE(latents_only.ok());
  EXPECT_FALSE(latents_only->decoded.has_value());
  EXPECT_EQ(latents_only->latents.z.values, result->latents.z.values);

  absl::StatusOr<cl::CompletionInfo> info = client_->GetCompletionInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->workers, 1);
  EXPECT_EQ(info->init_encoder, "");
  EXPECT_EQ(info->queued + info->running, 0);
  EXPECT_TRUE(info->default_per_frame_start);
}

TEST_F(CompletionJobsTest, StartAndChamferOptionsReachTheCompleter) {
  StartServer({});
  cl::CompleteRequest request = Request({.frames = 6, .fps = 10}, 10, true);
  request.options.starts = 1;
  request.options.chamfer_vertices = 0;  // every vertex
  request.options.per_frame_start = false;  // the facings' start alone
  cl::Job job, done;
  ASSERT_NO_FATAL_FAILURE(CompleteAndWait(request, &job, &done));
  EXPECT_EQ(done.summary.starts_tried, 1);  // no multi-start
  EXPECT_EQ(done.summary.iterations, 10);
  request.options.starts = 2;
  request.options.chamfer_vertices.reset();
  ASSERT_NO_FATAL_FAILURE(CompleteAndWait(request, &job, &done));
  EXPECT_EQ(done.summary.starts_tried, 2);
  request.options.per_frame_start = true;  // one more start: the per-frame fit's encoding
  ASSERT_NO_FATAL_FAILURE(CompleteAndWait(request, &job, &done));
  EXPECT_EQ(done.summary.starts_tried, 3);
  request.options.finalists = 2;  // both facings' starts get a full fit, beside the per-frame start's
  ASSERT_NO_FATAL_FAILURE(CompleteAndWait(request, &job, &done));
  EXPECT_EQ(job.progress.max_iterations, 30);
  EXPECT_EQ(done.summary.starts_tried, 3);
}

TEST_F(CompletionJobsTest, TheConfigDecidesWhatAnUnsetPerFrameStartMeans) {
  server::CompletionConfig config;
  config.default_per_frame_start = false;
  StartServer(config);
  absl::StatusOr<cl::CompletionInfo> info = client_->GetCompletionInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_FALSE(info->default_per_frame_start);
  cl::CompleteRequest request = Request({.frames = 6, .fps = 10}, 10, true);
  request.options.starts = 2;
  cl::Job job, done;
  ASSERT_NO_FATAL_FAILURE(CompleteAndWait(request, &job, &done));
  EXPECT_EQ(job.progress.max_iterations, 10);  // one full fit
  EXPECT_EQ(done.summary.starts_tried, 2);
  request.options.per_frame_start = true;  // the request's word wins over the default
  ASSERT_NO_FATAL_FAILURE(CompleteAndWait(request, &job, &done));
  EXPECT_EQ(job.progress.max_iterations, 20);
  EXPECT_EQ(done.summary.starts_tried, 3);
}

// Segment repair over the wire: the server's default unless the job says,
// counted in the job's progress, reported in its summary.
TEST_F(CompletionJobsTest, SegmentRepairsFollowTheRequestOrTheServersDefault) {
  StartServer({});
  absl::StatusOr<cl::CompletionInfo> info = client_->GetCompletionInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->default_repair_passes, 1);
  // 3 s at 5 fps: room for a 1 s stretch and its margins.
  cl::CompleteRequest request = Request({.frames = 16, .fps = 5, .points_per_frame = 100}, 10, true);
  request.options.starts = 1;
  request.options.per_frame_start = false;
  cl::Job job, done;
  ASSERT_NO_FATAL_FAILURE(CompleteAndWait(request, &job, &done));
  EXPECT_EQ(job.progress.max_iterations, 10 + (10 + 10));  // the fit, then the stretch's fit and a refit
  EXPECT_EQ(done.summary.repairs_tried, 1);
  EXPECT_LE(done.summary.repairs_kept, 1);
  EXPECT_EQ(done.summary.starts_tried, 1);
  request.options.repair_passes = 0;  // the request's word wins over the default
  ASSERT_NO_FATAL_FAILURE(CompleteAndWait(request, &job, &done));
  EXPECT_EQ(job.progress.max_iterations, 10);
  EXPECT_EQ(done.summary.repairs_tried, 0);
}

TEST_F(CompletionJobsTest, CancelARunningJobEndsItWithinTwoSeconds) {
  StartServer(LongJobsConfig());
  absl::StatusOr<cl::Job> job = client_->Complete(Request({.frames = 10, .points_per_frame = 300}, 1000000, true));
  ASSERT_TRUE(job.ok()) << job.status();
  const cl::Job running = AwaitState(job->job_id, cl::JobState::kRunning);
  ASSERT_EQ(running.state, cl::JobState::kRunning);
  const Clock::time_point start = Clock::now();
  absl::StatusOr<cl::Job> cancelled = client_->CancelJob(job->job_id);
  ASSERT_TRUE(cancelled.ok()) << cancelled.status();
  EXPECT_TRUE(cancelled->cancel_requested);
  absl::StatusOr<cl::Job> ended = client_->WaitJob(job->job_id, {.timeout_s = 10});
  ASSERT_TRUE(ended.ok()) << ended.status();
  const double seconds = SecondsSince(start);
  EXPECT_EQ(ended->state, cl::JobState::kCancelled);
  EXPECT_EQ(ended->error.code(), absl::StatusCode::kCancelled);
  EXPECT_LT(seconds, 2.0);
  EXPECT_GT(ended->progress.iteration, 0);
  absl::StatusOr<cl::JobResult> result = client_->GetJobResult(job->job_id);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kFailedPrecondition) << result.status();
  // Cancelling a finished job changes nothing.
  absl::StatusOr<cl::Job> again = client_->CancelJob(job->job_id);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->state, cl::JobState::kCancelled);
}

TEST_F(CompletionJobsTest, WaitWithAShortDeadlineExceedsItWhileTheJobKeepsRunning) {
  StartServer(LongJobsConfig());
  absl::StatusOr<cl::Job> job = client_->Complete(Request({.frames = 10, .points_per_frame = 300}, 1000000, true));
  ASSERT_TRUE(job.ok()) << job.status();
  const int64_t before = AwaitState(job->job_id, cl::JobState::kRunning).progress.iteration;
  const Clock::time_point start = Clock::now();
  absl::StatusOr<cl::Job> waited = client_->WaitJob(job->job_id, {.timeout_s = 0.3});
  const double seconds = SecondsSince(start);
  EXPECT_EQ(waited.status().code(), absl::StatusCode::kDeadlineExceeded) << waited.status();
  EXPECT_GE(seconds, 0.25);
  EXPECT_LT(seconds, 2.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  absl::StatusOr<cl::Job> still = client_->GetJob(job->job_id);
  ASSERT_TRUE(still.ok());
  EXPECT_EQ(still->state, cl::JobState::kRunning);
  EXPECT_GT(still->progress.iteration, before);  // It kept going.
  // A watch with a short deadline ends the same way.
  absl::StatusOr<cl::Job> watched = client_->WatchJob(
      job->job_id, [](const cl::Job&) { return true; }, 0, {.timeout_s = 0.3});
  EXPECT_EQ(watched.status().code(), absl::StatusCode::kDeadlineExceeded) << watched.status();
  // At 1e-12 updates per second (the interval overflowed the clock, and every
  // progress update went out at once: 212 in 3 s) it sends the running state
  // and then nothing more until the deadline.
  int slow_updates = 0;
  absl::StatusOr<cl::Job> slow = client_->WatchJob(
      job->job_id,
      [&](const cl::Job&) {
        ++slow_updates;
        return true;
      },
      1e-12, {.timeout_s = 1.0});
  EXPECT_EQ(slow.status().code(), absl::StatusCode::kDeadlineExceeded) << slow.status();
  EXPECT_EQ(slow_updates, 1);
  ASSERT_TRUE(client_->CancelJob(job->job_id).ok());
}

TEST_F(CompletionJobsTest, ListFiltersByStateAndPages) {
  StartServer(LongJobsConfig());
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i) {
    cl::CompleteRequest request = Request({.frames = 4, .points_per_frame = 50, .seed = uint64_t(i)}, 1000000, true);
    request.name = "job" + std::to_string(i);
    absl::StatusOr<cl::Job> job = client_->Complete(request);
    ASSERT_TRUE(job.ok()) << job.status();
    ids.push_back(job->job_id);
    if (i == 0) AwaitState(ids[0], cl::JobState::kRunning);  // The one worker is busy from now on.
  }
  ASSERT_TRUE(client_->CancelJob(ids[2]).ok());  // queued -> CANCELLED at once
  absl::StatusOr<cl::Job> two = client_->GetJob(ids[2]);
  ASSERT_TRUE(two.ok());
  EXPECT_EQ(two->state, cl::JobState::kCancelled);

  auto list_ids = [&](const cl::ListJobsRequest& request) {
    std::vector<std::string> out;
    absl::StatusOr<cl::JobList> page = client_->ListJobs(request);
    EXPECT_TRUE(page.ok()) << page.status();
    if (page.ok()) {
      for (const cl::Job& j : page->jobs) {
        out.push_back(j.job_id);
        EXPECT_FALSE(j.latents.has_value());
      }
    }
    return out;
  };
  EXPECT_EQ(list_ids({.states = {cl::JobState::kQueued}}), (std::vector<std::string>{ids[4], ids[3], ids[1]}));
  EXPECT_EQ(list_ids({.states = {cl::JobState::kRunning}}), (std::vector<std::string>{ids[0]}));
  EXPECT_EQ(list_ids({.states = {cl::JobState::kCancelled, cl::JobState::kRunning}}),
            (std::vector<std::string>{ids[2], ids[0]}));
  EXPECT_TRUE(list_ids({.states = {cl::JobState::kSucceeded}}).empty());

  // Pages of 2 cover every job once, newest first.
  std::vector<std::string> paged;
  cl::ListJobsRequest request{.page_size = 2};
  int pages = 0;
  while (true) {
    absl::StatusOr<cl::JobList> page = client_->ListJobs(request);
    ASSERT_TRUE(page.ok()) << page.status();
    ++pages;
    EXPECT_LE(page->jobs.size(), 2u);
    for (const cl::Job& j : page->jobs) paged.push_back(j.job_id);
    if (page->next_page_token.empty()) break;
    request.page_token = page->next_page_token;
  }
  EXPECT_EQ(pages, 3);
  EXPECT_EQ(paged, (std::vector<std::string>{ids[4], ids[3], ids[2], ids[1], ids[0]}));
  // The running job's live progress shows in the list.
  absl::StatusOr<cl::JobList> running = client_->ListJobs({.states = {cl::JobState::kRunning}});
  ASSERT_TRUE(running.ok());
  EXPECT_GT(running->jobs.at(0).progress.iteration, 0);

  EXPECT_EQ(client_->ListJobs({.page_token = "garbage"}).status().code(), absl::StatusCode::kInvalidArgument);
  absl::StatusOr<cl::JobList> huge = client_->ListJobs({.page_size = 5000});
  EXPECT_EQ(huge.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(huge.status().message().find("page_size"), absl::string_view::npos);
  for (const std::string& id : ids) ASSERT_TRUE(client_->CancelJob(id).ok());
}

TEST_F(CompletionJobsTest, AFullQueueAnswersResourceExhausted) {
  server::CompletionConfig config = LongJobsConfig();
  config.queue_capacity = 2;
  StartServer(config);
  const cl::CompleteRequest request = Request({.frames = 4, .points_per_frame = 50}, 1000000, true);
  absl::StatusOr<cl::Job> first = client_->Complete(request);
  ASSERT_TRUE(first.ok()) << first.status();
  AwaitState(first->job_id, cl::JobState::kRunning);
  std::vector<std::string> ids = {first->job_id};
  for (int i = 0; i < 2; ++i) {
    absl::StatusOr<cl::Job> queued = client_->Complete(request);
    ASSERT_TRUE(queued.ok()) << queued.status();
    ids.push_back(queued->job_id);
  }
  absl::StatusOr<cl::Job> refused = client_->Complete(request);
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kResourceExhausted) << refused.status();
  EXPECT_NE(refused.status().message().find("queue is full"), absl::string_view::npos) << refused.status();
  // A slot frees when a queued job is cancelled.
  ASSERT_TRUE(client_->CancelJob(ids[2]).ok());
  absl::StatusOr<cl::Job> accepted = client_->Complete(request);
  ASSERT_TRUE(accepted.ok()) << accepted.status();
  ids.push_back(accepted->job_id);
  // Encode / Decode still answer while the queue is full.
  absl::StatusOr<cl::SampleResult> sample = client_->Sample({.count = 1, .duration_s = 1, .decode_fps = 30});
  EXPECT_TRUE(sample.ok()) << sample.status();
  for (const std::string& id : ids) ASSERT_TRUE(client_->CancelJob(id).ok());
}

TEST_F(CompletionJobsTest, BadInputIsInvalidArgumentNamingTheField) {
  StartServer({});
  const cl::CompleteRequest good = Request({.frames = 4, .points_per_frame = 20}, 5);
  auto expect = [&](const cl::CompleteRequest& request, absl::StatusCode code, const std::string& fragment) {
    absl::StatusOr<cl::Job> job = client_->Complete(request);
    EXPECT_EQ(job.status().code(), code) << job.status() << " (expected " << fragment << ")";
    EXPECT_NE(job.status().message().find(fragment), absl::string_view::npos) << job.status();
  };
  cl::CompleteRequest r = good;
  r.frames.clear();
  expect(r, absl::StatusCode::kInvalidArgument, "frames: completion needs at least 2 frames");
  r = good;
  r.frames.resize(1);
  expect(r, absl::StatusCode::kInvalidArgument, "got 1");
  r = good;
  r.frames[1].points_m.clear();
  expect(r, absl::StatusCode::kInvalidArgument, "frames[1].points_m: empty point cloud");
  r = good;
  r.frames[2].points_m[7] = NAN;
  expect(r, absl::StatusCode::kInvalidArgument, "frames[2].points_m.values[7]: NaN (point 2, y)");
  r = good;
  r.frames[0].points_m[0] = INFINITY;
  expect(r, absl::StatusCode::kInvalidArgument, "frames[0].points_m.values[0]: infinite");
  r = good;
  std::swap(r.frames[1].timestamp_s, r.frames[2].timestamp_s);
  expect(r, absl::StatusCode::kInvalidArgument, "frames[2].timestamp_s: 0.1 s is not after frames[1].timestamp_s");
  r = good;
  r.frames[3].timestamp_s = r.frames[2].timestamp_s;
  expect(r, absl::StatusCode::kInvalidArgument, "frames[3].timestamp_s");
  r = good;
  r.frames[1].timestamp_s = NAN;
  expect(r, absl::StatusCode::kInvalidArgument, "frames[1].timestamp_s: not a finite number");
  r = good;
  r.frames[0].points_m.assign(3 * 20001, 0.5f);  // completion.max_points_per_frame = 20000
  expect(r, absl::StatusCode::kResourceExhausted, "frames[0].points_m: 20001 points exceed the limit of 20000");
  r = good;
  r.frames[3].timestamp_s = 100;  // completion.max_duration_s = 60
  expect(r, absl::StatusCode::kResourceExhausted, "frames[3].timestamp_s: the frames span 100 s");
  r = good;
  r.options.repair_passes = 4;
  expect(r, absl::StatusCode::kInvalidArgument, "options.repair_passes: must be in 0..3");
  r = good;
  r.options.max_iterations = 5000;  // completion.max_iterations = 2000
  expect(r, absl::StatusCode::kResourceExhausted, "options.max_iterations: 5000 exceeds the limit of 2000");
  r = good;
  r.options.learning_rate = -1;
  expect(r, absl::StatusCode::kInvalidArgument, "options.learning_rate");
  r = good;
  r.options.prior_weight = -0.5;
  expect(r, absl::StatusCode::kInvalidArgument, "options.prior_weight: must be >= 0");
  r = good;
  r.options.starts = 9;
  expect(r, absl::StatusCode::kInvalidArgument, "options.starts: must be in 1..8");
  r = good;
  r.options.chamfer_vertices = -1;
  expect(r, absl::StatusCode::kInvalidArgument, "options.chamfer_vertices: must be >= 0");
  r = good;
  r.options.finalists = 9;
  expect(r, absl::StatusCode::kInvalidArgument, "options.finalists: must be in 1..8");

  // The same checks on the stream, naming the frame's index in the whole upload.
  auto uploader = client_->StartUpload({}, {.chunk_frames = 2});
  ASSERT_TRUE(uploader.ok()) << uploader.status();
  absl::Status written;
  for (int f = 0; f < 8 && written.ok(); ++f) {
    cl::PointCloudFrame frame = good.frames[f % 4];
    frame.timestamp_s = 0.1 * f;
    if (f == 5) frame.points_m[4] = NAN;
    written = (*uploader)->Write(frame);
  }
  absl::Status upload_status = written.ok() ? (*uploader)->Finish().status() : written;
  EXPECT_EQ(upload_status.code(), absl::StatusCode::kInvalidArgument) << upload_status;
  EXPECT_NE(upload_status.message().find("frames[5].points_m.values[4]: NaN"), absl::string_view::npos)
      << upload_status;

  EXPECT_EQ(client_->GetJob("").status().code(), absl::StatusCode::kInvalidArgument);
  absl::StatusOr<cl::Job> unknown = client_->GetJob("job-0000000000000000");
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(unknown.status().message().find("job_id"), absl::string_view::npos);
  EXPECT_EQ(client_->WaitJob("nope").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(client_->CancelJob("nope").status().code(), absl::StatusCode::kNotFound);
  // A 32 MB id (issue 18) is NOT_FOUND with a short message — it used to come
  // back whole and the client refused the oversized status — and an id with a
  // newline is echoed escaped, so it cannot forge a log line.
  absl::StatusOr<cl::Job> huge = client_->GetJob(std::string(32 << 20, 'j'));
  EXPECT_EQ(huge.status().code(), absl::StatusCode::kNotFound) << huge.status().ToString().substr(0, 200);
  EXPECT_LT(huge.status().message().size(), 256u);
  absl::StatusOr<cl::Job> forged = client_->GetJob("job-1\nrpc id=1 method=Encode status=OK");
  EXPECT_EQ(forged.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(forged.status().message().find('\n'), absl::string_view::npos) << forged.status();
  EXPECT_NE(forged.status().message().find("job-1\\x0arpc"), absl::string_view::npos) << forged.status();
  absl::StatusOr<cl::JobList> all = client_->ListJobs();
  ASSERT_TRUE(all.ok());
  EXPECT_TRUE(all->jobs.empty());  // Nothing bad was ever stored.
  // And the server still completes a good job.
  absl::StatusOr<cl::Job> job = client_->Complete(good);
  ASSERT_TRUE(job.ok()) << job.status();
  absl::StatusOr<cl::Job> done = client_->WaitJob(job->job_id, {.timeout_s = 60});
  ASSERT_TRUE(done.ok()) << done.status();
  EXPECT_EQ(done->state, cl::JobState::kSucceeded) << done->error;
}

TEST_F(CompletionJobsTest, FramesStreamInChunksAndRequestIdsDeduplicate) {
  server::CompletionConfig config;
  config.store = test_dir_.File("jobs.sqlite");
  StartServer(config);
  const cl::CompleteRequest request = Request({.frames = 20, .fps = 10, .points_per_frame = 200}, 5);
  // A capture pipeline: open the stream, push frames one by one, close it.
  auto uploader =
      client_->StartUpload({.options = request.options, .name = "live", .request_id = "capture-1"}, {.chunk_frames = 3});
  ASSERT_TRUE(uploader.ok()) << uploader.status();
  for (const cl::PointCloudFrame& frame : request.frames) ASSERT_TRUE((*uploader)->Write(frame).ok());
  EXPECT_EQ((*uploader)->frames_written(), 20);
  absl::StatusOr<cl::Job> streamed = (*uploader)->Finish();
  ASSERT_TRUE(streamed.ok()) << streamed.status();
  EXPECT_EQ(streamed->num_frames, 20);
  EXPECT_EQ(streamed->num_points, 4000);
  EXPECT_EQ(streamed->name, "live");
  // As for Complete: the facing's and the per-frame start's fits, then the
  // default segment repair (the 1.9 s allow one): its stretch's two fits and a refit.
  EXPECT_EQ(streamed->progress.max_iterations, 10 + 15);
  // The same request id again (a retry) returns the same job.
  cl::CompleteRequest retry = request;
  retry.request_id = "capture-1";
  absl::StatusOr<cl::Job> again = client_->Complete(retry);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->job_id, streamed->job_id);

  // Complete streams by itself when the input is larger than one chunk.
  absl::StatusOr<cl::Job> big = client_->Complete(request, {}, {.chunk_frames = 100, .chunk_bytes = 8000});
  ASSERT_TRUE(big.ok()) << big.status();
  EXPECT_NE(big->job_id, streamed->job_id);
  EXPECT_EQ(big->num_points, 4000);

  // An abandoned upload creates no job.
  {
    auto abandoned = client_->StartUpload({}, {.chunk_frames = 1});
    ASSERT_TRUE(abandoned.ok());
    ASSERT_TRUE((*abandoned)->Write(request.frames[0]).ok());
  }
  for (const std::string& id : {streamed->job_id, big->job_id}) {
    absl::StatusOr<cl::Job> done = client_->WaitJob(id, {.timeout_s = 60});
    ASSERT_TRUE(done.ok()) << done.status();
    EXPECT_EQ(done->state, cl::JobState::kSucceeded) << done->error;
  }
  // Both got the same input, so the same answer.
  absl::StatusOr<cl::JobResult> a = client_->GetJobResult(streamed->job_id);
  absl::StatusOr<cl::JobResult> b = client_->GetJobResult(big->job_id);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->latents.z.values, b->latents.z.values);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  absl::StatusOr<cl::JobList> all = client_->ListJobs();
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(all->jobs.size(), 2u);
}

// gRPC ends a client stream at a message it cannot parse as if the client had
// closed it: only the `last` mark tells a whole upload from a truncated one.
TEST_F(CompletionJobsTest, AnUploadWithoutItsLastMessageCreatesNoJob) {
  server::CompletionConfig config;
  config.store = test_dir_.File("jobs.sqlite");
  StartServer(config);
  const cl::CompleteRequest clouds = Request({.frames = 6, .fps = 10, .points_per_frame = 50}, 5);
  auto message = [&clouds](int first, int count, bool with_request, bool last) {
    v1::UploadPointCloudsRequest m;
    if (with_request) m.mutable_request()->mutable_options()->set_max_iterations(5);
    for (int f = first; f < first + count; ++f) {
      v1::PointCloudFrame* frame = m.add_frames();
      frame->set_timestamp_s(clouds.frames[f].timestamp_s);
      frame->mutable_points_m()->add_shape(static_cast<int64_t>(clouds.frames[f].points_m.size() / 3));
      frame->mutable_points_m()->add_shape(3);
      for (float v : clouds.frames[f].points_m) frame->mutable_points_m()->add_values(v);
    }
    m.set_last(last);
    return m.SerializeAsString();
  };
  const std::string method = "/motionprior.v1.MotionCompletion/UploadPointClouds";
  const std::string unparsable = "\x12\x7f\x01";  // frames: 127 bytes announced, 1 there.
  const int port = server_->port();

  const grpc::Status unmarked = testing::RawCall(port, method, {message(0, 3, true, false), message(3, 3, false, false)});
  EXPECT_EQ(unmarked.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(unmarked.error_message().find("after 2 messages (6 frames) without one marked last"), std::string::npos)
      << unmarked.error_message();
  const grpc::Status truncated =
      testing::RawCall(port, method, {message(0, 3, true, false), unparsable, message(3, 3, false, true)});
  EXPECT_EQ(truncated.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << truncated.error_message();
  EXPECT_NE(truncated.error_message().find("could not be parsed"), std::string::npos) << truncated.error_message();
  const grpc::Status after_last = testing::RawCall(port, method, {message(0, 3, true, true), message(3, 3, false, true)});
  EXPECT_EQ(after_last.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(after_last.error_message().find("message 1 follows the one marked last"), std::string::npos)
      << after_last.error_message();
  absl::StatusOr<cl::JobList> none = client_->ListJobs();
  ASSERT_TRUE(none.ok()) << none.status();
  EXPECT_TRUE(none->jobs.empty());

  // Marked, the same stream is a job of all six frames.
  std::vector<std::string> responses;
  const grpc::Status whole =
      testing::RawCall(port, method, {message(0, 3, true, false), message(3, 3, false, true)}, &responses);
  ASSERT_TRUE(whole.ok()) << whole.error_message();
  ASSERT_EQ(responses.size(), 1u);
  v1::Job job;
  ASSERT_TRUE(job.ParseFromString(responses[0]));
  EXPECT_EQ(job.num_frames(), 6);
}

TEST_F(CompletionJobsTest, ShutdownKeepsJobsAndARestartRunsThem) {
  server::CompletionConfig config = LongJobsConfig();
  config.store = test_dir_.File("jobs.sqlite");
  StartServer(config);
  absl::StatusOr<cl::Job> done = client_->Complete(Request({.frames = 4, .points_per_frame = 50}, 5));
  ASSERT_TRUE(done.ok());
  ASSERT_EQ(client_->WaitJob(done->job_id, {.timeout_s = 60})->state, cl::JobState::kSucceeded);
  absl::StatusOr<cl::Job> running = client_->Complete(Request({.frames = 4, .points_per_frame = 50}, 400, true));
  absl::StatusOr<cl::Job> queued = client_->Complete(Request({.frames = 4, .points_per_frame = 50}, 5));
  ASSERT_TRUE(running.ok() && queued.ok());
  AwaitState(running->job_id, cl::JobState::kRunning);
  // A waiter is released by the shutdown, not left hanging.
  std::atomic<bool> waiter_done{false};
  absl::Status waiter_status;
  std::thread waiter([&] {
    waiter_status = client_->WaitJob(running->job_id, {.timeout_s = 30}).status();
    waiter_done = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  server_->Shutdown(0);
  waiter.join();
  EXPECT_EQ(waiter_status.code(), absl::StatusCode::kUnavailable) << waiter_status;
  client_.reset();
  server_.reset();

  StartServer(config);  // Same store.
  absl::StatusOr<cl::JobList> all = client_->ListJobs();
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->jobs.size(), 3u);
  for (const std::string& id : {running->job_id, queued->job_id}) {
    absl::StatusOr<cl::Job> job = client_->WaitJob(id, {.timeout_s = 120});
    ASSERT_TRUE(job.ok()) << job.status();
    EXPECT_EQ(job->state, cl::JobState::kSucceeded) << job->error;
    EXPECT_EQ(job->attempts, 1);  // An interrupted graceful run does not count.
  }
  absl::StatusOr<cl::JobResult> old = client_->GetJobResult(done->job_id);
  EXPECT_TRUE(old.ok()) << old.status();
}

TEST_F(CompletionJobsTest, FinishedJobsExpireAfterTheRetention) {
  server::CompletionConfig config;
  config.retention_s = 0.5;
  StartServer(config);
  absl::StatusOr<cl::Job> job = client_->Complete(Request({.frames = 4, .points_per_frame = 50}, 3));
  ASSERT_TRUE(job.ok()) << job.status();
  absl::StatusOr<cl::Job> done = client_->WaitJob(job->job_id, {.timeout_s = 60});
  ASSERT_TRUE(done.ok());
  EXPECT_NEAR(done->expire_time_s - done->end_time_s, 0.5, 1e-6);
  EXPECT_TRUE(client_->GetJobResult(job->job_id).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  absl::StatusOr<cl::Job> gone = client_->GetJob(job->job_id);
  EXPECT_EQ(gone.status().code(), absl::StatusCode::kNotFound) << gone.status();
  EXPECT_TRUE(client_->ListJobs()->jobs.empty());
}

}  // namespace
}  // namespace motionprior
