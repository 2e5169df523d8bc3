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
#include "server/job_records.h"
#include "server/safe_text.h"

namespace motionprior::server {

struct JobRun::Entry {
  v1::Job job;           // Guarded by the manager's mutex.
  uint64_t version = 0;  // Bumped on every change; guarded by the manager's mutex.
  std::atomic<bool> cancel{false};
  // Shared stores: the lease was lost, the run's end is not this replica's
  // to store. Guarded by the manager's mutex.
  bool lost = false;
};

namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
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

// A queued job as a worker starts it.
v1::Job Started(v1::Job job) {
  job.set_state(v1::JOB_STATE_RUNNING);
  job.set_attempts(job.attempts() + 1);
  job.set_start_time_s(Now());
  job.set_queue_wait_s(job.start_time_s() - job.create_time_s());
  job.mutable_progress()->set_stage("initializing");
  return job;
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

// After the store refused a write: sleeps `*pause_s` (doubling it for the
// next time, up to 5 s) or until `stop()`; returns false when stopped.
template <typename Stop>
bool PauseBeforeRetry(std::condition_variable& cv, std::unique_lock<std::mutex>& lock, double* pause_s, Stop stop) {
  const auto pause = std::chrono::duration<double>(*pause_s);
  *pause_s = std::min(2 * *pause_s, 5.0);
  return !cv.wait_for(lock, pause, stop);
}

// Refusals that may pass (a full disk, a busy file, a database restarting),
// as JobStore reports them.
bool MayPass(const absl::Status& status) {
  return absl::IsResourceExhausted(status) || absl::IsFailedPrecondition(status) || absl::IsUnavailable(status);
}

// Linux niceness is per thread, and threads this one starts inherit it.
void SetNiceness(int nice) {
  if (nice > 0 && setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), nice) != 0) {
    spdlog::warn("completion worker: cannot set niceness {}", nice);
  }
}

}  // namespace

JobRun::JobRun(JobManager* manager, std::shared_ptr<Entry> entry) : manager_(manager), entry_(std::move(entry)) {}

void JobRun::ReportProgress(const v1::JobProgress& progress) { manager_->Progress(entry_.get(), progress); }

bool JobRun::cancelled() const { return entry_->cancel.load() || manager_->interrupting_.load(); }

JobManager::JobManager(JobStore* store, const JobManagerOptions& options) : store_(store), options_(options) {}

JobManager::~JobManager() { Stop(std::chrono::system_clock::now()); }

absl::StatusOr<std::unique_ptr<JobManager>> JobManager::Open(JobStore* store, const JobManagerOptions& options) {
  if (options.workers < 1 || options.queue_capacity < 1 || options.max_attempts < 1 || !(options.retention_s > 0) ||
      !(options.lease_s > 0) || !(options.poll_s > 0)) {
    return absl::InvalidArgumentError(
        "job manager: workers, queue_capacity, max_attempts, retention_s, lease_s and poll_s must be > 0");
  }
  std::unique_ptr<JobManager> manager(new JobManager(store, options));
  MP_RETURN_IF_ERROR(manager->Resume());
  return manager;
}

absl::Status JobManager::Resume() {
  MP_ASSIGN_OR_RETURN(int64_t expired, store_->DeleteFinishedBefore(Now() - options_.retention_s));
  if (store_->shared()) {
    // Nothing to resume here: the workers claim queued jobs, and those whose
    // replica died once their lease expired.
    MP_ASSIGN_OR_RETURN(int64_t total, store_->Count());
    MP_ASSIGN_OR_RETURN(int64_t queued, store_->CountQueued());
    spdlog::info("job store {} (shared by replicas, lease {} s): {} jobs, {} queued, {} expired jobs deleted",
                 store_->path(), options_.lease_s, total, queued, expired);
    return absl::OkStatus();
  }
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
  for (int i = 0; i < options_.workers; ++i) {
    threads_.emplace_back([this] { store_->shared() ? ClaimLoop() : WorkerLoop(); });
  }
  if (store_->shared()) threads_.emplace_back([this] { LeaseLoop(); });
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
    changed_.notify_all();  // Runs retrying a refused write give up.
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

absl::StatusOr<v1::Job> JobManager::Submit(const v1::CompleteRequest& request, const JobInputSummary& summary,
                                           const std::string& owner) {
  const std::string& request_id = request.request_id();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return absl::UnavailableError("the server is shutting down; submit the job again after the restart");
    // Request ids are each owner's own: another principal's id is no match.
    for (const auto& [id, entry] : active_) {
      if (!request_id.empty() && entry->job.request_id() == request_id && entry->job.owner() == owner) {
        return entry->job;
      }
    }
  }
  // A retried submission gets its job back even while the queue is full.
  if (!request_id.empty()) {
    MP_ASSIGN_OR_RETURN(std::optional<v1::Job> known, store_->FindByRequestId(owner, request_id));
    if (known.has_value()) return FromStore(known->job_id(), /*with_latents=*/true);
  }
  // A shared store's queue is the cluster's (read outside the lock: a query).
  int64_t queued_elsewhere = 0;
  if (store_->shared()) {
    MP_ASSIGN_OR_RETURN(queued_elsewhere, store_->CountQueued());
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (stopping_) return absl::UnavailableError("the server is shutting down; submit the job again after the restart");
    if (static_cast<int64_t>(queue_.size()) + queued_elsewhere + reserved_ >= options_.queue_capacity) {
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
  auto entry = std::make_shared<Entry>();
  v1::Job& job = entry->job;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    job.set_job_id(NewJobId());
  }
  job.set_state(v1::JOB_STATE_QUEUED);
  job.set_name(request.name());
  job.set_request_id(request_id);
  job.set_owner(owner);
  job.set_create_time_s(Now());
  job.set_num_frames(summary.num_frames);
  job.set_num_points(summary.num_points);
  job.set_duration_s(summary.duration_s);
  job.mutable_progress()->set_stage("queued");
  job.mutable_progress()->set_max_iterations(summary.max_iterations);
  absl::Status stored = store_->Insert(job, request);
  if (absl::IsAlreadyExists(stored) && !request_id.empty()) {  // The same request_id raced us.
    release();
    MP_ASSIGN_OR_RETURN(std::optional<v1::Job> known, store_->FindByRequestId(owner, request_id));
    if (known.has_value()) return FromStore(known->job_id(), /*with_latents=*/true);
  }
  if (!stored.ok()) {
    release();
    return stored;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  --reserved_;
  const v1::Job copy = job;
  if (store_->shared()) {
    ++submitted_;  // A worker here claims it unless another replica is first.
  } else {
    queue_.push_back(job.job_id());
    active_.emplace(job.job_id(), std::move(entry));
  }
  spdlog::info("job id={} queued: {} frames, {} points, {:.2f} s{}{}", copy.job_id(), copy.num_frames(),
               copy.num_points(), copy.duration_s(), copy.name().empty() ? "" : ", name=", SafeText(copy.name()));
  work_.notify_all();
  changed_.notify_all();
  return copy;
}

void JobManager::WorkerLoop() {
  SetNiceness(options_.nice);  // Completion yields the cores to Encode / Decode request threads.
  double pause_s = options_.store_retry_pause_s;
  while (true) {
    std::string job_id;
    std::shared_ptr<Entry> entry;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      work_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job_id = queue_.front();
      entry = active_.at(job_id);
      v1::Job started = Started(entry->job);
      if (absl::Status s = store_->Update(started); !s.ok()) {
        // Not started: it stays QUEUED, first in line, in memory as on disk.
        spdlog::error("job id={}: cannot store its start, it stays QUEUED: {}", job_id, s.ToString());
        entry->job.mutable_progress()->set_stage(
            absl::StrCat("queued (the job store refused its start, retrying: ", s.message(), ")"));
        ++entry->version;
        changed_.notify_all();
        if (!PauseBeforeRetry(changed_, lock, &pause_s, [this] { return stopping_; })) return;
        continue;
      }
      pause_s = options_.store_retry_pause_s;
      queue_.pop_front();
      entry->job = std::move(started);
      ++entry->version;
      ++running_;
      changed_.notify_all();
    }
    RunOne(job_id, std::move(entry));
  }
}

v1::Job JobManager::Decide(v1::Job job) const {
  if (job.state() == v1::JOB_STATE_RUNNING) {  // Its replica stopped renewing the lease: it died or was cut off.
    if (job.cancel_requested()) {
      End(&job, v1::JOB_STATE_CANCELLED,
          absl::CancelledError("cancelled; the replica running it stopped before the run ended"));
      return job;
    }
    if (job.attempts() >= options_.max_attempts) {
      End(&job, v1::JOB_STATE_FAILED,
          absl::AbortedError(absl::StrCat("the replicas running it stopped during each of the job's ", job.attempts(),
                                          " runs (completion.max_attempts = ", options_.max_attempts, ")")));
      return job;
    }
    spdlog::info("job id={}: the lease of run {} expired (its replica stopped); running it again", job.job_id(),
                 job.attempts());
  } else if (job.cancel_requested()) {  // A cancel through another replica met this claim.
    End(&job, v1::JOB_STATE_CANCELLED, absl::CancelledError("cancelled by CancelJob while queued"));
    return job;
  }
  return Started(std::move(job));
}

void JobManager::ClaimLoop() {
  SetNiceness(options_.nice);
  double pause_s = options_.store_retry_pause_s;
  uint64_t seen_submits = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    seen_submits = submitted_;
    lock.unlock();
    std::vector<v1::Job> ended;  // Jobs the claim ended instead of running them.
    absl::StatusOr<std::optional<v1::Job>> claimed = store_->Claim(options_.lease_s, [&](v1::Job found) {
      v1::Job next = Decide(std::move(found));
      if (IsFinalJobState(next.state())) ended.push_back(next);
      return next;
    });
    lock.lock();
    if (!claimed.ok()) {
      spdlog::error("job store: cannot claim a queued job, trying again: {}", claimed.status().ToString());
      if (!PauseBeforeRetry(work_, lock, &pause_s, [this] { return stopping_; })) return;
      continue;
    }
    pause_s = options_.store_retry_pause_s;
    for (const v1::Job& job : ended) {
      spdlog::info("job id={} ended {} when claimed: {}", job.job_id(), StateName(job.state()), job.error_message());
      if (options_.on_end) options_.on_end(job);
    }
    if (!claimed->has_value()) {
      work_.wait_for(lock, std::chrono::duration<double>(options_.poll_s),
                     [&] { return stopping_ || submitted_ != seen_submits; });
      continue;
    }
    v1::Job job = std::move(**claimed);
    const std::string job_id = job.job_id();
    if (stopping_) {  // Claimed as the server began to stop: hand it back.
      job.set_attempts(job.attempts() - 1);
      Requeue(&job, "queued (again: the replica that claimed it was stopping)");
      lock.unlock();
      if (absl::Status s = store_->Update(job); !s.ok()) {
        spdlog::error("job id={}: cannot hand it back ({}); another replica runs it after its lease", job_id,
                      s.ToString());
      }
      return;
    }
    auto entry = std::make_shared<Entry>();
    entry->job = std::move(job);
    active_.emplace(job_id, entry);
    ++running_;
    changed_.notify_all();
    spdlog::info("job id={} claimed (attempt {}, queued {:.3f} s)", job_id, entry->job.attempts(),
                 entry->job.queue_wait_s());
    lock.unlock();
    RunOne(job_id, std::move(entry));
    lock.lock();
  }
}

void JobManager::LeaseLoop() {
  const auto period = std::chrono::duration<double>(options_.lease_s / 5);
  std::unique_lock<std::mutex> lock(mutex_);
  // Until the server stops and its last run ended (runs finish during Stop's grace).
  while (!changed_.wait_for(lock, period, [this] { return stopping_ && running_ == 0; })) {
    std::vector<v1::Job> running;
    for (const auto& [id, entry] : active_) {
      if (entry->job.state() == v1::JOB_STATE_RUNNING && !entry->lost) running.push_back(entry->job);
    }
    lock.unlock();
    std::vector<std::pair<std::string, absl::StatusOr<JobLease>>> leases;
    for (const v1::Job& job : running) leases.emplace_back(job.job_id(), store_->Renew(job, options_.lease_s));
    lock.lock();
    for (const auto& [job_id, lease] : leases) {
      auto it = active_.find(job_id);
      if (it == active_.end() || it->second->job.state() != v1::JOB_STATE_RUNNING) continue;  // Ended meanwhile.
      Entry& entry = *it->second;
      if (!lease.ok()) {
        spdlog::warn("job id={}: cannot renew its lease ({} s), the run goes on: {}", job_id, options_.lease_s,
                     lease.status().ToString());
      } else if (!lease->held) {
        spdlog::error("job id={}: this replica lost its lease (cut off from the job store longer than {} s, and "
                      "another replica took the job); its run stops and stores nothing",
                      job_id, options_.lease_s);
        entry.lost = true;
        entry.cancel = true;
      } else if (lease->cancel_requested && !entry.job.cancel_requested()) {
        spdlog::info("job id={} cancel requested through another replica", job_id);
        entry.job.set_cancel_requested(true);
        entry.cancel = true;
        ++entry.version;
        changed_.notify_all();
      }
    }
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
  std::unique_lock<std::mutex> lock(mutex_);
  const bool interrupted = !output.ok() && interrupting_ && !entry->job.cancel_requested();
  if (StoreEnd(lock, entry, output, interrupted)) {
    const v1::Job& job = entry->job;
    const v1::CompletionSummary& summary = job.summary();
    spdlog::info("job id={} state={} attempt={} queue_wait_s={:.3f} run_s={:.3f} iterations={} "
                 "initial_chamfer_mm={:.2f} final_chamfer_mm={:.2f}{}{}",
                 job_id, StateName(job.state()), job.attempts() + (interrupted ? 1 : 0), job.queue_wait_s(),
                 Now() - job.start_time_s(), interrupted ? job.progress().iteration() : summary.iterations(),
                 summary.initial_chamfer_mm(), summary.final_chamfer_mm(),
                 job.error_message().empty() ? "" : " error=", job.error_message());
  } else if (store_->shared()) {
    spdlog::error("job id={}: its end was not stored (the lease was lost, or the server stopped first); a replica "
                  "runs it again once its lease expired, unless another one already holds it",
                  job_id);
  } else {
    spdlog::error("job id={}: its end was not stored before the server stopped; it stays RUNNING in the store and "
                  "runs again after the restart",
                  job_id);
  }
  --running_;
  active_.erase(job_id);  // Final (or left QUEUED / RUNNING in the store for the next start).
  changed_.notify_all();
}

bool JobManager::StoreEnd(std::unique_lock<std::mutex>& lock, Entry* entry, const absl::StatusOr<JobOutput>& output,
                          bool interrupted) {
  const std::string job_id = entry->job.job_id();
  if (entry->lost) return false;  // Another replica holds the job now.
  const auto first_try = std::chrono::steady_clock::now();
  double pause_s = options_.store_retry_pause_s;
  absl::Status result_refused;  // Set once the result is given up: the job then ends FAILED.
  while (true) {
    // Derived from the entry on every try: a cancel may arrive meanwhile.
    v1::Job end = entry->job;
    const v1::Latents* result = nullptr;
    if (interrupted) {
      // Graceful shutdown: this run does not count; the job runs after the restart.
      end.set_attempts(end.attempts() - 1);
      Requeue(&end, "queued (again: the server was shut down during its run)");
    } else if (!result_refused.ok()) {
      End(&end, v1::JOB_STATE_FAILED, result_refused);
    } else if (output.ok()) {
      End(&end, v1::JOB_STATE_SUCCEEDED, absl::OkStatus());
      *end.mutable_summary() = output->summary;
      result = &output->latents;
    } else if (absl::IsCancelled(output.status())) {
      End(&end, v1::JOB_STATE_CANCELLED,
          end.cancel_requested() ? absl::CancelledError("cancelled by CancelJob while running") : output.status());
    } else {
      End(&end, v1::JOB_STATE_FAILED, output.status());
    }
    const absl::Status stored = store_->Update(end, result);
    if (stored.ok()) {
      entry->job = std::move(end);
      ++entry->version;
      if (IsFinalJobState(entry->job.state()) && options_.on_end) options_.on_end(entry->job);
      return true;
    }
    spdlog::error("job id={}: cannot store its end ({}): {}", job_id, StateName(end.state()), stored.ToString());
    if (absl::IsNotFound(stored)) return false;  // Deleted behind the server's back.
    const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - first_try).count();
    if (result != nullptr && (!MayPass(stored) || waited_s >= options_.store_retry_s)) {
      result_refused = absl::Status(
          stored.code(), absl::StrFormat("the run succeeded but the job store refused its result for %.1f s "
                                         "(completion.store_retry_s = %g): %s",
                                         waited_s, options_.store_retry_s, stored.message()));
      continue;  // The smaller write, at once.
    }
    entry->job.mutable_progress()->set_stage(
        absl::StrCat("storing the run's end (the job store refused it, retrying: ", stored.message(), ")"));
    ++entry->version;
    changed_.notify_all();
    if (!PauseBeforeRetry(changed_, lock, &pause_s, [this] { return interrupting_.load(); })) return false;
  }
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

std::chrono::milliseconds JobManager::StorePollInterval() const {
  return std::chrono::milliseconds(static_cast<int64_t>(options_.poll_s * 1000));
}

void JobManager::AddExpiry(v1::Job* job) const {
  if (IsFinalJobState(job->state())) job->set_expire_time_s(job->end_time_s() + options_.retention_s);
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

absl::StatusOr<v1::Job> JobManager::FinalFromStore(const std::string& job_id) const {
  MP_ASSIGN_OR_RETURN(v1::Job job, FromStore(job_id, /*with_latents=*/true));
  if (IsFinalJobState(job.state())) return job;
  // Only while stopping: a run interrupted before its end was stored.
  return absl::UnavailableError(absl::StrCat("job ", job_id, " is ", StateName(job.state()),
                                             " and this server is stopping; wait again after the restart"));
}

absl::StatusOr<v1::Job> JobManager::Get(const std::string& job_id) const {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (auto it = active_.find(job_id); it != active_.end()) return it->second->job;
  }
  return FromStore(job_id, /*with_latents=*/true);
}

absl::StatusOr<JobListPage> JobManager::List(const std::vector<v1::JobState>& states, int page_size,
                                             const std::string& page_token,
                                             const std::optional<std::string>& owner) const {
  std::optional<int64_t> position;
  if (!page_token.empty()) {
    int64_t value = 0;
    if (!absl::SimpleAtoi(page_token, &value) || value < 1) {
      return absl::InvalidArgumentError(
          absl::StrCat("page_token: \"", page_token, "\" is not a next_page_token of ListJobs"));
    }
    position = value;
  }
  MP_ASSIGN_OR_RETURN(JobPage page, store_->List(states, owner, position, page_size));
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
  std::unique_lock<std::mutex> lock(mutex_);
  v1::Job elsewhere;  // The store's record of a job no worker here holds.
  while (true) {
    const v1::Job* job = &elsewhere;  // Valid under the lock.
    std::chrono::milliseconds poll(50);
    if (auto it = active_.find(job_id); it != active_.end()) {
      job = &it->second->job;
    } else {
      lock.unlock();
      if (!store_->shared()) return FinalFromStore(job_id);  // Not held here: final.
      // Queued, or running on another replica: its record is read again every poll_s.
      MP_ASSIGN_OR_RETURN(elsewhere, FromStore(job_id, /*with_latents=*/true));
      if (IsFinalJobState(elsewhere.state())) return elsewhere;
      lock.lock();
      if (active_.count(job_id) > 0) continue;  // Claimed here meanwhile.
      poll = StorePollInterval();
    }
    if (stopping_) return absl::UnavailableError("the server is shutting down; the job is kept and runs after the restart");
    if (std::chrono::system_clock::now() >= deadline) {
      return absl::DeadlineExceededError(absl::StrCat("job ", job_id, " is still ", StateName(job->state()),
                                                      " (iteration ", job->progress().iteration(), " of ",
                                                      job->progress().max_iterations(), ") at the deadline"));
    }
    if (absl::Status s = alive(); !s.ok()) return s;
    WaitAWhile(changed_, lock, deadline, poll);
  }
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
  std::string sent_progress;  // of a job another replica runs (no version to compare)
  auto last_send = std::chrono::system_clock::time_point::min();
  const std::chrono::milliseconds poll = StorePollInterval();
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    auto it = active_.find(job_id);
    if (it == active_.end()) {
      lock.unlock();
      if (!store_->shared()) {  // Not held here: final.
        MP_ASSIGN_OR_RETURN(v1::Job job, FinalFromStore(job_id));
        return send(job) ? absl::OkStatus() : absl::CancelledError("the client closed the stream");
      }
      MP_ASSIGN_OR_RETURN(v1::Job job, FromStore(job_id, /*with_latents=*/true));
      if (IsFinalJobState(job.state())) return send(job) ? absl::OkStatus() : absl::CancelledError("the client closed the stream");
      const std::string progress = SerializedMessage(job.progress());
      const auto now = std::chrono::system_clock::now();
      if (job.state() != sent_state || (progress != sent_progress && now - last_send >= min_interval)) {
        sent_state = job.state();
        sent_progress = progress;
        last_send = now;
        if (!send(job)) return absl::CancelledError("the client closed the stream");
      }
      lock.lock();
      if (active_.count(job_id) > 0) continue;  // Claimed here meanwhile.
      if (stopping_) return absl::UnavailableError("the server is shutting down; the job is kept and runs after the restart");
      if (now >= deadline) return absl::DeadlineExceededError(absl::StrCat("job ", job_id, " is still running at the deadline"));
      if (absl::Status s = alive(); !s.ok()) return s;
      WaitAWhile(changed_, lock, deadline, poll);
      continue;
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
      v1::Job cancelled = entry.job;
      cancelled.set_cancel_requested(true);
      const bool queued = cancelled.state() == v1::JOB_STATE_QUEUED;
      if (queued) End(&cancelled, v1::JOB_STATE_CANCELLED, absl::CancelledError("cancelled by CancelJob while queued"));
      // Stored first (a crash now still ends it CANCELLED); refused, nothing changes.
      if (absl::Status s = store_->Update(cancelled); !s.ok()) {
        return absl::Status(s.code(), absl::StrCat("job ", job_id, " is not cancelled, it is still ",
                                                   StateName(entry.job.state()), ": ", s.message()));
      }
      v1::Job& job = entry.job;
      job = std::move(cancelled);
      if (queued) {
        queue_.erase(std::remove(queue_.begin(), queue_.end(), job_id), queue_.end());
      } else {
        entry.cancel = true;  // The run polls it every iteration.
      }
      ++entry.version;
      v1::Job copy = job;
      if (IsFinalJobState(job.state())) {
        if (options_.on_end) options_.on_end(job);
        active_.erase(it);
      }
      changed_.notify_all();
      spdlog::info("job id={} cancel requested ({})", job_id, StateName(copy.state()));
      AddExpiry(&copy);
      return copy;
    }
  }
  if (store_->shared()) return CancelElsewhere(job_id);
  return FromStore(job_id, /*with_latents=*/true);  // Already final: unchanged.
}

absl::StatusOr<v1::Job> JobManager::CancelElsewhere(const std::string& job_id) {
  bool changed = false;
  absl::StatusOr<v1::Job> job = store_->Modify(job_id, [&](v1::Job current) -> std::optional<v1::Job> {
    if (IsFinalJobState(current.state()) || current.cancel_requested()) return std::nullopt;
    current.set_cancel_requested(true);
    if (current.state() == v1::JOB_STATE_QUEUED) {
      End(&current, v1::JOB_STATE_CANCELLED, absl::CancelledError("cancelled by CancelJob while queued"));
    }
    changed = true;
    return current;
  });
  if (absl::IsNotFound(job.status())) return FromStore(job_id, /*with_latents=*/true);  // Its NOT_FOUND message.
  if (!job.ok()) {
    return absl::Status(job.status().code(), absl::StrCat("job ", job_id, " is not cancelled: ", job.status().message()));
  }
  if (!changed) return FromStore(job_id, /*with_latents=*/true);  // Final (or asked before): unchanged.
  spdlog::info("job id={} cancel requested ({}{})", job_id, StateName(job->state()),
               job->state() == v1::JOB_STATE_RUNNING ? ", on another replica: it stops at that one's next renewal"
                                                      : "");
  if (IsFinalJobState(job->state()) && options_.on_end) {
    std::lock_guard<std::mutex> lock(mutex_);
    options_.on_end(*job);
  }
  AddExpiry(&*job);
  return job;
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
  // A shared store's queue is the cluster's (read outside the lock: a query).
  std::optional<int64_t> queued;
  if (store_->shared()) {
    absl::StatusOr<int64_t> counted = store_->CountQueued();
    queued = counted.ok() ? *counted : 0;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  return {static_cast<int>(queued.value_or(static_cast<int64_t>(queue_.size()))), running_};
}

}  // namespace motionprior::server
