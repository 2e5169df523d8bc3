// File: server_process.h
//
// motionprior-server as a child process for the process tests: start it with
// arguments (output to a log file), wait for it to exit (the log: ReadAll in
// tests/support/test_support.h).
#ifndef MOTIONPRIOR_TESTS_SERVER_SERVER_PROCESS_H_
#define MOTIONPRIOR_TESTS_SERVER_SERVER_PROCESS_H_

#include <sys/types.h>

#include <string>
#include <vector>

namespace motionprior::testing {

// A loopback port that was free a moment ago.
int FreePort();
// Starts `binary` with `args`, stdout and stderr to `log`; returns its pid.
pid_t StartProcess(const std::string& binary, const std::vector<std::string>& args, const std::string& log);
// The exit code (128 + signal when killed); -1 after SIGKILL at the timeout.
int WaitExit(pid_t pid, double timeout_s);

// Kills and reaps the child `pid` at scope exit if it still runs: a test that
// stops half-way (a failed ASSERT) leaves no server behind holding its port
// or job store for the tests after it.
class KillAtScopeExit {
 public:
  explicit KillAtScopeExit(pid_t pid) : pid_(pid) {}
  ~KillAtScopeExit();
  KillAtScopeExit(const KillAtScopeExit&) = delete;
  KillAtScopeExit& operator=(const KillAtScopeExit&) = delete;

 private:
  pid_t pid_;
};

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_SERVER_SERVER_PROCESS_H_
