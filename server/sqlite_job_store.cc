#include "server/sqlite_job_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <limits>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/util/status_macros.h"
#include "server/job_records.h"

namespace motionprior::server {
namespace {

// Bumped when the tables change; a store from a newer server is refused, an
// older one is migrated when opened (kMigrations).
constexpr int kSchemaVersion = 2;

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS jobs (
  seq        INTEGER PRIMARY KEY AUTOINCREMENT,  -- submission order (List pages)
  id         TEXT NOT NULL UNIQUE,
  state      INTEGER NOT NULL,
  request_id TEXT,                               -- NULL when the client gave none
  end_time_s REAL NOT NULL DEFAULT 0,            -- 0 while unfinished (retention)
  record     BLOB NOT NULL,                      -- motionprior.v1.Job, no latents
  input      BLOB NOT NULL,                      -- motionprior.v1.CompleteRequest
  result     BLOB,                               -- motionprior.v1.Latents
  owner      TEXT NOT NULL DEFAULT ''            -- the submitting principal (token_auth.h)
);
CREATE UNIQUE INDEX IF NOT EXISTS jobs_by_owner_request_id ON jobs(owner, request_id) WHERE request_id IS NOT NULL;
CREATE INDEX IF NOT EXISTS jobs_by_state ON jobs(state, seq);
CREATE INDEX IF NOT EXISTS jobs_by_owner ON jobs(owner, seq);
CREATE INDEX IF NOT EXISTS jobs_by_end_time ON jobs(end_time_s) WHERE end_time_s > 0;
)sql";

// kMigrations[v - 1] takes a version-v store to version v + 1; each runs in
// one transaction with the version bump.
constexpr const char* kMigrations[] = {
    // 1 -> 2: job owners. Jobs from before token auth belong to "" (what a
    // server without tokens serves), and request ids become each owner's own.
    R"sql(
ALTER TABLE jobs ADD COLUMN owner TEXT NOT NULL DEFAULT '';
DROP INDEX IF EXISTS jobs_by_request_id;
)sql",
};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == kSchemaVersion - 1, "one migration per version step");

// One prepared statement, finalized at scope exit.
class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql) : db_(db) {
    code_ = sqlite3_prepare_v2(db, sql.c_str(), static_cast<int>(sql.size()), &statement_, nullptr);
  }
  ~Statement() { sqlite3_finalize(statement_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  absl::Status status(const std::string& path) const {
    if (code_ == SQLITE_OK) return absl::OkStatus();
    return absl::InternalError(absl::StrCat(path, ": SQLite: ", sqlite3_errmsg(db_)));
  }
  void Bind(int index, int64_t value) { sqlite3_bind_int64(statement_, index, value); }
  void Bind(int index, double value) { sqlite3_bind_double(statement_, index, value); }
  void Bind(int index, const std::string& text) {
    sqlite3_bind_text(statement_, index, text.data(), static_cast<int>(text.size()), SQLITE_TRANSIENT);
  }
  void BindBlob(int index, const std::string& bytes) {
    sqlite3_bind_blob64(statement_, index, bytes.data(), bytes.size(), SQLITE_TRANSIENT);
  }
  void BindNull(int index) { sqlite3_bind_null(statement_, index); }
  // SQLITE_ROW, SQLITE_DONE or an error code.
  int Step() { return code_ = sqlite3_step(statement_); }
  int64_t Int(int column) const { return sqlite3_column_int64(statement_, column); }
  std::string Blob(int column) const {
    const void* data = sqlite3_column_blob(statement_, column);
    return data == nullptr ? std::string()
                           : std::string(static_cast<const char*>(data), sqlite3_column_bytes(statement_, column));
  }
  bool IsNull(int column) const { return sqlite3_column_type(statement_, column) == SQLITE_NULL; }

 private:
  sqlite3* db_;
  sqlite3_stmt* statement_ = nullptr;
  int code_ = SQLITE_OK;
};

absl::Status SqliteError(sqlite3* db, int code, const std::string& path, const char* what) {
  const std::string message = absl::StrCat(path, ": ", what, ": SQLite: ", sqlite3_errmsg(db));
  switch (code & 0xff) {
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return absl::DataLossError(message);
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return absl::FailedPreconditionError(
          absl::StrCat(message, " (is another motionprior-server using this job store?)"));
    case SQLITE_FULL:
    case SQLITE_IOERR:
      return absl::ResourceExhaustedError(message);
    case SQLITE_CANTOPEN:
    case SQLITE_PERM:
    case SQLITE_READONLY:
      return absl::PermissionDeniedError(message);
    default:
      return absl::InternalError(message);
  }
}

}  // namespace

SqliteJobStore::SqliteJobStore(std::string path, sqlite3* db) : path_(std::move(path)), db_(db) {}

SqliteJobStore::~SqliteJobStore() { sqlite3_close_v2(db_); }

absl::Status SqliteJobStore::Exec(const char* sql) const {
  char* error = nullptr;
  const int code = sqlite3_exec(db_, sql, nullptr, nullptr, &error);
  if (code == SQLITE_OK) return absl::OkStatus();
  sqlite3_free(error);
  return SqliteError(db_, code, path_, "cannot run a statement");
}

absl::StatusOr<std::unique_ptr<JobStore>> SqliteJobStore::Open(const std::string& path) {
  std::error_code error;
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, error);
  if (error) {
    return absl::PermissionDeniedError(absl::StrCat(path, ": cannot create the job store's folder: ", error.message()));
  }
  const std::string file = path.empty() ? ":memory:" : path;
  sqlite3* db = nullptr;
  const int code = sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  std::unique_ptr<SqliteJobStore> store(new SqliteJobStore(file, db));  // Closes `db` on every return below.
  if (code != SQLITE_OK) return SqliteError(db, code, path, "cannot open the job store");
  sqlite3_extended_result_codes(db, 1);
  // Exclusive locking before WAL: the WAL index then lives in heap memory and
  // the file stays locked by this process until it closes or dies.
  MP_RETURN_IF_ERROR(store->Exec("PRAGMA locking_mode=EXCLUSIVE; PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL;"));
  // Take the lock now (a read does it), so a second server fails here.
  MP_RETURN_IF_ERROR(store->Exec("BEGIN EXCLUSIVE; COMMIT;"));
  int64_t found = 0;
  {  // Finalized before the migrations: an open statement would lock the tables they change.
    Statement version(db, "PRAGMA user_version");
    MP_RETURN_IF_ERROR(version.status(path));
    if (version.Step() != SQLITE_ROW) return SqliteError(db, SQLITE_ERROR, path, "cannot read the schema version");
    found = version.Int(0);
  }
  if (found > kSchemaVersion) {
    return absl::FailedPreconditionError(absl::StrCat(path, ": job store schema version ", found,
                                                      " was written by a newer server (this one reads ",
                                                      kSchemaVersion, ")"));
  }
  // found == 0: a new file (the schema below creates everything).
  for (int64_t from = std::max<int64_t>(found, 1); found > 0 && from < kSchemaVersion; ++from) {
    MP_RETURN_IF_ERROR(store->Exec(absl::StrCat("BEGIN; ", kMigrations[from - 1], " PRAGMA user_version=", from + 1,
                                                "; COMMIT;")
                                       .c_str()));
  }
  MP_RETURN_IF_ERROR(store->Exec(kSchema));
  MP_RETURN_IF_ERROR(store->Exec(absl::StrCat("PRAGMA user_version=", kSchemaVersion).c_str()));
  return std::unique_ptr<JobStore>(std::move(store));
}

absl::Status SqliteJobStore::Insert(const v1::Job& record, const v1::CompleteRequest& input) {
  const std::string input_bytes = SerializedMessage(input);  // Outside the lock: inputs reach tens of MB.
  const std::string record_bytes = SerializedRecord(record);
  std::lock_guard<std::mutex> lock(mutex_);
  Statement insert(
      db_, "INSERT INTO jobs (id, state, request_id, end_time_s, record, input, owner) VALUES (?, ?, ?, ?, ?, ?, ?)");
  MP_RETURN_IF_ERROR(insert.status(path_));
  insert.Bind(1, record.job_id());
  insert.Bind(2, static_cast<int64_t>(record.state()));
  if (record.request_id().empty()) {
    insert.BindNull(3);
  } else {
    insert.Bind(3, record.request_id());
  }
  insert.Bind(4, IsFinalJobState(record.state()) ? record.end_time_s() : 0.0);
  insert.BindBlob(5, record_bytes);
  insert.BindBlob(6, input_bytes);
  insert.Bind(7, record.owner());
  const int code = insert.Step();
  if (code == SQLITE_DONE) return absl::OkStatus();
  if (code == SQLITE_CONSTRAINT_UNIQUE) {
    return absl::AlreadyExistsError(
        absl::StrCat("job ", record.job_id(), " or request_id \"", record.request_id(), "\" is already stored"));
  }
  return SqliteError(db_, code, path_, "cannot store a new job");
}

absl::Status SqliteJobStore::Update(const v1::Job& record, const v1::Latents* result) {
  const std::string record_bytes = SerializedRecord(record);
  const std::string result_bytes = result != nullptr ? SerializedMessage(*result) : std::string();
  std::lock_guard<std::mutex> lock(mutex_);
  Statement update(db_, result != nullptr
                            ? "UPDATE jobs SET state = ?, end_time_s = ?, record = ?, result = ? WHERE id = ?"
                            : "UPDATE jobs SET state = ?, end_time_s = ?, record = ? WHERE id = ?");
  MP_RETURN_IF_ERROR(update.status(path_));
  int index = 1;
  update.Bind(index++, static_cast<int64_t>(record.state()));
  update.Bind(index++, IsFinalJobState(record.state()) ? record.end_time_s() : 0.0);
  update.BindBlob(index++, record_bytes);
  if (result != nullptr) update.BindBlob(index++, result_bytes);
  update.Bind(index++, record.job_id());
  const int code = update.Step();
  if (code != SQLITE_DONE) return SqliteError(db_, code, path_, "cannot update a job");
  if (sqlite3_changes(db_) == 0) return absl::NotFoundError(absl::StrCat("job ", record.job_id(), ": not stored"));
  return absl::OkStatus();
}

absl::StatusOr<std::string> SqliteJobStore::Column(const char* column, const std::string& job_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement select(db_, absl::StrCat("SELECT ", column, " FROM jobs WHERE id = ?"));
  MP_RETURN_IF_ERROR(select.status(path_));
  select.Bind(1, job_id);
  const int code = select.Step();
  if (code == SQLITE_DONE) return absl::NotFoundError(absl::StrCat("job ", job_id, ": not found"));
  if (code != SQLITE_ROW) return SqliteError(db_, code, path_, "cannot read a job");
  if (select.IsNull(0)) return absl::NotFoundError(absl::StrCat("job ", job_id, ": no ", column, " stored"));
  return select.Blob(0);
}

absl::StatusOr<v1::Job> SqliteJobStore::Get(const std::string& job_id) const {
  MP_ASSIGN_OR_RETURN(std::string bytes, Column("record", job_id));
  return ParseStored<v1::Job>(bytes, path_, job_id, "record");
}

absl::StatusOr<std::optional<v1::Job>> SqliteJobStore::FindByRequestId(const std::string& owner,
                                                                 const std::string& request_id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement select(db_, "SELECT id, record FROM jobs WHERE owner = ? AND request_id = ?");
  MP_RETURN_IF_ERROR(select.status(path_));
  select.Bind(1, owner);
  select.Bind(2, request_id);
  const int code = select.Step();
  if (code == SQLITE_DONE) return std::optional<v1::Job>();
  if (code != SQLITE_ROW) return SqliteError(db_, code, path_, "cannot look up a request id");
  MP_ASSIGN_OR_RETURN(v1::Job job, ParseStored<v1::Job>(select.Blob(1), path_, select.Blob(0), "record"));
  return std::optional<v1::Job>(std::move(job));
}

absl::StatusOr<v1::CompleteRequest> SqliteJobStore::GetInput(const std::string& job_id) const {
  MP_ASSIGN_OR_RETURN(std::string bytes, Column("input", job_id));
  return ParseStored<v1::CompleteRequest>(bytes, path_, job_id, "input");
}

absl::StatusOr<v1::Latents> SqliteJobStore::GetResult(const std::string& job_id) const {
  MP_ASSIGN_OR_RETURN(std::string bytes, Column("result", job_id));
  return ParseStored<v1::Latents>(bytes, path_, job_id, "result");
}

absl::StatusOr<JobPage> SqliteJobStore::List(const std::vector<v1::JobState>& states,
                                       const std::optional<std::string>& owner, std::optional<int64_t> position,
                                       int page_size) const {
  std::string sql = "SELECT seq, id, record FROM jobs WHERE seq < ?";
  if (!states.empty()) absl::StrAppend(&sql, " AND state IN (", absl::StrJoin(states, ","), ")");
  if (owner.has_value()) absl::StrAppend(&sql, " AND owner = ?");
  absl::StrAppend(&sql, " ORDER BY seq DESC LIMIT ?");
  std::lock_guard<std::mutex> lock(mutex_);
  Statement select(db_, sql);
  MP_RETURN_IF_ERROR(select.status(path_));
  int index = 1;
  select.Bind(index++, position.value_or(std::numeric_limits<int64_t>::max()));
  if (owner.has_value()) select.Bind(index++, *owner);
  select.Bind(index++, static_cast<int64_t>(page_size) + 1);  // One more tells whether a next page exists.
  JobPage page;
  int64_t last_seq = 0;
  int code;
  while ((code = select.Step()) == SQLITE_ROW) {
    if (static_cast<int>(page.jobs.size()) == page_size) {
      page.next_position = last_seq;
      break;
    }
    last_seq = select.Int(0);
    MP_ASSIGN_OR_RETURN(v1::Job job, ParseStored<v1::Job>(select.Blob(2), path_, select.Blob(1), "record"));
    page.jobs.push_back(std::move(job));
  }
  if (code != SQLITE_ROW && code != SQLITE_DONE) return SqliteError(db_, code, path_, "cannot list jobs");
  return page;
}

absl::StatusOr<std::vector<v1::Job>> SqliteJobStore::Unfinished() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement select(db_, absl::StrCat("SELECT id, record FROM jobs WHERE state IN (", v1::JOB_STATE_QUEUED, ",",
                                     v1::JOB_STATE_RUNNING, ") ORDER BY seq"));
  MP_RETURN_IF_ERROR(select.status(path_));
  std::vector<v1::Job> jobs;
  int code;
  while ((code = select.Step()) == SQLITE_ROW) {
    MP_ASSIGN_OR_RETURN(v1::Job job, ParseStored<v1::Job>(select.Blob(1), path_, select.Blob(0), "record"));
    jobs.push_back(std::move(job));
  }
  if (code != SQLITE_DONE) return SqliteError(db_, code, path_, "cannot list unfinished jobs");
  return jobs;
}

absl::StatusOr<int64_t> SqliteJobStore::DeleteFinishedBefore(double end_time_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement erase(db_, "DELETE FROM jobs WHERE end_time_s > 0 AND end_time_s <= ?");
  MP_RETURN_IF_ERROR(erase.status(path_));
  erase.Bind(1, end_time_s);
  const int code = erase.Step();
  if (code != SQLITE_DONE) return SqliteError(db_, code, path_, "cannot delete expired jobs");
  return static_cast<int64_t>(sqlite3_changes(db_));
}

absl::StatusOr<int64_t> SqliteJobStore::Count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  Statement count(db_, "SELECT COUNT(*) FROM jobs");
  MP_RETURN_IF_ERROR(count.status(path_));
  if (count.Step() != SQLITE_ROW) return SqliteError(db_, SQLITE_ERROR, path_, "cannot count jobs");
  return count.Int(0);
}

}  // namespace motionprior::server
