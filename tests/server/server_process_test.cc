// motionprior-server as a process: it refuses to start without its model
// (exit 1, a message naming the file), serves once loaded, and exits 0 after
// SIGTERM or SIGINT.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "client/motionprior_client.h"
#include "tests/server/server_process.h"
#include "tests/support/tiny_prior.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

// Health is polled every 50 ms for up to a minute: a server process on a
// loaded 2-core machine took ~15 s to start (libtorch loads cold), more than
// the 15 s this once allowed.
constexpr int kServingPolls = 1200;

namespace cl = ::motionprior::client;

using testing::FreePort;
using testing::ReadAll;
using testing::WaitExit;

pid_t StartServer(const std::vector<std::string>& args, const std::string& log) {
  return testing::StartProcess(MOTIONPRIOR_SERVER_BINARY, args, log);
}

// A token file line for `token`, hashed by the system's sha256sum.
std::string TokenLine(const std::string& token) {
  testing::TempDir scratch;
  EXPECT_EQ(testing::RunShell("printf %s '" + token + "' | sha256sum | cut -c1-64 > " + scratch.File("digest")), 0);
  std::string digest = ReadAll(scratch.File("digest"));
  digest.resize(64);
  return "sha256:" + digest + " ci read\n";
}

// The exit code of every program's table (docs/api.md): a missing file is 3.
TEST(ServerProcessTest, MissingCheckpointExitsWithAClearMessage) {
  testing::TempDir dir;
  const pid_t pid = StartServer({"--checkpoint", dir.File("none.ckpt"), "--address", "127.0.0.1:0"}, dir.File("log"));
  EXPECT_EQ(WaitExit(pid, 30), 3);
  const std::string log = ReadAll(dir.File("log"));
  EXPECT_NE(log.find(dir.File("none.ckpt") + ": not found"), std::string::npos) << log;
}

TEST(ServerProcessTest, BadConfigExitsWithCode2) {
  testing::TempDir dir;
  std::ofstream(dir.File("bad.json")) << R"({"limits": {"max_frame": 3}})";
  const pid_t pid = StartServer({"--config", dir.File("bad.json")}, dir.File("log"));
  EXPECT_EQ(WaitExit(pid, 30), 2);
  EXPECT_NE(ReadAll(dir.File("log")).find("max_frame"), std::string::npos);
}

class ServesUntilSignal : public ::testing::TestWithParam<int> {};

TEST_P(ServesUntilSignal, ServesThenExitsCleanly) {
  testing::TempDir dir;
  auto files = testing::WriteTinyPrior(dir.path(), 0);
  ASSERT_TRUE(files.ok()) << files.status();
  const int port = FreePort();
  std::ofstream(dir.File("server.json")) << "{\"address\": \"127.0.0.1:" << port << "\", \"workers\": 1, \"shutdown_grace_s\": 1}";
  const pid_t pid = StartServer({"--config", dir.File("server.json"), "--checkpoint", files->checkpoint,
                                 "--body_model", files->body_model, "--job-store", dir.File("jobs.sqlite")},
                                dir.File("log"));
  testing::KillAtScopeExit cleanup(pid);
  cl::ClientOptions options;
  options.target = "127.0.0.1:" + std::to_string(port);
  options.max_attempts = 1;
  auto client = cl::MotionPriorClient::Connect(options);
  ASSERT_TRUE(client.ok());
  bool serving = false;
  for (int i = 0; i < kServingPolls && !serving; ++i) {
    absl::StatusOr<cl::HealthStatus> h = (*client)->Health();
    serving = h.ok() && *h == cl::HealthStatus::kServing;
    if (!serving) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(serving) << ReadAll(dir.File("log"));
  absl::StatusOr<cl::ModelInfo> info = (*client)->GetModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->model_version, "test-tiny-1");
  ASSERT_EQ(kill(pid, GetParam()), 0);
  EXPECT_EQ(WaitExit(pid, 30), 0) << ReadAll(dir.File("log"));
  const std::string log = ReadAll(dir.File("log"));
  EXPECT_NE(log.find("shutting down"), std::string::npos) << log;
  EXPECT_NE(log.find("method=GetModelInfo"), std::string::npos) << log;
  EXPECT_NE(log.find("server stopped"), std::string::npos) << log;
  EXPECT_FALSE((*client)->Health().ok());
}

INSTANTIATE_TEST_SUITE_P(Signals, ServesUntilSignal, ::testing::Values(SIGTERM, SIGINT));

// SIGHUP re-reads the token file: a removed token is refused from then on,
// a new one accepted, and the server keeps serving.
TEST(ServerProcessTest, SighupReloadsTheTokenFile) {
  testing::TempDir dir;
  auto files = testing::WriteTinyPrior(dir.path(), 0);
  ASSERT_TRUE(files.ok()) << files.status();
  const int port = FreePort();
  std::ofstream(dir.File("tokens")) << TokenLine("old-token");
  const pid_t pid = StartServer({"--address", "127.0.0.1:" + std::to_string(port), "--workers", "1",
                                 "--checkpoint", files->checkpoint, "--body-model", files->body_model,
                                 "--job-store", dir.File("jobs.sqlite"), "--token-file", dir.File("tokens")},
                                dir.File("log"));
  testing::KillAtScopeExit cleanup(pid);
  auto connect = [port](const std::string& token) {
    cl::ClientOptions options;
    options.target = "127.0.0.1:" + std::to_string(port);
    options.max_attempts = 1;
    options.bearer_token = token;
    return std::move(*cl::MotionPriorClient::Connect(options));
  };
  auto old_client = connect("old-token");
  auto new_client = connect("new-token");
  bool serving = false;
  for (int i = 0; i < kServingPolls && !serving; ++i) {
    absl::StatusOr<cl::HealthStatus> h = old_client->Health();
    serving = h.ok() && *h == cl::HealthStatus::kServing;
    if (!serving) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(serving) << ReadAll(dir.File("log"));
  EXPECT_TRUE(old_client->GetModelInfo().ok());
  EXPECT_EQ(new_client->GetModelInfo().status().code(), absl::StatusCode::kUnauthenticated);

  std::ofstream(dir.File("tokens"), std::ios::trunc) << TokenLine("new-token");
  ASSERT_EQ(kill(pid, SIGHUP), 0);
  bool reloaded = false;
  for (int i = 0; i < 100 && !reloaded; ++i) {
    reloaded = ReadAll(dir.File("log")).find("token file") != std::string::npos;
    if (!reloaded) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_TRUE(reloaded) << ReadAll(dir.File("log"));
  EXPECT_EQ(old_client->GetModelInfo().status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_TRUE(new_client->GetModelInfo().ok());
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  EXPECT_EQ(WaitExit(pid, 30), 0) << ReadAll(dir.File("log"));
}

}  // namespace
}  // namespace motionprior
