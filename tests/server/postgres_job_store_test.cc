// PostgresJobStore on a real PostgreSQL server (tests/support/postgres_server.h):
// the same record, input, result, list and request-id rules as SQLite; schema
// versions; and what replicas sharing one database rely on: a job is claimed
// by one replica only, even when many claim at once; only the lease holder
// writes a running job's end, and a finished job is never overwritten; an
// expired lease lets another replica take the job and the first one learns it
// lost it; progress and cancel requests travel through the database; a
// restarted database is reconnected to.
#include "server/postgres_job_store.h"

#include <gtest/gtest.h>
#include <libpq-fe.h>

#include <chrono>
#include <map>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "server/job_store.h"
#include "tests/server/stored_jobs.h"
#include "tests/support/postgres_server.h"

namespace motionprior {
namespace {

using server::JobStore;

using testing::Ids;
using testing::MakeInput;
using testing::MakeRecord;

// Claim as a worker would: RUNNING, one more attempt.
v1::Job Start(v1::Job job) {
  job.set_state(v1::JOB_STATE_RUNNING);
  job.set_attempts(job.attempts() + 1);
  return job;
}

class PostgresJobStoreTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (testing::PostgresServer::MissingReason()) return;
    absl::StatusOr<std::unique_ptr<testing::PostgresServer>> started = testing::PostgresServer::Start();
    ASSERT_TRUE(started.ok()) << started.status();
    server_ = started->release();
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
  }

  void SetUp() override {
    if (auto reason = testing::PostgresServer::MissingReason()) GTEST_SKIP() << *reason;
    ASSERT_NE(server_, nullptr);
    // A database of its own per test.
    const std::string name = absl::StrCat("t", ++databases_);
    PGconn* admin = PQconnectdb(server_->url().c_str());
    ASSERT_EQ(PQstatus(admin), CONNECTION_OK) << PQerrorMessage(admin);
    PGresult* created = PQexec(admin, absl::StrCat("CREATE DATABASE ", name).c_str());
    ASSERT_EQ(PQresultStatus(created), PGRES_COMMAND_OK) << PQerrorMessage(admin);
    PQclear(created);
    PQfinish(admin);
    url_ = absl::StrReplaceAll(server_->url(), {{"/motionprior?", absl::StrCat("/", name, "?")}});
  }

  std::unique_ptr<JobStore> Open() {
    absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(url_);
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? std::move(*store) : nullptr;
  }

  // Runs SQL on the test's database (what an operator or a newer server did).
  void Sql(const std::string& sql) {
    PGconn* conn = PQconnectdb(url_.c_str());
    ASSERT_EQ(PQstatus(conn), CONNECTION_OK) << PQerrorMessage(conn);
    PGresult* result = PQexec(conn, sql.c_str());
    EXPECT_EQ(PQresultStatus(result), PGRES_COMMAND_OK) << PQerrorMessage(conn);
    PQclear(result);
    PQfinish(conn);
  }

  static testing::PostgresServer* server_;
  static int databases_;
  std::string url_;
};
testing::PostgresServer* PostgresJobStoreTest::server_ = nullptr;
int PostgresJobStoreTest::databases_ = 0;

TEST_F(PostgresJobStoreTest, RecordsInputsResultsListsAndRequestIds) {
  std::unique_ptr<JobStore> store = Open();
  ASSERT_NE(store, nullptr);
  EXPECT_TRUE(store->shared());
  const v1::CompleteRequest input = MakeInput(40, 2000);  // ~1 MB of points
  const v1::JobState states[] = {v1::JOB_STATE_QUEUED, v1::JOB_STATE_SUCCEEDED, v1::JOB_STATE_RUNNING,
                                 v1::JOB_STATE_SUCCEEDED, v1::JOB_STATE_FAILED};
  for (int i = 0; i < 5; ++i) {
    v1::Job record = MakeRecord(absl::StrCat("j", i), states[i], i == 0 ? "req-1" : "");
    record.set_owner(i == 4 ? "bob" : "alice");
    ASSERT_TRUE(store->Insert(record, i == 0 ? input : MakeInput(1, 1)).ok());
  }
  EXPECT_EQ(store->GetInput("j0")->SerializeAsString(), input.SerializeAsString());
  EXPECT_TRUE(absl::IsNotFound(store->Get("nope").status()));
  EXPECT_TRUE(absl::IsNotFound(store->GetResult("j0").status()));

  v1::Job again = MakeRecord("x", v1::JOB_STATE_QUEUED, "req-1");
  again.set_owner("alice");
  EXPECT_TRUE(absl::IsAlreadyExists(store->Insert(again, MakeInput(1, 1))));
  again.set_owner("bob");  // Each owner's own ids.
  EXPECT_TRUE(store->Insert(again, MakeInput(1, 1)).ok());
  EXPECT_EQ((*store->FindByRequestId("alice", "req-1"))->job_id(), "j0");
  EXPECT_FALSE(store->FindByRequestId("", "req-1")->has_value());

  absl::StatusOr<server::JobPage> page = store->List({}, std::nullopt, std::nullopt, 4);
  ASSERT_TRUE(page.ok()) << page.status();
  EXPECT_EQ(Ids(page->jobs), (std::vector<std::string>{"x", "j4", "j3", "j2"}));
  ASSERT_TRUE(page->next_position.has_value());
  page = store->List({}, std::nullopt, page->next_position, 4);
  EXPECT_EQ(Ids(page->jobs), (std::vector<std::string>{"j1", "j0"}));
  EXPECT_FALSE(page->next_position.has_value());
  EXPECT_EQ(Ids(store->List({v1::JOB_STATE_SUCCEEDED}, std::nullopt, std::nullopt, 10)->jobs),
            (std::vector<std::string>{"j3", "j1"}));
  EXPECT_EQ(Ids(store->List({}, std::string("bob"), std::nullopt, 10)->jobs), (std::vector<std::string>{"x", "j4"}));
  EXPECT_EQ(Ids(*store->Unfinished()), (std::vector<std::string>{"j0", "j2", "x"}));
  EXPECT_EQ(*store->Count(), 6);
  EXPECT_EQ(*store->CountQueued(), 2);

  EXPECT_EQ(*store->DeleteFinishedBefore(1999), 0);
  EXPECT_EQ(*store->DeleteFinishedBefore(2000), 3);  // j1, j3, j4
  EXPECT_EQ(*store->Count(), 3);
}

TEST_F(PostgresJobStoreTest, SchemaIsVersionedAndANewerOneIsRefused) {
  ASSERT_NE(Open(), nullptr);
  ASSERT_NE(Open(), nullptr);  // Reopening finds it current.
  Sql("UPDATE motionprior_schema SET version = 99");
  absl::StatusOr<std::unique_ptr<JobStore>> newer = JobStore::Open(url_);
  ASSERT_FALSE(newer.ok());
  EXPECT_EQ(newer.status().code(), absl::StatusCode::kFailedPrecondition) << newer.status();
  EXPECT_NE(newer.status().message().find("newer server"), absl::string_view::npos) << newer.status();
}

// After the first start (a role that may create tables), replicas may run
// as a role that only reads and writes rows.
TEST_F(PostgresJobStoreTest, AMigratedDatabaseOpensForARoleWithoutCreate) {
  ASSERT_NE(Open(), nullptr);
  Sql("CREATE ROLE worker LOGIN; REVOKE CREATE ON SCHEMA public FROM PUBLIC; "
      "GRANT SELECT, INSERT, UPDATE, DELETE ON ALL TABLES IN SCHEMA public TO worker; "
      "GRANT USAGE ON ALL SEQUENCES IN SCHEMA public TO worker");
  url_ = absl::StrReplaceAll(url_, {{"user=motionprior", "user=worker"}});
  std::unique_ptr<JobStore> store = Open();
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->Insert(MakeRecord("j", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  absl::StatusOr<std::optional<v1::Job>> claimed = store->Claim(60, Start);
  ASSERT_TRUE(claimed.ok() && claimed->has_value()) << claimed.status();
}

TEST_F(PostgresJobStoreTest, UnreachableDatabasesAnswerUnavailableWithoutThePassword) {
  absl::StatusOr<std::unique_ptr<JobStore>> store =
      JobStore::Open("postgresql://someone:secret@127.0.0.1:1/nothing?connect_timeout=2");
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kUnavailable) << store.status();
  EXPECT_EQ(store.status().message().find("secret"), absl::string_view::npos) << store.status();
  EXPECT_NE(store.status().message().find("someone:***@127.0.0.1"), absl::string_view::npos) << store.status();
}

TEST_F(PostgresJobStoreTest, EachJobIsClaimedByOneReplicaEvenWhenManyClaimAtOnce) {
  std::unique_ptr<JobStore> a = Open(), b = Open();
  ASSERT_TRUE(a && b);
  constexpr int kJobs = 40;
  for (int i = 0; i < kJobs; ++i) {
    ASSERT_TRUE(a->Insert(MakeRecord(absl::StrCat("j", i), v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  }
  std::mutex mutex;
  std::map<std::string, int> claims;
  std::vector<std::thread> workers;
  for (JobStore* store : {a.get(), b.get(), a.get(), b.get()}) {
    workers.emplace_back([&, store] {
      while (true) {
        absl::StatusOr<std::optional<v1::Job>> job = store->Claim(60, Start);
        ASSERT_TRUE(job.ok()) << job.status();
        if (!job->has_value()) return;
        std::lock_guard<std::mutex> lock(mutex);
        ++claims[(*job)->job_id()];
      }
    });
  }
  for (std::thread& t : workers) t.join();
  ASSERT_EQ(claims.size(), static_cast<size_t>(kJobs));
  for (const auto& [id, count] : claims) EXPECT_EQ(count, 1) << id;
  EXPECT_EQ(*a->CountQueued(), 0);
  // Oldest first.
  ASSERT_TRUE(a->Insert(MakeRecord("late-1", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  ASSERT_TRUE(a->Insert(MakeRecord("late-2", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  EXPECT_EQ((*b->Claim(60, Start))->job_id(), "late-1");
}

TEST_F(PostgresJobStoreTest, OnlyTheLeaseHolderEndsARunningJobAndAnEndIsNeverOverwritten) {
  std::unique_ptr<JobStore> a = Open(), b = Open();
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->Insert(MakeRecord("j", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  absl::StatusOr<std::optional<v1::Job>> claimed = a->Claim(60, Start);
  ASSERT_TRUE(claimed.ok() && claimed->has_value());
  EXPECT_EQ((*claimed)->attempts(), 1);
  EXPECT_FALSE(b->Claim(60, Start)->has_value());  // Held: nothing for b.

  v1::Job done = **claimed;
  done.set_state(v1::JOB_STATE_SUCCEEDED);
  done.set_end_time_s(2000);
  v1::Latents result;
  result.set_duration_s(3.5);
  EXPECT_TRUE(absl::IsNotFound(b->Update(done, &result)));  // Not b's.
  ASSERT_TRUE(a->Update(done, &result).ok());
  EXPECT_DOUBLE_EQ(b->GetResult("j")->duration_s(), 3.5);
  v1::Job failed = done;
  failed.set_state(v1::JOB_STATE_FAILED);
  result.set_duration_s(9);
  EXPECT_TRUE(absl::IsNotFound(a->Update(failed, &result)));  // Final: kept as it is.
  EXPECT_EQ(b->Get("j")->state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_DOUBLE_EQ(b->GetResult("j")->duration_s(), 3.5);
  EXPECT_FALSE(a->Renew(done, 60)->held);
}

TEST_F(PostgresJobStoreTest, AnExpiredLeaseGoesToAnotherReplicaAndTheFirstLearnsItLostIt) {
  std::unique_ptr<JobStore> a = Open(), b = Open();
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->Insert(MakeRecord("j", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  v1::Job mine = **a->Claim(0.3, Start);
  v1::Job progressed = mine;
  progressed.mutable_progress()->set_iteration(17);
  absl::StatusOr<server::JobLease> lease = a->Renew(progressed, 0.3);
  ASSERT_TRUE(lease.ok()) << lease.status();
  EXPECT_TRUE(lease->held);
  EXPECT_EQ(b->Get("j")->progress().iteration(), 17);  // Progress through the database.
  EXPECT_FALSE(b->Claim(60, Start)->has_value());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  v1::JobState found_as = v1::JOB_STATE_UNSPECIFIED;
  absl::StatusOr<std::optional<v1::Job>> taken = b->Claim(60, [&](v1::Job found) {
    found_as = found.state();
    return Start(std::move(found));
  });
  ASSERT_TRUE(taken.ok() && taken->has_value()) << taken.status();
  EXPECT_EQ(found_as, v1::JOB_STATE_RUNNING);  // Found as its dead replica left it.
  EXPECT_EQ((*taken)->attempts(), 2);
  EXPECT_EQ((*taken)->progress().iteration(), 17);
  EXPECT_FALSE(a->Renew(progressed, 0.3)->held);
  v1::Job late = progressed;
  late.set_state(v1::JOB_STATE_SUCCEEDED);
  EXPECT_TRUE(absl::IsNotFound(a->Update(late)));  // The first replica cannot end it.
  EXPECT_TRUE(b->Renew(**taken, 60)->held);
}

TEST_F(PostgresJobStoreTest, ClaimEndsJobsItsDecisionEndsAndLooksFurther) {
  std::unique_ptr<JobStore> store = Open();
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->Insert(MakeRecord("doomed", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  ASSERT_TRUE(store->Insert(MakeRecord("fine", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  absl::StatusOr<std::optional<v1::Job>> claimed = store->Claim(60, [](v1::Job found) {
    if (found.job_id() == "doomed") {
      found.set_state(v1::JOB_STATE_FAILED);
      found.set_end_time_s(2000);
      return found;
    }
    return Start(std::move(found));
  });
  ASSERT_TRUE(claimed.ok() && claimed->has_value()) << claimed.status();
  EXPECT_EQ((*claimed)->job_id(), "fine");
  EXPECT_EQ(store->Get("doomed")->state(), v1::JOB_STATE_FAILED);
  EXPECT_FALSE(store->Claim(60, Start)->has_value());
}

TEST_F(PostgresJobStoreTest, ACancelThroughAnotherReplicaReachesTheHolderAtItsRenewal) {
  std::unique_ptr<JobStore> a = Open(), b = Open();
  ASSERT_TRUE(a && b);
  ASSERT_TRUE(a->Insert(MakeRecord("j", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  v1::Job mine = **a->Claim(60, Start);
  absl::StatusOr<v1::Job> asked = b->Modify("j", [](v1::Job current) -> std::optional<v1::Job> {
    current.set_cancel_requested(true);
    return current;
  });
  ASSERT_TRUE(asked.ok()) << asked.status();
  EXPECT_EQ(asked->state(), v1::JOB_STATE_RUNNING);
  absl::StatusOr<server::JobLease> lease = a->Renew(mine, 60);  // `mine` knows nothing of it...
  ASSERT_TRUE(lease.ok());
  EXPECT_TRUE(lease->held);
  EXPECT_TRUE(lease->cancel_requested);  // ...the database does.
  EXPECT_TRUE(absl::IsNotFound(b->Modify("nope", [](v1::Job j) { return std::optional<v1::Job>(j); }).status()));
}

TEST_F(PostgresJobStoreTest, ARestartedDatabaseIsReconnectedTo) {
  std::unique_ptr<JobStore> store = Open();
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->Insert(MakeRecord("j", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  ASSERT_TRUE(server_->Stop().ok());
  absl::StatusOr<v1::Job> down = store->Get("j");
  EXPECT_EQ(down.status().code(), absl::StatusCode::kUnavailable) << down.status();
  ASSERT_TRUE(server_->Resume().ok());
  absl::StatusOr<v1::Job> back = store->Get("j");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->state(), v1::JOB_STATE_QUEUED);
}

}  // namespace
}  // namespace motionprior
