// File: job_store.h
//
// JobStore: where completion jobs live so that they outlive the process that
// runs them: each job's record (a motionprior.v1.Job without its latents), its
// input (the CompleteRequest with every frame) and, once it succeeded, its
// result (the Latents). Two engines:
//
// - SQLite (sqlite_job_store.h), the default: one file, one server. The file
//   is locked by the server that opened it; its jobs run on that server.
// - PostgreSQL (postgres_job_store.h): one database shared by any number of
//   replicas (shared() is true). The database is then also the queue: a
//   replica's workers Claim queued jobs with a lease, Renew it while they run
//   and write the end only while they hold it; a job whose lease expired (its
//   replica died) is claimed again by another replica.
//
// Open() picks the engine from the location:
//   "out/jobs.sqlite", "sqlite:out/jobs.sqlite"  SQLite file ("" : in memory)
//   "postgresql://…", "postgres://…"             PostgreSQL (a libpq URI)
//
// Every method is thread-safe. Every write is durable once it returned.
#ifndef MOTIONPRIOR_SERVER_JOB_STORE_H_
#define MOTIONPRIOR_SERVER_JOB_STORE_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "motionprior/v1/motion_prior.pb.h"

namespace motionprior::server {

struct JobPage {
  std::vector<v1::Job> jobs;  // newest first
  // Position after the last job of this page; absent on the last page.
  std::optional<int64_t> next_position;
};

// A running job's lease as Renew found it.
struct JobLease {
  bool held = false;              // false: the job is no longer this replica's to run or end
  bool cancel_requested = false;  // CancelJob reached the job through another replica
};

// What becomes of a job that Claim found (QUEUED, or RUNNING on a replica
// whose lease expired): a RUNNING record (this replica runs it) or a final one
// (it ends so, and Claim looks further).
using ClaimDecision = std::function<v1::Job(v1::Job found)>;
// A change of one job inside a transaction: the new record, or nullopt to
// leave it as it is.
using JobChange = std::function<std::optional<v1::Job>(v1::Job current)>;

class JobStore {
 public:
  // Opens the store at `location` (see the file comment), creating the file
  // or the tables when missing and migrating an older schema.
  static absl::StatusOr<std::unique_ptr<JobStore>> Open(const std::string& location);
  virtual ~JobStore() = default;

  // Where it is, for logs and messages (a database URL without its password).
  virtual const std::string& path() const = 0;
  // True when other servers use the same jobs (the leases below apply).
  virtual bool shared() const { return false; }

  // Adds a job with its input. ALREADY_EXISTS when `record.request_id` is not
  // empty and another stored job of the same owner has it.
  virtual absl::Status Insert(const v1::Job& record, const v1::CompleteRequest& input) = 0;
  // Replaces a job's record (state changes), and with `result` also stores
  // its result, in one transaction. NOT_FOUND when the job is gone or, in a
  // shared store, no longer held by this replica (its lease was lost or the
  // job ended): a finished job is never overwritten.
  virtual absl::Status Update(const v1::Job& record, const v1::Latents* result = nullptr) = 0;

  virtual absl::StatusOr<v1::Job> Get(const std::string& job_id) const = 0;
  virtual absl::StatusOr<std::optional<v1::Job>> FindByRequestId(const std::string& owner,
                                                                 const std::string& request_id) const = 0;
  virtual absl::StatusOr<v1::CompleteRequest> GetInput(const std::string& job_id) const = 0;
  virtual absl::StatusOr<v1::Latents> GetResult(const std::string& job_id) const = 0;

  // Jobs in `states` (empty: all) of `owner` (absent: every owner), newest
  // first, starting after `position` (a next_position of an earlier page;
  // absent: from the newest).
  virtual absl::StatusOr<JobPage> List(const std::vector<v1::JobState>& states,
                                       const std::optional<std::string>& owner, std::optional<int64_t> position,
                                       int page_size) const = 0;
  // QUEUED and RUNNING jobs, oldest first (what a restarted server resumes).
  virtual absl::StatusOr<std::vector<v1::Job>> Unfinished() const = 0;

  // Deletes jobs that finished at or before `end_time_s` (record, input and
  // result); returns how many. A shared store lets one replica at a time do
  // it (the others return 0).
  virtual absl::StatusOr<int64_t> DeleteFinishedBefore(double end_time_s) = 0;
  virtual absl::StatusOr<int64_t> Count() const = 0;

  // --- Shared stores only (UNIMPLEMENTED elsewhere) ---
  // Takes the oldest job that is QUEUED or whose lease expired, as `decide`
  // says, for `lease_s` seconds of the database's clock; nullopt when there
  // is none.
  virtual absl::StatusOr<std::optional<v1::Job>> Claim(double lease_s, const ClaimDecision& decide);
  // Extends the lease of a job this replica runs and stores `record` (its
  // progress, for the other replicas' Get and Watch).
  virtual absl::StatusOr<JobLease> Renew(const v1::Job& record, double lease_s);
  // Reads, changes and writes one job in one transaction (CancelJob of a job
  // another replica holds); returns the job as it is afterwards.
  virtual absl::StatusOr<v1::Job> Modify(const std::string& job_id, const JobChange& change);
  // QUEUED jobs over all replicas.
  virtual absl::StatusOr<int64_t> CountQueued() const;
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_JOB_STORE_H_
