// File: postgres_job_store.h
//
// PostgresJobStore: the job store in a PostgreSQL database that any number of
// motionprior-server replicas share (libpq). The database is the queue:
//
// - Claim takes the oldest QUEUED job, or a RUNNING one whose lease expired
//   (its replica died), with SELECT … FOR UPDATE SKIP LOCKED, so two replicas
//   never take the same job; the lease is a holder (this replica's id) and an
//   expiry on the database's clock, so the replicas' clocks do not matter.
// - Renew extends it while the job runs and stores its progress; Update (a
//   run's end, a release at shutdown) writes only while this replica holds the
//   lease and the job is RUNNING: a finished job is never overwritten, and a
//   replica that lost its lease cannot store a second result.
// - CancelJob through any replica sets the job's cancel_requested column; the
//   replica running it learns it at its next Renew.
// - Retention runs on one replica at a time (a transaction-level advisory
//   lock); schema migrations run under a session-level one at start.
//
// One connection behind a mutex. A lost connection (a restarted database) is
// reopened by the next call; calls meanwhile fail UNAVAILABLE.
#ifndef MOTIONPRIOR_SERVER_POSTGRES_JOB_STORE_H_
#define MOTIONPRIOR_SERVER_POSTGRES_JOB_STORE_H_

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "server/job_store.h"

struct pg_conn;
struct pg_result;

namespace motionprior::server {

class PostgresJobStore final : public JobStore {
 public:
  // `url`: a libpq connection URI (postgresql://user@host:port/database?…).
  static absl::StatusOr<std::unique_ptr<JobStore>> Open(const std::string& url);
  ~PostgresJobStore() override;
  PostgresJobStore(const PostgresJobStore&) = delete;
  PostgresJobStore& operator=(const PostgresJobStore&) = delete;

  const std::string& path() const override { return shown_url_; }
  bool shared() const override { return true; }
  // This process's lease holder name: host, pid and a random part.
  const std::string& replica() const { return replica_; }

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

  absl::StatusOr<std::optional<v1::Job>> Claim(double lease_s, const ClaimDecision& decide) override;
  absl::StatusOr<JobLease> Renew(const v1::Job& record, double lease_s) override;
  absl::StatusOr<v1::Job> Modify(const std::string& job_id, const JobChange& change) override;
  absl::StatusOr<int64_t> CountQueued() const override;

  // Query parameters (text, or binary for bytea) and a query's result.
  class Params;
  class Result;

 private:
  PostgresJobStore(std::string url, std::string shown_url);
  // The connection, reopened when it was lost. Caller holds mutex_.
  absl::Status Connect() const;
  // Runs one statement (binary results). Caller holds mutex_.
  absl::StatusOr<Result> Run(const char* what, const std::string& sql, const Params& params) const;
  absl::StatusOr<Result> Run(const char* what, const std::string& sql) const;
  // Runs statements separated by semicolons, without parameters. Caller holds mutex_.
  absl::Status Script(const char* what, const char* sql) const;
  // BEGIN, `body`, COMMIT; ROLLBACK when `body` or COMMIT fails. Caller holds mutex_.
  absl::Status InTransaction(const std::function<absl::Status()>& body) const;
  absl::Status Migrate();
  absl::StatusOr<std::string> Column(const char* column, const std::string& job_id) const;
  absl::StatusOr<std::vector<v1::Job>> Records(const Result& result, int id_column, int record_column) const;

  const std::string url_;
  const std::string shown_url_;
  const std::string replica_;
  mutable std::mutex mutex_;
  mutable pg_conn* connection_ = nullptr;  // Owned; guarded by mutex_.
};

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_POSTGRES_JOB_STORE_H_
