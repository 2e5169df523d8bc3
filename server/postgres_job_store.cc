#include "server/postgres_job_store.h"

#include <libpq-fe.h>
#include <unistd.h>

#include <cstring>
#include <limits>
#include <random>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/util/status_macros.h"
#include "server/job_records.h"

namespace motionprior::server {
namespace {

// Bumped when the tables change. kMigrations[v] takes a version-v database to
// version v + 1, in one transaction with the version bump; a database from a
// newer server is refused.
constexpr int kSchemaVersion = 1;
constexpr const char* kMigrations[] = {
    // 0 -> 1: the jobs. Inputs are stored uncompressed (EXTERNAL): floats do
    // not compress, and TOAST would try on every insert.
    R"sql(
CREATE TABLE motionprior_jobs (
  seq              BIGSERIAL PRIMARY KEY,         -- submission order (List pages, Claim order)
  id               TEXT NOT NULL UNIQUE,
  state            INTEGER NOT NULL,
  owner            TEXT NOT NULL DEFAULT '',      -- the submitting principal (token_auth.h)
  request_id       TEXT,                          -- NULL when the client gave none
  end_time_s       DOUBLE PRECISION NOT NULL DEFAULT 0,  -- 0 while unfinished (retention)
  record           BYTEA NOT NULL,                -- motionprior.v1.Job, no latents
  input            BYTEA NOT NULL,                -- motionprior.v1.CompleteRequest
  result           BYTEA,                         -- motionprior.v1.Latents
  lease_holder     TEXT,                          -- the replica running it
  lease_expiry_s   DOUBLE PRECISION NOT NULL DEFAULT 0,  -- the database's clock
  cancel_requested BOOLEAN NOT NULL DEFAULT FALSE
);
ALTER TABLE motionprior_jobs ALTER COLUMN input SET STORAGE EXTERNAL;
CREATE UNIQUE INDEX motionprior_jobs_by_owner_request_id ON motionprior_jobs(owner, request_id)
  WHERE request_id IS NOT NULL;
CREATE INDEX motionprior_jobs_by_state ON motionprior_jobs(state, seq);
CREATE INDEX motionprior_jobs_by_owner ON motionprior_jobs(owner, seq);
CREATE INDEX motionprior_jobs_by_end_time ON motionprior_jobs(end_time_s) WHERE end_time_s > 0;
)sql",
};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == kSchemaVersion, "one migration per version step");

// Advisory lock keys (any two constants no other application is likely to use).
constexpr int64_t kMigrationLock = 0x6d70'6a6f'6273'0001;  // "mpjobs" 1
constexpr int64_t kRetentionLock = 0x6d70'6a6f'6273'0002;

constexpr const char* kNow = "extract(epoch from clock_timestamp())";

// "postgresql://user:secret@host/db?password=x" -> the same with "***".
std::string WithoutPassword(const std::string& url) {
  std::string shown = url;
  const size_t scheme = shown.find("://");
  const size_t at = shown.find('@');
  if (scheme != std::string::npos && at != std::string::npos) {
    const size_t colon = shown.find(':', scheme + 3);
    if (colon != std::string::npos && colon < at) shown.replace(colon + 1, at - colon - 1, "***");
  }
  for (size_t p = shown.find("password="); p != std::string::npos; p = shown.find("password=", p + 1)) {
    const size_t end = shown.find('&', p);
    shown.replace(p + 9, (end == std::string::npos ? shown.size() : end) - p - 9, "***");
  }
  return shown;
}

std::string NewReplicaName() {
  char host[256] = {};
  gethostname(host, sizeof(host) - 1);
  std::random_device random;
  return absl::StrFormat("%s:%d:%08x", host, static_cast<int>(getpid()), random());
}

uint64_t BigEndian(const char* bytes, int length) {
  uint64_t value = 0;
  for (int i = 0; i < length; ++i) value = (value << 8) | static_cast<unsigned char>(bytes[i]);
  return value;
}

}  // namespace

class PostgresJobStore::Params {
 public:
  Params& Text(std::string value) { return Add(std::move(value), 0); }
  Params& Int(int64_t value) { return Add(absl::StrCat(value), 0); }
  Params& Double(double value) { return Add(absl::StrFormat("%.17g", value), 0); }
  Params& Bool(bool value) { return Add(value ? "true" : "false", 0); }
  Params& Bytes(std::string value) { return Add(std::move(value), 1); }
  Params& Null() {
    values_.emplace_back();
    formats_.push_back(0);
    null_.push_back(true);
    return *this;
  }

  int size() const { return static_cast<int>(values_.size()); }
  // Pointers into this object: valid while it is alive and unchanged.
  std::vector<const char*> values() const {
    std::vector<const char*> out;
    for (size_t i = 0; i < values_.size(); ++i) out.push_back(null_[i] ? nullptr : values_[i].data());
    return out;
  }
  std::vector<int> lengths() const {
    std::vector<int> out;
    for (const std::string& v : values_) out.push_back(static_cast<int>(v.size()));
    return out;
  }
  const std::vector<int>& formats() const { return formats_; }

 private:
  Params& Add(std::string value, int format) {
    values_.push_back(std::move(value));
    formats_.push_back(format);
    null_.push_back(false);
    return *this;
  }
  std::vector<std::string> values_;
  std::vector<int> formats_;
  std::vector<bool> null_;
};

// A query's result in binary format, cleared at scope exit.
class PostgresJobStore::Result {
 public:
  explicit Result(PGresult* result) : result_(result) {}
  Result(Result&& other) noexcept : result_(std::exchange(other.result_, nullptr)) {}
  Result& operator=(Result&&) = delete;
  ~Result() { PQclear(result_); }

  int rows() const { return PQntuples(result_); }
  // Rows a command changed (UPDATE, DELETE).
  int64_t changed() const {
    int64_t n = 0;
    return absl::SimpleAtoi(PQcmdTuples(result_), &n) ? n : 0;
  }
  bool IsNull(int row, int column) const { return PQgetisnull(result_, row, column) != 0; }
  std::string Bytes(int row, int column) const {
    return std::string(PQgetvalue(result_, row, column), PQgetlength(result_, row, column));
  }
  // integer, bigint (binary: 4 or 8 bytes, big-endian).
  int64_t Int(int row, int column) const {
    const int length = PQgetlength(result_, row, column);
    const uint64_t bits = BigEndian(PQgetvalue(result_, row, column), length);
    return length == 4 ? static_cast<int32_t>(bits) : static_cast<int64_t>(bits);
  }
  bool Bool(int row, int column) const { return PQgetvalue(result_, row, column)[0] != 0; }

  bool ok() const {
    const ExecStatusType status = PQresultStatus(result_);
    return status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK;
  }
  std::string sqlstate() const {
    const char* state = PQresultErrorField(result_, PG_DIAG_SQLSTATE);
    return state != nullptr ? state : "";
  }
  std::string error() const {
    std::string message = result_ != nullptr ? PQresultErrorMessage(result_) : "out of memory";
    while (!message.empty() && message.back() == '\n') message.pop_back();
    return message;
  }

 private:
  PGresult* result_;
};

namespace {

// A job's row as Update, Claim and Modify write it: $1 id, $2 state, $3 end
// time (0 while unfinished), $4 record; further parameters follow from $5.
constexpr const char* kSetRecord = "UPDATE motionprior_jobs SET state = $2, end_time_s = $3, record = $4";

PostgresJobStore::Params RecordParams(const std::string& job_id, const v1::Job& record) {
  PostgresJobStore::Params params;
  params.Text(job_id)
      .Int(record.state())
      .Double(IsFinalJobState(record.state()) ? record.end_time_s() : 0.0)
      .Bytes(SerializedRecord(record));
  return params;
}

// The lease stays with a job that stays RUNNING and ends with any other state.
const std::string& KeepLeaseWhileRunning() {
  static const std::string sql =
      absl::StrCat(", lease_holder = CASE WHEN $2::integer = ", v1::JOB_STATE_RUNNING, " THEN lease_holder END",
                   ", lease_expiry_s = CASE WHEN $2::integer = ", v1::JOB_STATE_RUNNING,
                   " THEN lease_expiry_s ELSE 0 END");
  return sql;
}

}  // namespace

PostgresJobStore::PostgresJobStore(std::string url, std::string shown_url)
    : url_(std::move(url)), shown_url_(std::move(shown_url)), replica_(NewReplicaName()) {}

PostgresJobStore::~PostgresJobStore() {
  if (connection_ != nullptr) PQfinish(connection_);
}

absl::StatusOr<std::unique_ptr<JobStore>> PostgresJobStore::Open(const std::string& url) {
  std::unique_ptr<PostgresJobStore> store(new PostgresJobStore(url, WithoutPassword(url)));
  {
    std::lock_guard<std::mutex> lock(store->mutex_);
    MP_RETURN_IF_ERROR(store->Migrate());
  }
  return std::unique_ptr<JobStore>(std::move(store));
}

absl::Status PostgresJobStore::Connect() const {
  if (connection_ != nullptr && PQstatus(connection_) == CONNECTION_OK) return absl::OkStatus();
  if (connection_ != nullptr) PQfinish(connection_);
  // The URL's own settings win over these defaults (later keywords override).
  const char* keywords[] = {"connect_timeout", "application_name", "dbname", nullptr};
  const char* values[] = {"5", "motionprior-server", url_.c_str(), nullptr};
  connection_ = PQconnectdbParams(keywords, values, /*expand_dbname=*/1);
  if (PQstatus(connection_) == CONNECTION_OK) return absl::OkStatus();
  std::string message = connection_ != nullptr ? PQerrorMessage(connection_) : "out of memory";
  while (!message.empty() && message.back() == '\n') message.pop_back();
  return absl::UnavailableError(absl::StrCat(shown_url_, ": cannot connect to PostgreSQL: ", message));
}

absl::StatusOr<PostgresJobStore::Result> PostgresJobStore::Run(const char* what, const std::string& sql,
                                                               const Params& params) const {
  MP_RETURN_IF_ERROR(Connect());
  const std::vector<const char*> values = params.values();
  const std::vector<int> lengths = params.lengths();
  Result result(PQexecParams(connection_, sql.c_str(), params.size(), nullptr, values.data(), lengths.data(),
                             params.formats().data(), /*resultFormat=binary*/ 1));
  if (result.ok()) return result;
  const std::string message = absl::StrCat(shown_url_, ": ", what, ": PostgreSQL: ", result.error());
  const std::string state = result.sqlstate();
  // A lost connection (the server restarted or went away): the next call reconnects.
  if (PQstatus(connection_) != CONNECTION_OK || absl::StartsWith(state, "08") || absl::StartsWith(state, "57P")) {
    return absl::UnavailableError(message);
  }
  if (state == "23505") return absl::AlreadyExistsError(message);  // unique_violation
  if (state == "53100" || state == "53200" || state == "53300") {  // disk full, out of memory, too many connections
    return absl::ResourceExhaustedError(message);
  }
  if (state == "40001" || state == "40P01" || state == "55P03") return absl::AbortedError(message);
  if (absl::StartsWith(state, "42501") || absl::StartsWith(state, "28")) return absl::PermissionDeniedError(message);
  return absl::InternalError(message);
}

absl::StatusOr<PostgresJobStore::Result> PostgresJobStore::Run(const char* what, const std::string& sql) const {
  return Run(what, sql, Params());
}

absl::Status PostgresJobStore::Script(const char* what, const char* sql) const {
  MP_RETURN_IF_ERROR(Connect());
  Result result(PQexec(connection_, sql));  // Several statements: only the simple protocol takes them.
  if (result.ok()) return absl::OkStatus();
  return absl::InternalError(absl::StrCat(shown_url_, ": ", what, ": PostgreSQL: ", result.error()));
}

absl::Status PostgresJobStore::InTransaction(const std::function<absl::Status()>& body) const {
  MP_RETURN_IF_ERROR(Run("cannot begin a transaction", "BEGIN").status());
  absl::Status status = body();
  if (status.ok()) status = Run("cannot commit", "COMMIT").status();
  if (!status.ok() && connection_ != nullptr && PQstatus(connection_) == CONNECTION_OK) {
    (void)Run("cannot roll back", "ROLLBACK");
  }
  return status;
}

absl::Status PostgresJobStore::Migrate() {
  // One replica at a time: the others wait here and then find the work done.
  MP_RETURN_IF_ERROR(
      Run("cannot take the migration lock", "SELECT pg_advisory_lock($1)", Params().Int(kMigrationLock)).status());
  absl::Status status = InTransaction([&]() -> absl::Status {
    // Looked up first: CREATE TABLE IF NOT EXISTS needs the CREATE privilege even when the table exists, and a
    // role that only reads and writes rows must be able to start a migrated database.
    MP_ASSIGN_OR_RETURN(Result exists, Run("cannot look for the schema version table",
                                           "SELECT to_regclass('motionprior_schema') IS NOT NULL"));
    if (!exists.Bool(0, 0)) {
      MP_RETURN_IF_ERROR(Run("cannot create the schema version table",
                             "CREATE TABLE motionprior_schema (version INTEGER NOT NULL)")
                             .status());
    }
    MP_ASSIGN_OR_RETURN(Result version, Run("cannot read the schema version", "SELECT version FROM motionprior_schema"));
    int64_t found = 0;
    if (version.rows() == 0) {
      MP_RETURN_IF_ERROR(
          Run("cannot write the schema version", "INSERT INTO motionprior_schema VALUES (0)").status());
    } else {
      found = version.Int(0, 0);
    }
    if (found > kSchemaVersion) {
      return absl::FailedPreconditionError(absl::StrCat(shown_url_, ": job store schema version ", found,
                                                        " was written by a newer server (this one reads ",
                                                        kSchemaVersion, ")"));
    }
    for (int64_t from = found; from < kSchemaVersion; ++from) {
      MP_RETURN_IF_ERROR(Script("cannot migrate the schema", kMigrations[from]));
      MP_RETURN_IF_ERROR(Run("cannot write the schema version", "UPDATE motionprior_schema SET version = $1",
                             Params().Int(from + 1))
                             .status());
    }
    return absl::OkStatus();
  });
  (void)Run("cannot release the migration lock", "SELECT pg_advisory_unlock($1)", Params().Int(kMigrationLock));
  return status;
}

absl::Status PostgresJobStore::Insert(const v1::Job& record, const v1::CompleteRequest& input) {
  Params params;  // Serialized outside the lock: inputs reach tens of MB.
  params.Text(record.job_id()).Int(record.state()).Text(record.owner());
  if (record.request_id().empty()) {
    params.Null();
  } else {
    params.Text(record.request_id());
  }
  params.Double(IsFinalJobState(record.state()) ? record.end_time_s() : 0.0)
      .Bytes(SerializedRecord(record))
      .Bytes(SerializedMessage(input));
  std::lock_guard<std::mutex> lock(mutex_);
  absl::StatusOr<Result> inserted =
      Run("cannot store a new job",
          "INSERT INTO motionprior_jobs (id, state, owner, request_id, end_time_s, record, input) "
          "VALUES ($1, $2, $3, $4, $5, $6, $7)",
          params);
  if (absl::IsAlreadyExists(inserted.status())) {
    return absl::AlreadyExistsError(
        absl::StrCat("job ", record.job_id(), " or request_id \"", record.request_id(), "\" is already stored"));
  }
  return inserted.status();
}

absl::Status PostgresJobStore::Update(const v1::Job& record, const v1::Latents* result) {
  Params params = RecordParams(record.job_id(), record);
  params.Text(replica_).Bool(record.cancel_requested());
  if (result != nullptr) params.Bytes(SerializedMessage(*result));
  // Only the lease holder of a RUNNING job writes it; leaving RUNNING ends the lease.
  const std::string sql =
      absl::StrCat(kSetRecord, ", cancel_requested = cancel_requested OR $6", result != nullptr ? ", result = $7" : "",
                   KeepLeaseWhileRunning(), " WHERE id = $1 AND state = ", v1::JOB_STATE_RUNNING,
                   " AND lease_holder = $5");
  std::lock_guard<std::mutex> lock(mutex_);
  MP_ASSIGN_OR_RETURN(Result updated, Run("cannot update a job", sql, params));
  if (updated.changed() == 0) {
    return absl::NotFoundError(absl::StrCat("job ", record.job_id(), ": not held by this replica (", replica_,
                                            "): it ended, was deleted, or its lease expired and another replica "
                                            "took it"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> PostgresJobStore::Column(const char* column, const std::string& job_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  MP_ASSIGN_OR_RETURN(Result row, Run("cannot read a job",
                                      absl::StrCat("SELECT ", column, " FROM motionprior_jobs WHERE id = $1"),
                                      Params().Text(job_id)));
  if (row.rows() == 0) return absl::NotFoundError(absl::StrCat("job ", job_id, ": not found"));
  if (row.IsNull(0, 0)) return absl::NotFoundError(absl::StrCat("job ", job_id, ": no ", column, " stored"));
  return row.Bytes(0, 0);
}

absl::StatusOr<v1::Job> PostgresJobStore::Get(const std::string& job_id) const {
  MP_ASSIGN_OR_RETURN(std::string bytes, Column("record", job_id));
  return ParseStored<v1::Job>(bytes, shown_url_, job_id, "record");
}

absl::StatusOr<std::vector<v1::Job>> PostgresJobStore::Records(const Result& result, int id_column,
                                                               int record_column) const {
  std::vector<v1::Job> jobs;
  for (int row = 0; row < result.rows(); ++row) {
    MP_ASSIGN_OR_RETURN(v1::Job job, ParseStored<v1::Job>(result.Bytes(row, record_column), shown_url_,
                                                          result.Bytes(row, id_column), "record"));
    jobs.push_back(std::move(job));
  }
  return jobs;
}

absl::StatusOr<std::optional<v1::Job>> PostgresJobStore::FindByRequestId(const std::string& owner,
                                                                         const std::string& request_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  MP_ASSIGN_OR_RETURN(Result rows, Run("cannot look up a request id",
                                       "SELECT id, record FROM motionprior_jobs WHERE owner = $1 AND request_id = $2",
                                       Params().Text(owner).Text(request_id)));
  MP_ASSIGN_OR_RETURN(std::vector<v1::Job> jobs, Records(rows, 0, 1));
  if (jobs.empty()) return std::optional<v1::Job>();
  return std::optional<v1::Job>(std::move(jobs.front()));
}

absl::StatusOr<v1::CompleteRequest> PostgresJobStore::GetInput(const std::string& job_id) const {
  MP_ASSIGN_OR_RETURN(std::string bytes, Column("input", job_id));
  return ParseStored<v1::CompleteRequest>(bytes, shown_url_, job_id, "input");
}

absl::StatusOr<v1::Latents> PostgresJobStore::GetResult(const std::string& job_id) const {
  MP_ASSIGN_OR_RETURN(std::string bytes, Column("result", job_id));
  return ParseStored<v1::Latents>(bytes, shown_url_, job_id, "result");
}

absl::StatusOr<JobPage> PostgresJobStore::List(const std::vector<v1::JobState>& states,
                                               const std::optional<std::string>& owner,
                                               std::optional<int64_t> position, int page_size) const {
  Params params;
  params.Int(position.value_or(std::numeric_limits<int64_t>::max()));
  std::string sql = "SELECT seq, id, record FROM motionprior_jobs WHERE seq < $1";
  if (!states.empty()) absl::StrAppend(&sql, " AND state IN (", absl::StrJoin(states, ","), ")");
  if (owner.has_value()) {
    params.Text(*owner);
    absl::StrAppend(&sql, " AND owner = $", params.size());
  }
  params.Int(static_cast<int64_t>(page_size) + 1);  // One more tells whether a next page exists.
  absl::StrAppend(&sql, " ORDER BY seq DESC LIMIT $", params.size());
  std::lock_guard<std::mutex> lock(mutex_);
  MP_ASSIGN_OR_RETURN(Result rows, Run("cannot list jobs", sql, params));
  MP_ASSIGN_OR_RETURN(std::vector<v1::Job> jobs, Records(rows, 1, 2));
  JobPage page;
  if (static_cast<int>(jobs.size()) > page_size) {
    jobs.resize(page_size);
    page.next_position = rows.Int(page_size - 1, 0);
  }
  page.jobs = std::move(jobs);
  return page;
}

absl::StatusOr<std::vector<v1::Job>> PostgresJobStore::Unfinished() const {
  std::lock_guard<std::mutex> lock(mutex_);
  MP_ASSIGN_OR_RETURN(Result rows, Run("cannot list unfinished jobs",
                                       absl::StrCat("SELECT id, record FROM motionprior_jobs WHERE state IN (",
                                                    v1::JOB_STATE_QUEUED, ",", v1::JOB_STATE_RUNNING,
                                                    ") ORDER BY seq")));
  return Records(rows, 0, 1);
}

absl::StatusOr<int64_t> PostgresJobStore::DeleteFinishedBefore(double end_time_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  int64_t deleted = 0;
  MP_RETURN_IF_ERROR(InTransaction([&]() -> absl::Status {
    // Another replica is at it: it deletes the same rows.
    MP_ASSIGN_OR_RETURN(Result mine, Run("cannot take the retention lock", "SELECT pg_try_advisory_xact_lock($1)",
                                         Params().Int(kRetentionLock)));
    if (!mine.Bool(0, 0)) return absl::OkStatus();
    MP_ASSIGN_OR_RETURN(Result erased,
                        Run("cannot delete expired jobs",
                            "DELETE FROM motionprior_jobs WHERE end_time_s > 0 AND end_time_s <= $1",
                            Params().Double(end_time_s)));
    deleted = erased.changed();
    return absl::OkStatus();
  }));
  return deleted;
}

absl::StatusOr<int64_t> PostgresJobStore::Count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  MP_ASSIGN_OR_RETURN(Result count, Run("cannot count jobs", "SELECT COUNT(*) FROM motionprior_jobs"));
  return count.Int(0, 0);
}

absl::StatusOr<int64_t> PostgresJobStore::CountQueued() const {
  std::lock_guard<std::mutex> lock(mutex_);
  MP_ASSIGN_OR_RETURN(Result count, Run("cannot count queued jobs",
                                        absl::StrCat("SELECT COUNT(*) FROM motionprior_jobs WHERE state = ",
                                                     v1::JOB_STATE_QUEUED)));
  return count.Int(0, 0);
}

absl::StatusOr<std::optional<v1::Job>> PostgresJobStore::Claim(double lease_s, const ClaimDecision& decide) {
  const std::string find = absl::StrCat(
      "SELECT id, record, cancel_requested FROM motionprior_jobs WHERE state = ", v1::JOB_STATE_QUEUED,
      " OR (state = ", v1::JOB_STATE_RUNNING, " AND lease_expiry_s < ", kNow,
      ") ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED");
  const std::string take = absl::StrCat(
      kSetRecord, ", lease_holder = CASE WHEN $2::integer = ", v1::JOB_STATE_RUNNING, " THEN $5::text END",
      ", lease_expiry_s = CASE WHEN $2::integer = ", v1::JOB_STATE_RUNNING, " THEN ", kNow,
      " + $6::double precision ELSE 0 END WHERE id = $1");
  std::lock_guard<std::mutex> lock(mutex_);
  // Jobs `decide` ends (cancelled, out of attempts) do not take a worker: look further.
  while (true) {
    std::optional<v1::Job> claimed;
    bool found = false;
    MP_RETURN_IF_ERROR(InTransaction([&]() -> absl::Status {
      MP_ASSIGN_OR_RETURN(Result row, Run("cannot look for a queued job", find));
      if (row.rows() == 0) return absl::OkStatus();
      found = true;
      const std::string job_id = row.Bytes(0, 0);
      MP_ASSIGN_OR_RETURN(v1::Job job, ParseStored<v1::Job>(row.Bytes(0, 1), shown_url_, job_id, "record"));
      if (row.Bool(0, 2)) job.set_cancel_requested(true);
      v1::Job next = decide(std::move(job));
      MP_RETURN_IF_ERROR(
          Run("cannot claim a job", take, RecordParams(job_id, next).Text(replica_).Double(lease_s)).status());
      if (next.state() == v1::JOB_STATE_RUNNING) claimed = std::move(next);
      return absl::OkStatus();
    }));
    if (!found || claimed.has_value()) return claimed;
  }
}

absl::StatusOr<JobLease> PostgresJobStore::Renew(const v1::Job& record, double lease_s) {
  Params params;
  params.Text(record.job_id()).Bytes(SerializedRecord(record)).Double(lease_s).Text(replica_);
  std::lock_guard<std::mutex> lock(mutex_);
  MP_ASSIGN_OR_RETURN(Result renewed,
                      Run("cannot renew a lease",
                          absl::StrCat("UPDATE motionprior_jobs SET record = $2, lease_expiry_s = ", kNow,
                                       " + $3::double precision WHERE id = $1 AND state = ", v1::JOB_STATE_RUNNING,
                                       " AND lease_holder = $4 RETURNING cancel_requested"),
                          params));
  JobLease lease;
  lease.held = renewed.rows() == 1;
  lease.cancel_requested = lease.held && renewed.Bool(0, 0);
  return lease;
}

absl::StatusOr<v1::Job> PostgresJobStore::Modify(const std::string& job_id, const JobChange& change) {
  std::lock_guard<std::mutex> lock(mutex_);
  v1::Job out;
  MP_RETURN_IF_ERROR(InTransaction([&]() -> absl::Status {
    MP_ASSIGN_OR_RETURN(Result row, Run("cannot read a job",
                                        "SELECT record, cancel_requested FROM motionprior_jobs WHERE id = $1 "
                                        "FOR UPDATE",
                                        Params().Text(job_id)));
    if (row.rows() == 0) return absl::NotFoundError(absl::StrCat("job ", job_id, ": not found"));
    MP_ASSIGN_OR_RETURN(out, ParseStored<v1::Job>(row.Bytes(0, 0), shown_url_, job_id, "record"));
    if (row.Bool(0, 1)) out.set_cancel_requested(true);
    std::optional<v1::Job> next = change(out);
    if (!next.has_value()) return absl::OkStatus();
    MP_RETURN_IF_ERROR(Run("cannot update a job",
                           absl::StrCat(kSetRecord, ", cancel_requested = cancel_requested OR $5",
                                        KeepLeaseWhileRunning(), " WHERE id = $1"),
                           RecordParams(job_id, *next).Bool(next->cancel_requested()))
                           .status());
    out = std::move(*next);
    return absl::OkStatus();
  }));
  return out;
}

}  // namespace motionprior::server
