#include "server/job_manager.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cinttypes>
#include <random>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/strip.h"
#include "core/util/status_macros.h"
#include "server/safe_text.h"

namespace motionprior::server {

struct JobRun::Entry {
  v1::Job job;           // Guarded by the manager's mutex.
  uint64_t version = 0;  // Bumped on every change; guarded by the manager's mutex.
  std::atomic<bool> cancel{false};
};

namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

bool IsFinal(v1::JobState state) {
  return state == v1::JOB_STATE_SUCCEEDED || state == v1::JOB_STATE_FAILED || state == v1::JOB_STATE_CANCELLED;
}

// "QUEUED", "RUNNING", ... for logs and messages.
std::string StateName(v1::JobState state) {
  return std::string(absl::StripPrefix(v1::JobState_Name(state), "JOB_STATE_"));
}

void Requeue(v1::Job* job, const std::string& stage) {
  job->set_state(v1::JOB_STATE_QUEUED);
  job->set_start_time_s(0);
  v1::JobProgress* progress = job->mutable_progress();
  const int64_t max_iterations = progress->max_iterations();
  progress->Clear();
  progress->set_max_iterations(max_iterations);
  progress->set_stage(stage);
}

void End(v1::Job* job, v1::JobState state, const absl::Status& status) {
  job->set_state(state);
  job->set_end_time_s(Now());
  job->mutable_progress()->set_stage("finished");
  if (!status.ok()) {
    job->set_error_code(static_cast<int32_t>(status.code()));
    job->set_error_message(std::string(status.message()));
  }
}

// Sleeps until `deadline` or `poll` from now, whichever is first, waking on
// `cv`. IsCancelled() of a call has no wait handle, hence the polling.
template <typename Lock>
void WaitAWhile(std::condition_variable& cv, Lock& lock, Deadline deadline,
                std::chrono::milliseconds poll = std::chrono::milliseconds(50)) {
  cv.wait_until(lock, std::min(deadline, std::chrono::system_clock::now() + poll));
}

}  // namespace

JobRun::JobRun(JobManager* manager, std::shared_ptr<Entry> entry) : manager_(manager), entry_(std::move(entry)) {}

void JobRun::ReportProgress(const v1::JobProgress& progress) { manager_->Progress(entry_.get(), progress); }

bool JobRun::cancelled() const { return entry_->cancel.load() || manager_->interrupting_.load(); }

JobManager::JobManager(JobStore* store, const JobManagerOptions& options) : store_(store), options_(options) {}

JobManager::~JobManager() { Stop(std::chrono::system_clock::now()); }

absl::StatusOr<std::unique_ptr<JobManager>> JobManager::Open(JobStore* store, const JobManagerOptions& options) {
  if (options.workers < 1 || options.queue_capacity < 1 || options.max_attempts < 1 || !(options.retention_s > 0)) {
    return absl::InvalidArgumentError("job manager: workers, queue_capacity, max_attempts and retention_s must be > 0");
  }
  std::unique_ptr<JobManager> manager(new JobManager(store, options));
  MP_RETURN_IF_ERROR(manager->Resume());
  return manager;
}

absl::Status JobManager::Resume() {
  MP_ASSIGN_OR_RETURN(int64_t expired, store_->DeleteFinishedBefore(Now() - options_.retention_s));
  MP_ASSIGN_OR_RETURN(std::vector<v1::Job> unfinished, store_->Unfinished());
  int requeued = 0, failed = 0, cancelled = 0;
  std::lock_guard<std::mutex> lock(mutex_);
  for (v1::Job& job : unfinished) {
    if (job.state() == v1::JOB_STATE_RUNNING) {
      if (job.cancel_requested()) {
        End(&job, v1::JOB_STATE_CANCELLED, absl::CancelledError("cancelled; the server stopped before the run ended"));
        ++cancelled;
      } else if (job.attempts() >= options_.max_attempts) {
        End(&job, v1::JOB_STATE_FAILED,
            absl::AbortedError(absl::StrCat("the server stopped during each of the job's ", job.attempts(),
                                            " runs (completion.max_attempts = ", options_.max_attempts, ")")));
        ++failed;
      } else {
        Requeue(&job, absl::StrCat("queued (again: the server stopped during run ", job.attempts(), ")"));
        ++requeued;
      }
      MP_RETURN_IF_ERROR(store_->Update(job));
      spdlog::info("job id={} was RUNNING when the server stopped: now {}", job.job_id(), StateName(job.state()));
    }
    if (job.state() != v1::JOB_STATE_QUEUED) continue;
    auto entry = std::make_shared<Entry>();
    entry->job = job;
    queue_.push_back(job.job_id());
    active_.emplace(job.job_id(), std::move(entry));
  }
  MP_ASSIGN_OR_RETURN(int64_t total, store_->Count());
  spdlog::info("job store {}: {} jobs, {} to run ({} interrupted runs re-queued), {} failed and {} cancelled after "
               "interrupted runs, {} expired jobs deleted",
               store_->path(), total, queue_.size(), requeued, failed, cancelled, expired);
  return absl::OkStatus();
}

void JobManager::Start(JobRunner runner) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (started_ || stopping_) return;
  started_ = true;
  runner_ = std::move(runner);
  for (int i = 0; i < options_.workers; ++i) threads_.emplace_back([this] { WorkerLoop(); });
  threads_.emplace_back([this] { JanitorLoop(); });
  work_.notify_all();
}

void JobManager::Stop(Deadline deadline) {
  std::vector<std::thread> threads;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (stopping_) return;
    stopping_ = true;
    work_.notify_all();
    janitor_.notify_all();
    changed_.notify_all();
    if (running_ > 0) spdlog::info("stopping: waiting for {} running job(s) to finish", running_);
    changed_.wait_until(lock, deadline, [this] { return running_ == 0; });
    if (running_ > 0) {
      spdlog::info("stopping: interrupting {} running job(s); they run again after the restart", running_);
    }
    interrupting_ = true;
    threads.swap(threads_);
  }
  work_.notify_all();
  for (std::thread& t : threads) t.join();
}

std::string JobManager::NewJobId() {
  // Random ids: not guessable from one another, unique across restarts.
  thread_local std::mt19937_64 random(std::random_device{}() ^ static_cast<uint64_t>(Now() * 1e6));
  return absl::StrFormat("job-%016" PRIx64, random() ^ ++id_counter_);
}

absl::StatusOr<v1::Job> JobManager::Submit(const v1::CompleteRequest& request, const JobInputSummary& summary) {
  const std::string& request_id = request.request_id();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return absl::UnavailableError("the server is shutting down; submit the job again after the restart");
    for (const auto& [id, entry] : active_) {
      if (!request_id.empty() && entry->job.request_id() == request_id) return entry->job;
    }
    if (static_cast<int>(queue_.size()) + reserved_ >= options_.queue_capacity) {
      return absl::ResourceExhaustedError(absl::StrCat("the completion queue is full (", options_.queue_capacity,
                                                       " jobs waiting: completion.queue_capacity); retry later"));
    }
    ++reserved_;
  }
  // The input goes to disk outside the lock (it may be tens of MB); the queue
  // slot stays reserved meanwhile.
  auto release = [this] {
    std::lock_guard<std::mutex> lock(mutex_);
    --reserved_;
  };
  if (!request_id.empty()) {
    absl::StatusOr<std::optional<v1::Job>> known = store_->FindByRequestId(request_id);
    if (!known.ok() || known->has_value()) {
      release();
      if (!known.ok()) return known.status();
      return FromStore((*known)->job_id(), /*with_latents=*/true);
    }
  }
  auto entry = std::make_shared<Entry>();
  v1::Job& job = entry->job;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job.set_job_id(NewJobId());
  }
  job.set_state(v1::JOB_STATE_QUEUED);
  job.set_name(request.name());
  job.set_request_id(request_id);
  job.set_create_time_s(Now());
  job.set_num_frames(summary.num_frames);
  job.set_num_points(summary.num_points);
  job.set_duration_s(summary.duration_s);
  job.mutable_progress()->set_stage("queued");
  job.mutable_progress()->set_max_iterations(summary.max_iterations);
  absl::Status stored = store_->Insert(job, request);
  if (absl::IsAlreadyExists(stored) && !request_id.empty()) {  // The same request_id raced us.
    release();
    MP_ASSIGN_OR_RETURN(std::optional<v1::Job> known, store_->FindByRequestId(request_id));
    if (known.has_value()) return FromStore(known->job_id(), /*with_latents=*/true);
  }
  if (!stored.ok()) {
    release();
    return stored;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  --reserved_;
  const v1::Job copy = job;
  queue_.push_back(job.job_id());
  active_.emplace(job.job_id(), std::move(entry));
  spdlog::info("job id={} queued: {} frames, {} points, {:.2f} s{}{}", copy.job_id(), copy.num_frames(),
               copy.num_points(), copy.duration_s(), copy.name().empty() ? "" : ", name=", SafeText(copy.name()));
  work_.notify_one();
  changed_.notify_all();
  return copy;
}

void JobManager::WorkerLoop() {
  // Completion yields the cores to Encode / Decode request threads: Linux
  // niceness is per thread, and threads this one starts inherit it.
  if (options_.nice > 0 && setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), options_.nice) != 0) {
    spdlog::warn("completion worker: cannot set niceness {}", options_.nice);
  }
  while (true) {
    std::string job_id;
    std::shared_ptr<Entry> entry;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      work_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job_id = queue_.front();
      queue_.pop_front();
      entry = active_.at(job_id);
      v1::Job& job = entry->job;
      job.set_state(v1::JOB_STATE_RUNNING);
      job.set_attempts(job.attempts() + 1);
      job.set_start_time_s(Now());
      job.set_queue_wait_s(job.start_time_s() - job.create_time_s());
      job.mutable_progress()->set_stage("initializing");
      ++entry->version;
      ++running_;
      if (absl::Status s = store_->Update(job); !s.ok()) spdlog::error("job id={}: {}", job_id, s.ToString());
      changed_.notify_all();
    }
    RunOne(job_id, std::move(entry));
  }
}

void JobManager::RunOne(const std::string& job_id, std::shared_ptr<Entry> entry) {
  absl::StatusOr<JobOutput> output = [&]() -> absl::StatusOr<JobOutput> {
    MP_ASSIGN_OR_RETURN(v1::CompleteRequest input, store_->GetInput(job_id));
    JobRun run(this, entry);
    return runner_(input, &run);
  }();
  Finish(job_id, entry.get(), output);
}

void JobManager::Finish(const std::string& job_id, Entry* entry, const absl::StatusOr<JobOutput>& output) {
  std::lock_guard<std::mutex> lock(mutex_);
  v1::Job& job = entry->job;
  const bool interrupted = !output.ok() && interrupting_ && !job.cancel_requested();
  if (interrupted) {
    // Graceful shutdown: this run does not count; the job runs after the restart.
    job.set_attempts(job.attempts() - 1);
    Requeue(&job, "queued (again: the server was shut down during its run)");
  } else if (output.ok()) {
    End(&job, v1::JOB_STATE_SUCCEEDED, absl::OkStatus());
    *job.mutable_summary() = output->summary;
  } else if (absl::IsCancelled(output.status())) {
    End(&job, v1::JOB_STATE_CANCELLED,
        job.cancel_requested() ? absl::CancelledError("cancelled by CancelJob while running") : output.status());
  } else {
    End(&job, v1::JOB_STATE_FAILED, output.status());
  }
  if (absl::Status s = store_->Update(job, output.ok() ? &output->latents : nullptr); !s.ok()) {
    spdlog::error("job id={}: cannot store its end: {}", job_id, s.ToString());
  }
  const v1::CompletionSummary& summary = job.summary();
  spdlog::info("job id={} state={} attempt={} queue_wait_s={:.3f} run_s={:.3f} iterations={} initial_chamfer_mm={:.2f} "
               "final_chamfer_mm={:.2f}{}{}",
               job_id, StateName(job.state()), job.attempts() + (interrupted ? 1 : 0), job.queue_wait_s(),
               Now() - job.start_time_s(), interrupted ? job.progress().iteration() : summary.iterations(),
               summary.initial_chamfer_mm(), summary.final_chamfer_mm(),
               job.error_message().empty() ? "" : " error=", job.error_message());
  --running_;
  active_.erase(job_id);  // Final (or, when interrupted, left QUEUED in the store for the next start).
  changed_.notify_all();
}

void JobManager::Progress(Entry* entry, const v1::JobProgress& progress) {
  std::lock_guard<std::mutex> lock(mutex_);
  *entry->job.mutable_progress() = progress;
  ++entry->version;
  changed_.notify_all();
}

void JobManager::JanitorLoop() {
  const auto period = std::chrono::duration<double>(std::clamp(options_.retention_s / 4, 0.05, 60.0));
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    janitor_.wait_for(lock, period, [this] { return stopping_; });
    if (stopping_) return;
    lock.unlock();
    absl::StatusOr<int64_t> deleted = store_->DeleteFinishedBefore(Now() - options_.retention_s);
    if (!deleted.ok()) spdlog::error("job store: {}", deleted.status().ToString());
    if (deleted.ok() && *deleted > 0) spdlog::info("job store: deleted {} expired job(s)", *deleted);
    lock.lock();
  }
}

void JobManager::AddExpiry(v1::Job* job) const {
  if (IsFinal(job->state())) job->set_expire_time_s(job->end_time_s() + options_.retention_s);
}

absl::StatusOr<v1::Job> JobManager::FromStore(const std::string& job_id, bool with_latents) const {
  absl::StatusOr<v1::Job> job = store_->Get(job_id);
  if (absl::IsNotFound(job.status())) {
    return absl::NotFoundError(absl::StrCat("job_id: no job \"", job_id, "\" (finished jobs are deleted ",
                                            options_.retention_s, " s after they end)"));
  }
  MP_RETURN_IF_ERROR(job.status());
  if (with_latents && job->state() == v1::JOB_STATE_SUCCEEDED) {
    MP_ASSIGN_OR_RETURN(*job->mutable_latents(), store_->GetResult(job_id));
  }
  AddExpiry(&*job);
  return job;
}

absl::StatusOr<v1::Job> JobManager::Get(const std::string& job_id) const {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (auto it = active_.find(job_id); it != active_.end()) return it->second->job;
  }
  return FromStore(job_id, /*with_latents=*/true);
}

absl::StatusOr<JobListPage> JobManager::List(const std::vector<v1::JobState>& states, int page_size,
                                             const std::string& page_token) const {
  std::optional<int64_t> position;
  if (!page_token.empty()) {
    int64_t value = 0;
    if (!absl::SimpleAtoi(page_token, &value) || value < 1) {
      return absl::InvalidArgumentError(
          absl::StrCat("page_token: \"", page_token, "\" is not a next_page_token of ListJobs"));
    }
    position = value;
  }
  MP_ASSIGN_OR_RETURN(JobPage page, store_->List(states, position, page_size));
  JobListPage out;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (v1::Job& job : page.jobs) {
      if (auto it = active_.find(job.job_id()); it != active_.end()) job = it->second->job;  // live progress
      AddExpiry(&job);
    }
  }
  out.jobs = std::move(page.jobs);
  if (page.next_position) out.next_page_token = absl::StrCat(*page.next_position);
  return out;
}

absl::StatusOr<v1::Job> JobManager::Wait(const std::string& job_id, Deadline deadline,
                                         const std::function<absl::Status()>& alive) const {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    while (true) {
      auto it = active_.find(job_id);
      if (it == active_.end()) break;  // Final: read it from the store.
      if (stopping_) return absl::UnavailableError("the server is shutting down; the job is kept and runs after the restart");
      if (std::chrono::system_clock::now() >= deadline) {
        const v1::Job& job = it->second->job;
        return absl::DeadlineExceededError(absl::StrCat("job ", job_id, " is still ", StateName(job.state()),
                                                        " (iteration ", job.progress().iteration(), " of ",
                                                        job.progress().max_iterations(), ") at the deadline"));
      }
      if (absl::Status s = alive(); !s.ok()) return s;
      WaitAWhile(changed_, lock, deadline);
    }
  }
  return FromStore(job_id, /*with_latents=*/true);
}

absl::Status JobManager::Watch(const std::string& job_id, double max_updates_per_s, Deadline deadline,
                               const std::function<absl::Status()>& alive,
                               const std::function<bool(const v1::Job&)>& send) const {
  // At most a day between progress updates: 1 / 1e-11 s in nanoseconds would
  // overflow the clock's int64 (it did, and every update went out at once);
  // state changes are sent whatever the rate.
  constexpr double kMaxIntervalS = 86400.0;
  const auto min_interval = std::chrono::duration_cast<std::chrono::system_clock::duration>(
      std::chrono::duration<double>(std::min(1.0 / max_updates_per_s, kMaxIntervalS)));
  uint64_t sent_version = 0;
  v1::JobState sent_state = v1::JOB_STATE_UNSPECIFIED;
  auto last_send = std::chrono::system_clock::time_point::min();
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    auto it = active_.find(job_id);
    if (it == active_.end()) {
      lock.unlock();
      MP_ASSIGN_OR_RETURN(v1::Job job, FromStore(job_id, /*with_latents=*/true));
      return send(job) ? absl::OkStatus() : absl::CancelledError("the client closed the stream");
    }
    const Entry& entry = *it->second;
    const auto now = std::chrono::system_clock::now();
    const bool state_changed = entry.job.state() != sent_state;
    if (state_changed || (entry.version != sent_version && now - last_send >= min_interval)) {
      const v1::Job copy = entry.job;
      sent_version = entry.version;
      sent_state = copy.state();
      last_send = now;
      lock.unlock();
      if (!send(copy)) return absl::CancelledError("the client closed the stream");
      lock.lock();
      continue;
    }
    if (stopping_) return absl::UnavailableError("the server is shutting down; the job is kept and runs after the restart");
    if (now >= deadline) return absl::DeadlineExceededError(absl::StrCat("job ", job_id, " is still running at the deadline"));
    if (absl::Status s = alive(); !s.ok()) return s;
    // A pending progress update waits for its slot; otherwise any change wakes us.
    const Deadline next = entry.version != sent_version ? std::min(deadline, last_send + min_interval) : deadline;
    WaitAWhile(changed_, lock, next);
  }
}

absl::StatusOr<v1::Job> JobManager::Cancel(const std::string& job_id) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (auto it = active_.find(job_id); it != active_.end()) {
      Entry& entry = *it->second;
      v1::Job& job = entry.job;
      job.set_cancel_requested(true);
      if (job.state() == v1::JOB_STATE_QUEUED) {
        queue_.erase(std::remove(queue_.begin(), queue_.end(), job_id), queue_.end());
        End(&job, v1::JOB_STATE_CANCELLED, absl::CancelledError("cancelled by CancelJob while queued"));
      } else {
        entry.cancel = true;  // The run polls it every iteration.
      }
      MP_RETURN_IF_ERROR(store_->Update(job));  // Persisted: a crash now still ends it CANCELLED.
      ++entry.version;
      v1::Job copy = job;
      if (IsFinal(job.state())) active_.erase(it);
      changed_.notify_all();
      spdlog::info("job id={} cancel requested ({})", job_id, StateName(copy.state()));
      AddExpiry(&copy);
      return copy;
    }
  }
  return FromStore(job_id, /*with_latents=*/true);  // Already final: unchanged.
}

absl::StatusOr<v1::Job> JobManager::Result(const std::string& job_id) const {
  MP_ASSIGN_OR_RETURN(v1::Job job, Get(job_id));
  if (job.state() != v1::JOB_STATE_SUCCEEDED) {
    return absl::FailedPreconditionError(absl::StrCat("job ", job_id, " is ", StateName(job.state()),
                                                      job.error_message().empty() ? "" : ": ", job.error_message(),
                                                      "; only a SUCCEEDED job has a result"));
  }
  return job;
}

JobCounts JobManager::Counts() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {static_cast<int>(queue_.size()), running_};
}

}  // namespace motionprior::server
