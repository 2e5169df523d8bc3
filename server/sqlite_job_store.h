// File: sqlite_job_store.h
//
// SqliteJobStore: the job store in one SQLite file, for one server. Every
// write is one transaction in WAL mode with synchronous=FULL: once a call
// returned, the change is on disk.
//
// The file is opened in exclusive locking mode: a second server on the same
// store is refused (the lock dies with the process, so a killed server's store
// opens again at once).
//
// Thread-safe (one connection behind a mutex).
#ifndef MOTIONPRIOR_SERVER_SQLITE_JOB_STORE_H_
#define MOTIONPRIOR_SERVER_SQLITE_JOB_STORE_H_

#include <memory>
#include <mutex>
#include <string>

#include "server/job_store.h"

struct sqlite3;

namespace motionprior::server {

class SqliteJobStore final : public JobStore {
 public:
  // Opens (creating file, folder and tables when missing) the store at
  // `path`; "" is a store in memory (gone with the process).
  static absl::StatusOr<std::unique_ptr<JobStore>> Open(const std::string& path);
  ~SqliteJobStore() override;
  SqliteJobStore(const SqliteJobStore&) = delete;
  SqliteJobStore& operator=(const SqliteJobStore&) = delete;

  const std::string& path() const override { return path_; }
  absl::Status Insert(const v1::Job& record, const v1::CompleteRequest& input) override;
  absl::Status Update(const v1::Job& record, const v1::Latents* result = nullptr) override;
  absl::StatusOr<v1::Job> Get(const std::string& job_id) const override;
  absl::StatusOr<std::optional<v1::Job>> FindByRequestId(const std::string& owner,
                                                         const std::string& request_id) const override;
  absl::StatusOr<v1::CompleteRequest> GetInput(const std::string& job_id) const override;
  absl::StatusOr<v1::Latents> GetResult(const std::string& job_id) const override;
  absl::StatusOr<JobPage> List(const std::vector<v1::JobState>& states, const std::optional<std::string>& owner,
                               std::optional<int64_t> position, int page_size) const override;
  absl::StatusOr<std::vector<v1::Job>> Unfinished() const override;
  absl::StatusOr<int64_t> DeleteFinishedBefore(double end_time_s) override;
  absl::StatusOr<int64_t> Count() const override;

 private:
  SqliteJobStore(std::string path, sqlite3* db);
  absl::Status Exec(const char* sql) const;
  // One column of a job's row (NOT_FOUND for no such job or a NULL value).
  absl::StatusOr<std::string> Column(const char* column, const std::string& job_id) const;

  const std::string path_;
  mutable std::mutex mutex_;
  sqlite3* db_;  // Owned; guarded by mutex_.
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_SQLITE_JOB_STORE_H_
