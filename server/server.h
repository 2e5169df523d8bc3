// File: server.h
//
// MotionPriorServer: the gRPC server around MotionPriorService, with the
// grpc.health.v1 service and server reflection.
//
// Life cycle (RunServer does all of it; tests drive the steps):
//   Start(config)   listen; health NOT_SERVING; RPCs answer UNAVAILABLE
//   SetModel(rt)    health SERVING (overall "" and "motionprior.v1.MotionPrior")
//   Shutdown(grace) health NOT_SERVING, stop accepting, let running calls
//                   finish for `grace`, then cancel what is left
#ifndef MOTIONPRIOR_SERVER_SERVER_H_
#define MOTIONPRIOR_SERVER_SERVER_H_

#include <grpcpp/server.h>

#include <memory>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/model/prior_runtime.h"
#include "server/motion_prior_service.h"
#include "server/server_config.h"
#include "server/work_limiter.h"

namespace motionprior::server {

inline constexpr char kServiceName[] = "motionprior.v1.MotionPrior";

class MotionPriorServer {
 public:
  static absl::StatusOr<std::unique_ptr<MotionPriorServer>> Start(const ServerConfig& config);
  ~MotionPriorServer();  // Shuts down (grace 0) if still running.

  // The port actually bound (useful with port 0).
  int port() const { return port_; }
  void SetModel(std::shared_ptr<const model::MotionPriorRuntime> runtime);
  void Shutdown(double grace_s);
  // Blocks until Shutdown (from another thread) has finished.
  void Wait();

 private:
  MotionPriorServer(const ServerConfig& config);

  ServerConfig config_;
  WorkLimiter limiter_;
  MotionPriorService service_;
  std::unique_ptr<grpc::Server> server_;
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
