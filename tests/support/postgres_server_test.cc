// A throwaway PostgreSQL server: start, connect with libpq, keep data across a
// restart, refuse connections while stopped.
#include "tests/support/postgres_server.h"

#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

namespace motionprior::testing {
namespace {

// A connection closed at scope exit.
struct Connection {
  explicit Connection(const std::string& url) : conn(PQconnectdb(url.c_str())) {}
  ~Connection() { PQfinish(conn); }
  bool ok() const { return PQstatus(conn) == CONNECTION_OK; }
  std::string error() const { return PQerrorMessage(conn); }
  PGconn* conn;
};

// Runs `sql`; the first column of the first row ("" when none), or a failure.
::testing::AssertionResult Exec(PGconn* conn, const std::string& sql, std::string* value = nullptr) {
  PGresult* result = PQexec(conn, sql.c_str());
  const ExecStatusType status = PQresultStatus(result);
  const bool ok = status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK;
  if (ok && value != nullptr) *value = PQntuples(result) > 0 ? PQgetvalue(result, 0, 0) : "";
  PQclear(result);
  if (ok) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << sql << ": " << PQerrorMessage(conn);
}

std::unique_ptr<PostgresServer> StartOrDie() {
  absl::StatusOr<std::unique_ptr<PostgresServer>> server = PostgresServer::Start();
  EXPECT_TRUE(server.ok()) << server.status();
  return server.ok() ? std::move(*server) : nullptr;
}

#define MP_SKIP_WITHOUT_POSTGRES()                                                              \
  if (const std::optional<std::string> reason = PostgresServer::MissingReason(); reason)         \
  GTEST_SKIP() << *reason

TEST(PostgresServerTest, KeepsRowsAcrossRestartAndRefusesWhileStopped) {
  MP_SKIP_WITHOUT_POSTGRES();
  const auto begin = std::chrono::steady_clock::now();
  std::unique_ptr<PostgresServer> server = StartOrDie();
  ASSERT_NE(server, nullptr);
  std::cout << "Start() took " << std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count()
            << " s; url " << server->url() << "\n";
  EXPECT_GT(server->pid(), 0);
  {
    Connection c(server->url());
    ASSERT_TRUE(c.ok()) << c.error();
    std::string user, database;
    ASSERT_TRUE(Exec(c.conn, "SELECT current_user", &user));
    ASSERT_TRUE(Exec(c.conn, "SELECT current_database()", &database));
    EXPECT_EQ(user, "motionprior");
    EXPECT_EQ(database, "motionprior");
    ASSERT_TRUE(Exec(c.conn, "CREATE TABLE jobs (id BIGINT PRIMARY KEY, state TEXT NOT NULL)"));
    ASSERT_TRUE(Exec(c.conn, "INSERT INTO jobs VALUES (7, 'queued')"));
    std::string state;
    ASSERT_TRUE(Exec(c.conn, "SELECT state FROM jobs WHERE id = 7", &state));
    EXPECT_EQ(state, "queued");
    // Only the unix socket.
    std::string listen;
    ASSERT_TRUE(Exec(c.conn, "SHOW listen_addresses", &listen));
    EXPECT_EQ(listen, "");
  }

  const pid_t first_pid = server->pid();
  ASSERT_TRUE(server->Restart().ok());
  EXPECT_GT(server->pid(), 0);
  EXPECT_NE(server->pid(), first_pid);
  {
    Connection c(server->url());
    ASSERT_TRUE(c.ok()) << c.error();
    std::string state;
    ASSERT_TRUE(Exec(c.conn, "SELECT state FROM jobs WHERE id = 7", &state));
    EXPECT_EQ(state, "queued");
  }

  // A connection open across Stop() breaks; new ones fail at once.
  Connection survivor(server->url());
  ASSERT_TRUE(survivor.ok()) << survivor.error();
  ASSERT_TRUE(server->Stop().ok());
  EXPECT_EQ(server->pid(), -1);
  EXPECT_TRUE(server->Stop().ok());  // again: nothing to do
  EXPECT_FALSE(Exec(survivor.conn, "SELECT 1"));
  const auto attempt = std::chrono::steady_clock::now();
  {
    Connection c(server->url() + "&connect_timeout=5");
    EXPECT_FALSE(c.ok());
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - attempt).count(), 1.0);

  ASSERT_TRUE(server->Resume().ok()) << server->Log();
  EXPECT_FALSE(server->Resume().ok());  // already running
  {
    Connection c(server->url());
    ASSERT_TRUE(c.ok()) << c.error();
    ASSERT_TRUE(Exec(c.conn, "INSERT INTO jobs VALUES (8, 'running')"));
  }
  // The broken connection comes back with PQreset.
  PQreset(survivor.conn);
  ASSERT_TRUE(survivor.ok()) << survivor.error();
  std::string count;
  ASSERT_TRUE(Exec(survivor.conn, "SELECT count(*) FROM jobs", &count));
  EXPECT_EQ(count, "2");
}

TEST(PostgresServerTest, ServersAreIndependentAndCleanUp) {
  MP_SKIP_WITHOUT_POSTGRES();
  std::unique_ptr<PostgresServer> a = StartOrDie();
  std::unique_ptr<PostgresServer> b = StartOrDie();
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  EXPECT_NE(a->url(), b->url());
  {
    Connection ca(a->url());
    Connection cb(b->url());
    ASSERT_TRUE(ca.ok()) << ca.error();
    ASSERT_TRUE(cb.ok()) << cb.error();
    ASSERT_TRUE(Exec(ca.conn, "CREATE TABLE only_in_a (x INT)"));
    EXPECT_FALSE(Exec(cb.conn, "SELECT * FROM only_in_a"));
  }
  const std::string dir = a->dir();
  const pid_t pid = a->pid();
  a.reset();
  EXPECT_FALSE(std::filesystem::exists(dir));
  EXPECT_NE(kill(pid, 0), 0);  // the postmaster is gone (and reaped)
}

}  // namespace
}  // namespace motionprior::testing
