#include "server/job_store.h"

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "server/postgres_job_store.h"
#include "server/sqlite_job_store.h"

namespace motionprior::server {

absl::StatusOr<std::unique_ptr<JobStore>> JobStore::Open(const std::string& location) {
  if (absl::StartsWith(location, "postgresql://") || absl::StartsWith(location, "postgres://")) {
    return PostgresJobStore::Open(location);
  }
  return SqliteJobStore::Open(std::string(absl::StripPrefix(location, "sqlite:")));
}

namespace {
absl::Status OnlyShared(const JobStore& store, const char* what) {
  return absl::UnimplementedError(
      absl::StrCat(store.path(), ": ", what, " is for job stores that replicas share (PostgreSQL)"));
}
}  // namespace

absl::StatusOr<std::optional<v1::Job>> JobStore::Claim(double, const ClaimDecision&) {
  return OnlyShared(*this, "Claim");
}
absl::StatusOr<JobLease> JobStore::Renew(const v1::Job&, double) { return OnlyShared(*this, "Renew"); }
absl::StatusOr<v1::Job> JobStore::Modify(const std::string&, const JobChange&) { return OnlyShared(*this, "Modify"); }
absl::StatusOr<int64_t> JobStore::CountQueued() const { return OnlyShared(*this, "CountQueued"); }

}  // namespace motionprior::server
