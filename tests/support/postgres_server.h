// File: postgres_server.h
//
// A real, throwaway PostgreSQL server for the tests that need one (the
// PostgreSQL job store): Debian's initdb and postgres (apt install postgresql)
// run a fresh cluster in a short folder under /tmp, listening only on a unix
// socket in that folder, with trust authentication for the superuser role
// "motionprior", and a database "motionprior". Every Start() is independent,
// so tests may run in parallel.
//
// Example:
//   if (auto reason = PostgresServer::MissingReason()) GTEST_SKIP() << *reason;
//   absl::StatusOr<std::unique_ptr<PostgresServer>> pg = PostgresServer::Start();
//   ASSERT_TRUE(pg.ok()) << pg.status();
//   PGconn* conn = PQconnectdb((*pg)->url().c_str());
//
// As root (this machine, CI) initdb and postgres refuse to run, so they run as
// Debian's "postgres" system user, which then owns the folder. The server gets
// SIGINT (fast shutdown) if the thread that started it dies without the
// destructor (a crashed test), so no postmaster outlives its test.
// Binaries: $MOTIONPRIOR_POSTGRES_BIN when set, else the newest
// /usr/lib/postgresql/<version>/bin.
#ifndef MOTIONPRIOR_TESTS_SUPPORT_POSTGRES_SERVER_H_
#define MOTIONPRIOR_TESTS_SUPPORT_POSTGRES_SERVER_H_

#include <sys/types.h>

#include <memory>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace motionprior::testing {

class PostgresServer {
 public:
  // Why tests needing PostgreSQL must skip (no server binaries; running as
  // root without a "postgres" user), or nullopt when they can run.
  static std::optional<std::string> MissingReason();

  // initdb in a fresh folder, starts postgres, waits until it accepts
  // connections and creates the database "motionprior". Errors say which step
  // failed, with the tail of that step's log. Takes about a second.
  static absl::StatusOr<std::unique_ptr<PostgresServer>> Start();

  // Fast shutdown (SIGINT, wait), then removes the folder.
  ~PostgresServer();
  PostgresServer(const PostgresServer&) = delete;
  PostgresServer& operator=(const PostgresServer&) = delete;

  // A libpq connection URI for the database "motionprior" as user
  // "motionprior", e.g. "postgresql:///motionprior?host=%2Ftmp%2Fmp-pg-AbC123&port=23456&user=motionprior".
  // Valid across Stop()/Resume()/Restart().
  std::string url() const;
  // The folder holding data/, the socket and postgres.log.
  const std::string& dir() const { return dir_; }
  // The port number; it only names the socket file (.s.PGSQL.<port>).
  int port() const { return port_; }
  // The postmaster's pid; -1 while stopped.
  pid_t pid() const { return pid_; }
  // What the server has logged so far (all starts).
  std::string Log() const;

  // Fast shutdown, waiting for the postmaster to exit; OK when already stopped.
  // Clients fail to connect until Resume().
  absl::Status Stop();
  // Starts postgres again on the same data folder and socket and waits until
  // it accepts connections; FailedPrecondition when it is running.
  absl::Status Resume();
  // Stop() then Resume().
  absl::Status Restart();

 private:
  PostgresServer(std::string bin_dir, std::string dir, int port);
  absl::Status Launch();
  std::string LogTail() const;

  std::string bin_dir_;
  std::string dir_;
  int port_ = 0;
  pid_t pid_ = -1;
};

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_SUPPORT_POSTGRES_SERVER_H_
