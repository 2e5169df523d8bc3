// JobStore on a real SQLite file: records, inputs and results survive closing
// and reopening; paging and state filters; request-id uniqueness; expiry; a
// second server on the same file, a newer schema and a corrupt file are
// refused with clear errors.
#include "server/job_store.h"

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <fstream>

#include "tests/server/stored_jobs.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

using server::JobStore;

using testing::Ids;
using testing::MakeInput;
using testing::MakeRecord;

TEST(JobStoreTest, JobsInputsAndResultsSurviveReopening) {
  testing::TempDir dir;
  const std::string path = dir.File("sub/jobs.sqlite");  // The folder is created.
  const v1::CompleteRequest input = MakeInput(40, 2000);  // ~1 MB of points
  {
    absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(path);
    ASSERT_TRUE(store.ok()) << store.status();
    ASSERT_TRUE((*store)->Insert(MakeRecord("a", v1::JOB_STATE_QUEUED), input).ok());
    v1::Job done = MakeRecord("a", v1::JOB_STATE_SUCCEEDED);
    done.mutable_summary()->set_final_chamfer_mm(12.5);
    done.mutable_latents()->set_duration_s(99);  // Not stored in the record: the result is.
    v1::Latents result;
    result.set_duration_s(3.5);
    result.mutable_z()->add_shape(2);
    ASSERT_TRUE((*store)->Update(done, &result).ok());
    EXPECT_TRUE(absl::IsNotFound((*store)->Update(MakeRecord("nope", v1::JOB_STATE_FAILED))));
  }
  absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(path);
  ASSERT_TRUE(store.ok()) << store.status();
  absl::StatusOr<v1::Job> job = (*store)->Get("a");
  ASSERT_TRUE(job.ok()) << job.status();
  EXPECT_EQ(job->state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_DOUBLE_EQ(job->summary().final_chamfer_mm(), 12.5);
  EXPECT_FALSE(job->has_latents());
  absl::StatusOr<v1::Latents> result = (*store)->GetResult("a");
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_DOUBLE_EQ(result->duration_s(), 3.5);
  absl::StatusOr<v1::CompleteRequest> read_input = (*store)->GetInput("a");
  ASSERT_TRUE(read_input.ok());
  EXPECT_EQ(read_input->SerializeAsString(), input.SerializeAsString());
  EXPECT_TRUE(absl::IsNotFound((*store)->Get("b").status()));
  EXPECT_TRUE(absl::IsNotFound((*store)->GetResult("b").status()));
}

TEST(JobStoreTest, ListsNewestFirstWithStateFiltersAndPages) {
  testing::TempDir dir;
  absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(dir.File("jobs.sqlite"));
  ASSERT_TRUE(store.ok()) << store.status();
  const v1::JobState states[] = {v1::JOB_STATE_QUEUED, v1::JOB_STATE_SUCCEEDED, v1::JOB_STATE_RUNNING,
                                 v1::JOB_STATE_SUCCEEDED, v1::JOB_STATE_FAILED, v1::JOB_STATE_QUEUED,
                                 v1::JOB_STATE_SUCCEEDED};
  for (int i = 0; i < 7; ++i) {
    ASSERT_TRUE((*store)->Insert(MakeRecord(absl::StrCat("j", i), states[i]), MakeInput(1, 1)).ok());
  }
  absl::StatusOr<server::JobPage> page = (*store)->List({}, std::nullopt, std::nullopt, 3);
  ASSERT_TRUE(page.ok()) << page.status();
  EXPECT_EQ(Ids(page->jobs), (std::vector<std::string>{"j6", "j5", "j4"}));
  ASSERT_TRUE(page->next_position.has_value());
  page = (*store)->List({}, std::nullopt, page->next_position, 3);
  EXPECT_EQ(Ids(page->jobs), (std::vector<std::string>{"j3", "j2", "j1"}));
  page = (*store)->List({}, std::nullopt, page->next_position, 3);
  EXPECT_EQ(Ids(page->jobs), (std::vector<std::string>{"j0"}));
  EXPECT_FALSE(page->next_position.has_value());

  page = (*store)->List({v1::JOB_STATE_SUCCEEDED}, std::nullopt, std::nullopt, 2);
  EXPECT_EQ(Ids(page->jobs), (std::vector<std::string>{"j6", "j3"}));
  page = (*store)->List({v1::JOB_STATE_SUCCEEDED}, std::nullopt, page->next_position, 2);
  EXPECT_EQ(Ids(page->jobs), (std::vector<std::string>{"j1"}));
  EXPECT_FALSE(page->next_position.has_value());
  page = (*store)->List({v1::JOB_STATE_QUEUED, v1::JOB_STATE_RUNNING}, std::nullopt, std::nullopt, 10);
  EXPECT_EQ(Ids(page->jobs), (std::vector<std::string>{"j5", "j2", "j0"}));
  page = (*store)->List({v1::JOB_STATE_CANCELLED}, std::nullopt, std::nullopt, 10);
  EXPECT_TRUE(page->jobs.empty());

  absl::StatusOr<std::vector<v1::Job>> unfinished = (*store)->Unfinished();
  ASSERT_TRUE(unfinished.ok());
  EXPECT_EQ(Ids(*unfinished), (std::vector<std::string>{"j0", "j2", "j5"}));  // oldest first
}

TEST(JobStoreTest, RequestIdsAreUniqueAndExpiredJobsAreDeleted) {
  testing::TempDir dir;
  absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(dir.File("jobs.sqlite"));
  ASSERT_TRUE(store.ok()) << store.status();
  ASSERT_TRUE((*store)->Insert(MakeRecord("a", v1::JOB_STATE_QUEUED, "req-1"), MakeInput(1, 1)).ok());
  ASSERT_TRUE((*store)->Insert(MakeRecord("b", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());
  ASSERT_TRUE((*store)->Insert(MakeRecord("c", v1::JOB_STATE_QUEUED), MakeInput(1, 1)).ok());  // empty ids don't clash
  EXPECT_TRUE(absl::IsAlreadyExists((*store)->Insert(MakeRecord("d", v1::JOB_STATE_QUEUED, "req-1"), MakeInput(1, 1))));
  EXPECT_TRUE(absl::IsAlreadyExists((*store)->Insert(MakeRecord("a", v1::JOB_STATE_QUEUED), MakeInput(1, 1))));
  absl::StatusOr<std::optional<v1::Job>> found = (*store)->FindByRequestId("", "req-1");
  ASSERT_TRUE(found.ok() && found->has_value());
  EXPECT_EQ((*found)->job_id(), "a");
  EXPECT_FALSE((*store)->FindByRequestId("", "req-2")->has_value());

  v1::Job old_end = MakeRecord("a", v1::JOB_STATE_CANCELLED, "req-1");
  old_end.set_end_time_s(100);
  ASSERT_TRUE((*store)->Update(old_end).ok());
  v1::Job new_end = MakeRecord("b", v1::JOB_STATE_FAILED);
  new_end.set_end_time_s(300);
  ASSERT_TRUE((*store)->Update(new_end).ok());
  absl::StatusOr<int64_t> deleted = (*store)->DeleteFinishedBefore(200);
  ASSERT_TRUE(deleted.ok());
  EXPECT_EQ(*deleted, 1);  // "a"; "b" ended later, "c" never ended
  EXPECT_TRUE(absl::IsNotFound((*store)->Get("a").status()));
  EXPECT_TRUE((*store)->Get("b").ok());
  EXPECT_TRUE((*store)->Get("c").ok());
  EXPECT_EQ(*(*store)->Count(), 2);
  EXPECT_TRUE((*store)->Insert(MakeRecord("e", v1::JOB_STATE_QUEUED, "req-1"), MakeInput(1, 1)).ok());  // free again
}

TEST(JobStoreTest, RequestIdsAndListsAreEachOwnersOwn) {
  testing::TempDir dir;
  absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(dir.File("jobs.sqlite"));
  ASSERT_TRUE(store.ok()) << store.status();
  v1::Job alices = MakeRecord("a", v1::JOB_STATE_QUEUED, "req-1");
  alices.set_owner("alice");
  v1::Job bobs = MakeRecord("b", v1::JOB_STATE_QUEUED, "req-1");
  bobs.set_owner("bob");
  ASSERT_TRUE((*store)->Insert(alices, MakeInput(1, 1)).ok());
  ASSERT_TRUE((*store)->Insert(bobs, MakeInput(1, 1)).ok());  // The same id, another owner: no clash.
  v1::Job again = MakeRecord("c", v1::JOB_STATE_QUEUED, "req-1");
  again.set_owner("alice");
  EXPECT_TRUE(absl::IsAlreadyExists((*store)->Insert(again, MakeInput(1, 1))));
  EXPECT_EQ((*(*store)->FindByRequestId("bob", "req-1"))->job_id(), "b");
  EXPECT_FALSE((*store)->FindByRequestId("", "req-1")->has_value());
  absl::StatusOr<server::JobPage> page = (*store)->List({}, std::string("alice"), std::nullopt, 10);
  ASSERT_TRUE(page.ok()) << page.status();
  ASSERT_EQ(page->jobs.size(), 1u);
  EXPECT_EQ(page->jobs[0].job_id(), "a");
  EXPECT_EQ(page->jobs[0].owner(), "alice");
  EXPECT_EQ((*store)->List({}, std::nullopt, std::nullopt, 10)->jobs.size(), 2u);
}

// A store written before job owners (schema 1) opens as schema 2: its jobs
// are kept, belong to "" and its request ids still deduplicate.
TEST(JobStoreTest, MigratesASchemaOneStore) {
  testing::TempDir dir;
  const std::string path = dir.File("jobs.sqlite");
  v1::Job old = MakeRecord("old", v1::JOB_STATE_QUEUED, "req-old");
  std::string record;
  old.SerializeToString(&record);
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    const std::string schema_one = R"sql(
      CREATE TABLE jobs (seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE, state INTEGER NOT NULL,
                         request_id TEXT, end_time_s REAL NOT NULL DEFAULT 0, record BLOB NOT NULL,
                         input BLOB NOT NULL, result BLOB);
      CREATE UNIQUE INDEX jobs_by_request_id ON jobs(request_id) WHERE request_id IS NOT NULL;
      PRAGMA user_version=1;)sql";
    ASSERT_EQ(sqlite3_exec(db, schema_one.c_str(), nullptr, nullptr, nullptr), SQLITE_OK) << sqlite3_errmsg(db);
    sqlite3_stmt* insert = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "INSERT INTO jobs (id, state, request_id, record, input) VALUES "
                                     "('old', 1, 'req-old', ?, x'')", -1, &insert, nullptr), SQLITE_OK);
    sqlite3_bind_blob(insert, 1, record.data(), static_cast<int>(record.size()), SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(insert), SQLITE_DONE);
    sqlite3_finalize(insert);
    sqlite3_close(db);
  }
  {
    absl::StatusOr<std::unique_ptr<JobStore>> store = JobStore::Open(path);
    ASSERT_TRUE(store.ok()) << store.status();
    EXPECT_EQ((*store)->Get("old")->job_id(), "old");
    EXPECT_EQ((*(*store)->FindByRequestId("", "req-old"))->job_id(), "old");
    EXPECT_TRUE(absl::IsAlreadyExists((*store)->Insert(MakeRecord("new", v1::JOB_STATE_QUEUED, "req-old"),
                                                       MakeInput(1, 1))));
    v1::Job alices = MakeRecord("new", v1::JOB_STATE_QUEUED, "req-old");
    alices.set_owner("alice");
    EXPECT_TRUE((*store)->Insert(alices, MakeInput(1, 1)).ok());
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* version = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &version, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(version), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(version, 0), 2);
  sqlite3_finalize(version);
  sqlite3_close(db);
}

TEST(JobStoreTest, RefusesASecondServerANewerSchemaAndCorruptFiles) {
  testing::TempDir dir;
  const std::string path = dir.File("jobs.sqlite");
  {
    absl::StatusOr<std::unique_ptr<JobStore>> first = JobStore::Open(path);
    ASSERT_TRUE(first.ok()) << first.status();
    absl::StatusOr<std::unique_ptr<JobStore>> second = JobStore::Open(path);
    ASSERT_FALSE(second.ok());
    EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition) << second.status();
    EXPECT_NE(second.status().message().find("another motionprior-server"), absl::string_view::npos);
  }
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "PRAGMA user_version=99", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  absl::StatusOr<std::unique_ptr<JobStore>> newer = JobStore::Open(path);
  ASSERT_FALSE(newer.ok());
  EXPECT_NE(newer.status().message().find("newer server"), absl::string_view::npos) << newer.status();

  std::ofstream(dir.File("garbage.sqlite")) << std::string(8192, 'x');
  absl::StatusOr<std::unique_ptr<JobStore>> garbage = JobStore::Open(dir.File("garbage.sqlite"));
  ASSERT_FALSE(garbage.ok());
  EXPECT_EQ(garbage.status().code(), absl::StatusCode::kDataLoss) << garbage.status();
  EXPECT_NE(garbage.status().message().find("garbage.sqlite"), absl::string_view::npos);
}

}  // namespace
}  // namespace motionprior
