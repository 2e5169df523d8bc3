// File: server.h
//
// MotionPriorServer: the gRPC server around MotionPriorService and
// CompletionService (completion jobs), with the grpc.health.v1 service and
// server reflection.
//
// Life cycle (RunServer does all of it; tests drive the steps):
//   Start(config)   open the job store (resuming its unfinished jobs), listen;
//                   health NOT_SERVING; RPCs answer UNAVAILABLE
//   SetModel(rt)    load the completer (with the init encoder when its file
//                   exists), start the completion workers; health SERVING
//                   (overall "", "motionprior.v1.MotionPrior" and
//                   "motionprior.v1.MotionCompletion")
//   Shutdown(grace) health NOT_SERVING, stop accepting, let running calls and
//                   jobs finish for `grace`, then cancel what is left (jobs
//                   stay queued in the store and run after the restart)
#ifndef MOTIONPRIOR_SERVER_SERVER_H_
#define MOTIONPRIOR_SERVER_SERVER_H_

#include <grpcpp/server.h>

#include <memory>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/model/prior_runtime.h"
#include "server/completion_service.h"
#include "server/job_manager.h"
#include "server/job_store.h"
#include "server/metrics_http_server.h"
#include "server/motion_prior_service.h"
#include "server/reflection_service.h"
#include "server/server_config.h"
#include "server/server_metrics.h"
#include "server/token_auth.h"
#include "server/work_limiter.h"

namespace motionprior::server {

inline constexpr char kServiceName[] = "motionprior.v1.MotionPrior";

class MotionPriorServer {
 public:
  static absl::StatusOr<std::unique_ptr<MotionPriorServer>> Start(const ServerConfig& config);
  ~MotionPriorServer();  // Shuts down (grace 0) if still running.

  // The port actually bound (useful with port 0).
  int port() const { return port_; }
  // The metrics endpoint's port (0: none configured).
  int metrics_port() const { return metrics_http_ != nullptr ? metrics_http_->port() : 0; }
  void SetModel(std::shared_ptr<const model::MotionPriorRuntime> runtime);
  // Re-reads the token file (SIGHUP); a no-op without one.
  void ReloadTokens();
  void Shutdown(double grace_s);
  // Blocks until Shutdown (from another thread) has finished.
  void Wait();

 private:
  MotionPriorServer(const ServerConfig& config, std::unique_ptr<TokenAuthenticator> auth);

  ServerConfig config_;
  // Counted into by the gRPC server and the jobs: outlives both.
  std::unique_ptr<ServerMetrics> metrics_ = std::make_unique<ServerMetrics>();
  std::unique_ptr<TokenAuthenticator> auth_;  // Before the services, which point to it.
  WorkLimiter limiter_;
  MotionPriorService service_;
  // Declared before server_: the grpc::Server goes first, then the services
  // it calls, then the jobs and their store.
  std::unique_ptr<JobStore> job_store_;
  std::unique_ptr<JobManager> jobs_;
  std::unique_ptr<CompletionService> completion_service_;
  std::unique_ptr<ReflectionService> reflection_;
  std::unique_ptr<grpc::Server> server_;
  // Last: it reads the limiter and the jobs at every scrape, so it goes first.
  std::unique_ptr<MetricsHttpServer> metrics_http_;
  int port_ = 0;
  std::mutex shutdown_mutex_;
  bool shut_down_ = false;
};

// motionprior-server's body: start, load the model, serve until SIGTERM or
// SIGINT, shut down gracefully. Blocks those signals in the calling thread
// (and so in every thread it starts): call it from main before other threads.
absl::Status RunServer(const ServerConfig& config);

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_SERVER_H_
