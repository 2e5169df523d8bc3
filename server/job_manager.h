// File: job_manager.h
//
// JobManager: the life of completion jobs, independent of what a job
// computes. A bounded queue in front of a fixed number of worker threads; every
// state change written through to the JobStore before anyone can observe it;
// live progress kept in memory; waiting and watching bounded by deadlines.
//
//   QUEUED --worker--> RUNNING --run function--> SUCCEEDED | FAILED | CANCELLED
//   QUEUED --Cancel--> CANCELLED         RUNNING --Cancel--> (next poll) CANCELLED
//
// The work itself is the injected JobRunner (the server binds it to
// completion::MotionCompleter, see completion_runner.h), which reports
// progress and polls for cancellation through its JobRun.
//
// Restarts: Open() resumes the store's unfinished jobs. QUEUED ones queue
// again in submission order; a RUNNING one (the server died during its run)
// is queued again while it has started fewer than max_attempts runs, and ends
// FAILED (ABORTED, saying why) after that, or CANCELLED when a cancel had been
// requested. Stop() (graceful shutdown) lets running jobs finish until its
// deadline, then interrupts them and leaves them QUEUED for the next start.
//
// A store that cannot be written (a full disk): Submit and Cancel answer its
// error and change nothing; a worker leaves the job QUEUED and tries again
// later; a run that ended keeps its job RUNNING (stage "storing the result")
// and retries the write for store_retry_s, then ends the job FAILED saying
// why, without its result. Wait returns only final states.
//
// Retention: finished jobs are deleted retention_s after they ended.
//
// A shared store (PostgreSQL, several replicas): the store is the queue.
// Submit only stores the job; idle workers Claim the oldest queued job (every
// poll_s, and at once after a local Submit) with a lease of lease_s, renewed
// every lease_s / 5 while it runs together with its progress; a replica that
// loses the lease (it was cut off longer than lease_s and another replica took
// the job) stops its run and stores nothing. A job whose replica died is
// claimed again once its lease expired, with the same max_attempts rule as a
// restart. Get, Wait and Watch of a job another replica runs read the store
// every poll_s; CancelJob of one reaches its run at that replica's next renewal.
// The queue capacity is the cluster's: QUEUED jobs in the store.
#ifndef MOTIONPRIOR_SERVER_JOB_MANAGER_H_
#define MOTIONPRIOR_SERVER_JOB_MANAGER_H_

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "motionprior/v1/motion_prior.pb.h"
#include "server/job_store.h"

namespace motionprior::server {

using Deadline = std::chrono::system_clock::time_point;

struct JobManagerOptions {
  int workers = 1;
  // Niceness of the worker threads (0: unchanged).
  int nice = 10;
  // Jobs that may wait to run.
  int queue_capacity = 16;
  double retention_s = 7 * 24 * 3600.0;
  int max_attempts = 2;
  // How long a run's end (its result) is retried while the store refuses it.
  double store_retry_s = 600.0;
  // The first pause between tries of a refused write; doubles up to 5 s.
  double store_retry_pause_s = 0.1;
  // Shared stores only: a claimed job's lease, renewed every lease_s / 5.
  double lease_s = 10.0;
  // Shared stores only: how often idle workers look for queued jobs and Wait /
  // Watch read a job another replica runs.
  double poll_s = 0.25;
  // Called with each job that reached a final state, once that is stored
  // (the metrics count outcomes and durations). Runs under the manager's
  // lock: it must be quick and must not call the manager.
  std::function<void(const v1::Job&)> on_end;
};

// What the input holds, recorded on the job (the service computes it while
// validating).
struct JobInputSummary {
  int64_t num_frames = 0;
  int64_t num_points = 0;
  double duration_s = 0.0;
  int64_t max_iterations = 0;
};

// What a successful run produces.
struct JobOutput {
  v1::Latents latents;
  v1::CompletionSummary summary;
};

class JobManager;

// A running job as its run function sees it.
class JobRun {
 public:
  // Thread-safe; WatchJob streams it.
  void ReportProgress(const v1::JobProgress& progress);
  // True once the job was cancelled or the server is stopping: the run
  // should return CANCELLED soon.
  bool cancelled() const;

 private:
  friend class JobManager;
  struct Entry;
  JobRun(JobManager* manager, std::shared_ptr<Entry> entry);
  JobManager* manager_;
  std::shared_ptr<Entry> entry_;
};

// Runs one job on the calling worker thread. CANCELLED means the run saw
// JobRun::cancelled(); any other error fails the job with that status.
using JobRunner = std::function<absl::StatusOr<JobOutput>(const v1::CompleteRequest& input, JobRun* run)>;

struct JobListPage {
  std::vector<v1::Job> jobs;
  std::string next_page_token;  // empty on the last page
};

struct JobCounts {
  int queued = 0;
  int running = 0;
};

class JobManager {
 public:
  // `store` must outlive the manager. Resumes the store's unfinished jobs
  // (they run after Start) and deletes expired ones.
  static absl::StatusOr<std::unique_ptr<JobManager>> Open(JobStore* store, const JobManagerOptions& options);
  ~JobManager();  // Stop(now) when still running.

  // Starts the workers (once); queued jobs start running.
  void Start(JobRunner runner);
  // Refuses new jobs, ends Wait / Watch calls with UNAVAILABLE, lets running
  // jobs finish until `deadline`, then interrupts them (they stay QUEUED in
  // the store) and joins the threads. Idempotent.
  void Stop(Deadline deadline);

  // Queues a validated request for `owner` (the submitting principal, "" =
  // none) (RESOURCE_EXHAUSTED when the queue is full, UNAVAILABLE while
  // stopping). With a request_id the manager already holds for the same
  // owner, returns that job instead.
  absl::StatusOr<v1::Job> Submit(const v1::CompleteRequest& request, const JobInputSummary& summary,
                                 const std::string& owner = "");

  // The job now; a succeeded one with its latents.
  absl::StatusOr<v1::Job> Get(const std::string& job_id) const;
  // Newest first, without latents. `page_token`: a next_page_token or empty.
  // `owner`: only that principal's jobs (nullopt: everyone's).
  absl::StatusOr<JobListPage> List(const std::vector<v1::JobState>& states, int page_size,
                                   const std::string& page_token,
                                   const std::optional<std::string>& owner = std::nullopt) const;
  // Until the job is final (returns it), `deadline` passes
  // (DEADLINE_EXCEEDED), `alive` fails (its status) or Stop (UNAVAILABLE).
  absl::StatusOr<v1::Job> Wait(const std::string& job_id, Deadline deadline,
                               const std::function<absl::Status()>& alive) const;
  // Calls `send` with the job now, on every state change and at most
  // `max_updates_per_s` times a second with progress; returns OK after
  // sending a final state, CANCELLED when `send` returns false, else as Wait.
  absl::Status Watch(const std::string& job_id, double max_updates_per_s, Deadline deadline,
                     const std::function<absl::Status()>& alive,
                     const std::function<bool(const v1::Job&)>& send) const;
  // Ends a queued job CANCELLED, asks a running one to stop; returns the job.
  absl::StatusOr<v1::Job> Cancel(const std::string& job_id);
  // A succeeded job with its latents (FAILED_PRECONDITION for any other state).
  absl::StatusOr<v1::Job> Result(const std::string& job_id) const;

  JobCounts Counts() const;

 private:
  friend class JobRun;
  using Entry = JobRun::Entry;

  JobManager(JobStore* store, const JobManagerOptions& options);
  absl::Status Resume();
  void WorkerLoop();
  // A worker of a shared store: claims jobs from it.
  void ClaimLoop();
  // Shared stores: renews the leases of the jobs this replica runs.
  void LeaseLoop();
  void JanitorLoop();
  // What becomes of a job a shared store's Claim found (see ClaimDecision).
  v1::Job Decide(v1::Job found) const;
  // Cancel of a job that no worker here holds, in a shared store.
  absl::StatusOr<v1::Job> CancelElsewhere(const std::string& job_id);
  void RunOne(const std::string& job_id, std::shared_ptr<Entry> entry);
  void Finish(const std::string& job_id, Entry* entry, const absl::StatusOr<JobOutput>& output);
  // Writes a run's end to the store and then to the entry, retrying while the
  // store refuses it (see the file comment); false when the server was
  // interrupted first or the job is gone. Holds `lock` except while pausing.
  bool StoreEnd(std::unique_lock<std::mutex>& lock, Entry* entry, const absl::StatusOr<JobOutput>& output,
                bool interrupted);
  void Progress(Entry* entry, const v1::JobProgress& progress);
  // Final jobs get expire_time_s; succeeded ones their latents when asked.
  absl::StatusOr<v1::Job> FromStore(const std::string& job_id, bool with_latents) const;
  // A job no worker holds, which must be final (Wait and Watch end with it).
  absl::StatusOr<v1::Job> FinalFromStore(const std::string& job_id) const;
  void AddExpiry(v1::Job* job) const;
  // How often Wait and Watch read a job that a shared store's other replicas hold.
  std::chrono::milliseconds StorePollInterval() const;
  std::string NewJobId();

  JobStore* const store_;
  const JobManagerOptions options_;
  JobRunner runner_;

  mutable std::mutex mutex_;
  // Woken on every change of any job (progress included) and on Stop.
  mutable std::condition_variable changed_;
  std::condition_variable work_;     // queue_ grew or Stop (workers only)
  std::condition_variable janitor_;  // Stop (the janitor only)
  std::map<std::string, std::shared_ptr<Entry>> active_;  // QUEUED and RUNNING jobs
  std::deque<std::string> queue_;
  int reserved_ = 0;  // queue slots held by Submit calls writing their input
  int running_ = 0;
  uint64_t submitted_ = 0;  // local Submits (wakes the claim loops of a shared store)
  bool started_ = false;
  bool stopping_ = false;  // refuse new work, wake waiters
  std::atomic<bool> interrupting_{false};  // running jobs should stop now
  std::vector<std::thread> threads_;
  uint64_t id_counter_ = 0;
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_JOB_MANAGER_H_
