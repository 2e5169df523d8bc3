#include "tests/support/postgres_server.h"

#include <fcntl.h>
#include <grp.h>
#include <libpq-fe.h>
#include <pwd.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"

namespace motionprior::testing {
namespace {

namespace fs = std::filesystem;

constexpr char kRole[] = "motionprior";
constexpr char kDatabase[] = "motionprior";
constexpr char kSystemUser[] = "postgres";
constexpr double kInitdbTimeoutS = 120;  // initdb --no-sync takes ~1 s; generous on a loaded machine
constexpr double kReadyTimeoutS = 60;    // until the postmaster accepts connections
constexpr double kStopTimeoutS = 30;     // fast shutdown, before SIGQUIT (immediate shutdown)
constexpr size_t kLogTailChars = 2000;

bool IsExecutable(const fs::path& path) { return access(path.c_str(), X_OK) == 0 && fs::is_regular_file(path); }

bool HasServerBinaries(const fs::path& bin) { return IsExecutable(bin / "initdb") && IsExecutable(bin / "postgres"); }

// The bin folder with initdb and postgres, or why there is none.
std::optional<std::string> FindBinDir(std::string* why) {
  if (const char* env = std::getenv("MOTIONPRIOR_POSTGRES_BIN"); env != nullptr && *env != '\0') {
    if (HasServerBinaries(env)) return std::string(env);
    *why = absl::StrCat("MOTIONPRIOR_POSTGRES_BIN=", env, " holds no executable initdb and postgres");
    return std::nullopt;
  }
  // The newest /usr/lib/postgresql/<major>/bin (majors compared as numbers).
  std::optional<std::string> best;
  long best_major = -1;
  std::error_code ec;
  for (const fs::directory_entry& entry : fs::directory_iterator("/usr/lib/postgresql", ec)) {
    const fs::path bin = entry.path() / "bin";
    const long major = std::strtol(entry.path().filename().c_str(), nullptr, 10);
    if (major > best_major && HasServerBinaries(bin)) {
      best = bin.string();
      best_major = major;
    }
  }
  if (!best) {
    *why = "PostgreSQL server binaries (initdb, postgres) not found under /usr/lib/postgresql/*/bin: apt install postgresql";
  }
  return best;
}

// Whose ids initdb and postgres run with: ours, or as root the postgres user's.
struct RunAs {
  bool switch_user = false;
  uid_t uid = 0;
  gid_t gid = 0;
};

std::optional<RunAs> ResolveRunAs(std::string* why) {
  RunAs run_as;
  if (geteuid() != 0) return run_as;
  const passwd* user = getpwnam(kSystemUser);
  if (user == nullptr) {
    *why = absl::StrCat("running as root, and initdb and postgres refuse to; there is no '", kSystemUser,
                        "' system user to run them as (Debian's postgresql package creates it): apt install postgresql");
    return std::nullopt;
  }
  run_as.switch_user = true;
  run_as.uid = user->pw_uid;
  run_as.gid = user->pw_gid;
  return run_as;
}

// Starts argv[0] with `argv` as `run_as`, in `cwd`, stdout and stderr appended
// to `log`; the child gets SIGINT should this thread die. Only
// async-signal-safe calls between fork and exec (the tests run gRPC threads).
pid_t Spawn(const std::vector<std::string>& args, const std::string& log, const std::string& cwd,
            const RunAs& run_as) {
  std::vector<char*> argv;
  for (const std::string& arg : args) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid != 0) return pid;  // the parent, or -1
  auto fail = [](const char* what) {
    const char* reason = strerror(errno);  // not strictly async-signal-safe, fine for a failing child
    (void)!write(STDERR_FILENO, what, strlen(what));
    (void)!write(STDERR_FILENO, ": ", 2);
    (void)!write(STDERR_FILENO, reason, strlen(reason));
    (void)!write(STDERR_FILENO, "\n", 1);
    _exit(127);
  };
  if (run_as.switch_user) {
    if (setgroups(1, &run_as.gid) != 0) fail("setgroups");
    if (setgid(run_as.gid) != 0) fail("setgid");
    if (setuid(run_as.uid) != 0) fail("setuid");
  }
  // After the id change, which clears the parent-death signal.
  if (prctl(PR_SET_PDEATHSIG, SIGINT) != 0) fail("prctl(PR_SET_PDEATHSIG)");
  if (getppid() != parent) _exit(127);  // the parent died already
  const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0600);
  if (fd < 0) fail("open log");
  dup2(fd, STDOUT_FILENO);
  dup2(fd, STDERR_FILENO);
  const int null_fd = open("/dev/null", O_RDONLY);
  if (null_fd >= 0) dup2(null_fd, STDIN_FILENO);
  // No inherited descriptors (a test's listening sockets) in the postmaster.
  if (syscall(SYS_close_range, 3U, ~0U, 0U) != 0) {
    for (int i = 3; i < 1024; ++i) close(i);
  }
  if (chdir(cwd.c_str()) != 0) fail("chdir");
  execv(argv[0], argv.data());
  fail(argv[0]);
  return -1;
}

// The exit status of `pid` (waitpid's), or nullopt when it still runs after `timeout_s`.
std::optional<int> WaitFor(pid_t pid, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (true) {
    int status = 0;
    const pid_t done = waitpid(pid, &status, WNOHANG);
    if (done == pid) return status;
    if (done < 0 && errno != EINTR) return -1;  // not our child any more
    if (std::chrono::steady_clock::now() > deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

std::string DescribeExit(int status) {
  if (WIFEXITED(status)) return absl::StrCat("exit code ", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return absl::StrCat("killed by signal ", WTERMSIG(status));
  return absl::StrCat("wait status ", status);
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string Tail(const std::string& path) {
  const std::string text = ReadText(path);
  const std::string tail = text.size() > kLogTailChars ? "..." + text.substr(text.size() - kLogTailChars) : text;
  return absl::StrCat("\n--- ", path, " ---\n", tail);
}

// RFC 3986 percent-encoding of everything but the unreserved characters.
std::string PercentEncode(const std::string& text) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (const unsigned char c : text) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~') {
      out += static_cast<char>(c);
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

// A port number for this instance. Only the socket file's name: the folder is
// unique, so clashes do no harm, but distinct numbers keep logs readable.
int NextPort() {
  static std::atomic<int> counter{0};
  return 20000 + static_cast<int>((static_cast<long>(getpid()) * 16 + counter++) % 40000);
}

}  // namespace

std::optional<std::string> PostgresServer::MissingReason() {
  std::string why;
  if (!FindBinDir(&why) || !ResolveRunAs(&why)) return why;
  return std::nullopt;
}

PostgresServer::PostgresServer(std::string bin_dir, std::string dir, int port)
    : bin_dir_(std::move(bin_dir)), dir_(std::move(dir)), port_(port) {}

absl::StatusOr<std::unique_ptr<PostgresServer>> PostgresServer::Start() {
  std::string why;
  const std::optional<std::string> bin_dir = FindBinDir(&why);
  if (!bin_dir) return absl::FailedPreconditionError(why);
  const std::optional<RunAs> run_as = ResolveRunAs(&why);
  if (!run_as) return absl::FailedPreconditionError(why);

  // Short, under /tmp: a unix socket path has at most ~107 characters.
  std::string pattern = "/tmp/mp-pg-XXXXXX";
  if (mkdtemp(pattern.data()) == nullptr) {
    return absl::InternalError(absl::StrCat("mkdtemp ", pattern, ": ", strerror(errno)));
  }
  std::unique_ptr<PostgresServer> server(new PostgresServer(*bin_dir, pattern, NextPort()));  // removes it on failure
  if (run_as->switch_user && chown(server->dir_.c_str(), run_as->uid, run_as->gid) != 0) {
    return absl::InternalError(absl::StrCat("chown ", server->dir_, " to ", kSystemUser, ": ", strerror(errno)));
  }

  const std::string initdb_log = server->dir_ + "/initdb.log";
  const pid_t initdb = Spawn({*bin_dir + "/initdb", "-D", server->dir_ + "/data", "-U", kRole, "--auth=trust",
                              "-E", "UTF8", "--locale=C", "--no-sync"},
                             initdb_log, server->dir_, *run_as);
  if (initdb < 0) return absl::InternalError(absl::StrCat("fork for initdb: ", strerror(errno)));
  const std::optional<int> initdb_status = WaitFor(initdb, kInitdbTimeoutS);
  if (!initdb_status) {
    kill(initdb, SIGKILL);
    waitpid(initdb, nullptr, 0);
    return absl::DeadlineExceededError(absl::StrCat("initdb ran past ", kInitdbTimeoutS, " s", Tail(initdb_log)));
  }
  if (*initdb_status != 0) {
    return absl::InternalError(absl::StrCat("initdb failed (", DescribeExit(*initdb_status), ")", Tail(initdb_log)));
  }

  if (absl::Status launched = server->Launch(); !launched.ok()) return launched;

  const std::string conninfo =
      absl::StrCat("host=", server->dir_, " port=", server->port_, " dbname=postgres user=", kRole);
  PGconn* conn = PQconnectdb(conninfo.c_str());
  absl::Status created;
  if (PQstatus(conn) != CONNECTION_OK) {
    created = absl::InternalError(absl::StrCat("connecting to the new server: ", PQerrorMessage(conn)));
  } else {
    PGresult* result = PQexec(conn, absl::StrCat("CREATE DATABASE ", kDatabase).c_str());
    if (PQresultStatus(result) != PGRES_COMMAND_OK) {
      created = absl::InternalError(absl::StrCat("CREATE DATABASE ", kDatabase, ": ", PQerrorMessage(conn)));
    }
    PQclear(result);
  }
  PQfinish(conn);
  if (!created.ok()) return absl::Status(created.code(), absl::StrCat(created.message(), server->LogTail()));
  return server;
}

absl::Status PostgresServer::Launch() {
  std::string why;
  const std::optional<RunAs> run_as = ResolveRunAs(&why);
  if (!run_as) return absl::FailedPreconditionError(why);
  const pid_t pid = Spawn({bin_dir_ + "/postgres", "-D", dir_ + "/data", "-k", dir_, "-p", std::to_string(port_),
                           "-c", "listen_addresses=",  // the unix socket only
                           "-c", "fsync=off", "-c", "synchronous_commit=off", "-c", "full_page_writes=off",
                           "-c", "shared_buffers=16MB"},
                          dir_ + "/postgres.log", dir_, *run_as);
  if (pid < 0) return absl::InternalError(absl::StrCat("fork for postgres: ", strerror(errno)));
  pid_ = pid;

  const std::string conninfo =
      absl::StrCat("host=", dir_, " port=", port_, " dbname=postgres user=", kRole, " connect_timeout=2");
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(kReadyTimeoutS);
  while (PQping(conninfo.c_str()) != PQPING_OK) {
    if (const std::optional<int> status = WaitFor(pid_, 0); status) {
      pid_ = -1;
      return absl::InternalError(absl::StrCat("postgres exited while starting (", DescribeExit(*status), ")",
                                              LogTail()));
    }
    if (std::chrono::steady_clock::now() > deadline) {
      const std::string tail = LogTail();
      (void)Stop();
      return absl::DeadlineExceededError(
          absl::StrCat("postgres accepted no connection within ", kReadyTimeoutS, " s", tail));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return absl::OkStatus();
}

PostgresServer::~PostgresServer() {
  (void)Stop();
  std::error_code ignored;
  fs::remove_all(dir_, ignored);
}

std::string PostgresServer::url() const {
  return absl::StrCat("postgresql:///", kDatabase, "?host=", PercentEncode(dir_), "&port=", port_, "&user=", kRole);
}

std::string PostgresServer::Log() const { return ReadText(dir_ + "/postgres.log"); }

std::string PostgresServer::LogTail() const { return Tail(dir_ + "/postgres.log"); }

absl::Status PostgresServer::Stop() {
  if (pid_ < 0) return absl::OkStatus();
  const pid_t pid = pid_;
  pid_ = -1;
  kill(pid, SIGINT);  // fast shutdown: abort transactions, disconnect clients, checkpoint
  if (WaitFor(pid, kStopTimeoutS)) return absl::OkStatus();
  kill(pid, SIGQUIT);  // immediate shutdown
  if (!WaitFor(pid, 5)) {
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
  }
  return absl::DeadlineExceededError(
      absl::StrCat("postgres (pid ", pid, ") ignored fast shutdown for ", kStopTimeoutS, " s", LogTail()));
}

absl::Status PostgresServer::Resume() {
  if (pid_ >= 0) return absl::FailedPreconditionError(absl::StrCat("postgres is running (pid ", pid_, ")"));
  return Launch();
}

absl::Status PostgresServer::Restart() {
  if (absl::Status stopped = Stop(); !stopped.ok()) return stopped;
  return Resume();
}

}  // namespace motionprior::testing
