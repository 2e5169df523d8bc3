// File: job_store.h
//
// JobStore: completion jobs on disk, in one SQLite file, so that they survive
// a crash or kill -9 of the server: each job's record (a motionprior.v1.Job
// without its latents), its input (the CompleteRequest with every frame) and,
// once it succeeded, its result (the Latents). Every write is one transaction
// in WAL mode with synchronous=FULL: once a call returned, the change is on
// disk.
//
// The file is opened in exclusive locking mode: a second server on the same
// store is refused (the lock dies with the process, so a killed server's store
// opens again at once).
//
// Thread-safe (one connection behind a mutex).
#ifndef MOTIONPRIOR_SERVER_JOB_STORE_H_
#define MOTIONPRIOR_SERVER_JOB_STORE_H_

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "motionprior/v1/motion_prior.pb.h"

struct sqlite3;

namespace motionprior::server {

struct JobPage {
  std::vector<v1::Job> jobs;  // newest first
  // Position after the last job of this page; absent on the last page.
  std::optional<int64_t> next_position;
};

class JobStore {
 public:
  // Opens (creating file, folder and tables when missing) the store at
  // `path`; "" is a store in memory (gone with the process).
  static absl::StatusOr<std::unique_ptr<JobStore>> Open(const std::string& path);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  const std::string& path() const { return path_; }

  // Adds a job with its input. ALREADY_EXISTS when `record.request_id` is not
  // empty and another stored job of the same owner has it.
  absl::Status Insert(const v1::Job& record, const v1::CompleteRequest& input);
  // Replaces a job's record (state changes), and with `result` also stores
  // its result, in one transaction. NOT_FOUND when the job is gone.
  absl::Status Update(const v1::Job& record, const v1::Latents* result = nullptr);

  absl::StatusOr<v1::Job> Get(const std::string& job_id) const;
  absl::StatusOr<std::optional<v1::Job>> FindByRequestId(const std::string& owner,
                                                         const std::string& request_id) const;
  absl::StatusOr<v1::CompleteRequest> GetInput(const std::string& job_id) const;
  absl::StatusOr<v1::Latents> GetResult(const std::string& job_id) const;

  // Jobs in `states` (empty: all) of `owner` (absent: every owner), newest
  // first, starting after `position` (a next_position of an earlier page;
  // absent: from the newest).
  absl::StatusOr<JobPage> List(const std::vector<v1::JobState>& states, const std::optional<std::string>& owner,
                               std::optional<int64_t> position, int page_size) const;
  // QUEUED and RUNNING jobs, oldest first (what a restarted server resumes).
  absl::StatusOr<std::vector<v1::Job>> Unfinished() const;

  // Deletes jobs that finished at or before `end_time_s` (record, input and
  // result); returns how many.
  absl::StatusOr<int64_t> DeleteFinishedBefore(double end_time_s);
  absl::StatusOr<int64_t> Count() const;

 private:
  JobStore(std::string path, sqlite3* db);
  absl::Status Exec(const char* sql) const;
  // One column of a job's row (NOT_FOUND for no such job or a NULL value).
  absl::StatusOr<std::string> Column(const char* column, const std::string& job_id) const;

  const std::string path_;
  mutable std::mutex mutex_;
  sqlite3* db_;  // Owned; guarded by mutex_.
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_JOB_STORE_H_
