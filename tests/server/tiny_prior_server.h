// File: tiny_prior_server.h
//
// The fixture of the tests that talk to a real server in-process: a
// motionprior::server::MotionPriorServer on an ephemeral loopback port
// holding the tiny trained prior of tiny_prior.h (and, when asked, a tiny
// learned sequence prior), loaded exactly as the shipped model is.
//
//   static void SetUpTestSuite() {
//     testing::TinyPriorServerOptions options;
//     options.config.limits.max_frames = 100;
//     auto started = testing::TinyPriorServer::Start(options);
//     ASSERT_TRUE(started.ok()) << started.status();
//     server_ = started->release();  // server_->dir(): the suite's scratch folder
//   }
#ifndef MOTIONPRIOR_TESTS_SERVER_TINY_PRIOR_SERVER_H_
#define MOTIONPRIOR_TESTS_SERVER_TINY_PRIOR_SERVER_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "core/model/prior_runtime.h"
#include "server/server.h"
#include "server/server_config.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_prior.h"

namespace motionprior::testing {

struct TinyPriorServerOptions {
  // The server's configuration; Start binds 127.0.0.1:0 (an ephemeral port)
  // whatever `config.address` says.
  server::ServerConfig config = [] {
    server::ServerConfig c;
    c.log_level = "warn";
    return c;
  }();
  // Adam steps the tiny prior is trained for before it is saved.
  int adam_steps = 2;
  // Also fit and load a tiny learned sequence prior (Sample's "learned").
  bool sequence_prior = false;
  // A file name in dir() for the SQLite job store (empty: config's store).
  std::string job_store_file;
};

// What the job-running tests share: one worker and one libtorch thread,
// completion without an initialization encoder (the tiny prior has none),
// the job store a file in dir().
inline TinyPriorServerOptions JobServerOptions() {
  TinyPriorServerOptions options;
  options.config.workers = 1;
  options.config.torch_threads = 1;
  options.config.completion.init_encoder = "";
  options.job_store_file = "jobs.sqlite";
  return options;
}

class TinyPriorServer {
 public:
  // Writes the checkpoint (and sequence prior) into a fresh folder, starts
  // the server and loads the model into it.
  static absl::StatusOr<std::unique_ptr<TinyPriorServer>> Start(const TinyPriorServerOptions& options = {});

  int port() const { return server_->port(); }
  // "127.0.0.1:<port>", for clients and the CLI's --target.
  std::string target() const { return "127.0.0.1:" + std::to_string(port()); }
  const TinyPriorFiles& files() const { return files_; }
  const model::MotionPriorRuntime& runtime() const { return *runtime_; }
  server::MotionPriorServer& server() { return *server_; }
  // The test's scratch folder (the model files are in it), removed with the
  // fixture after the server has stopped.
  const TempDir& dir() const { return dir_; }

 private:
  TinyPriorServer() = default;

  TempDir dir_;
  TinyPriorFiles files_;
  std::shared_ptr<const model::MotionPriorRuntime> runtime_;
  std::unique_ptr<server::MotionPriorServer> server_;
};

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_SERVER_TINY_PRIOR_SERVER_H_
