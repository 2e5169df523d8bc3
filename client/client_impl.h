// File: client_impl.h
//
// MotionPriorClient's internals, shared by its .cc files (not installed, not
// for users): the channel, the stubs and the retry loop.
#ifndef MOTIONPRIOR_CLIENT_CLIENT_IMPL_H_
#define MOTIONPRIOR_CLIENT_CLIENT_IMPL_H_

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <random>
#include <thread>

#include "client/motionprior_client.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "motionprior/v1/motion_prior.grpc.pb.h"

namespace motionprior::client {

using Clock = std::chrono::system_clock;

inline absl::Status FromGrpc(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), status.error_message());
}

inline Clock::time_point DeadlineIn(double seconds) {
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

struct MotionPriorClient::Impl {
  ClientOptions options;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::MotionPrior::Stub> stub;
  std::unique_ptr<grpc::health::v1::Health::Stub> health;
  std::unique_ptr<v1::MotionCompletion::Stub> jobs;

  // A call's deadline and metadata: its request id, and the bearer token.
  void Prepare(grpc::ClientContext* context, const CallOptions& call, Clock::time_point deadline) const {
    context->set_deadline(deadline);
    if (!call.request_id.empty()) context->AddMetadata("x-request-id", call.request_id);
    if (!options.bearer_token.empty()) context->AddMetadata("authorization", "Bearer " + options.bearer_token);
  }

  // Runs `rpc(context)` until it succeeds, fails with a code other than
  // UNAVAILABLE, runs out of attempts or the call's deadline passes.
  template <typename Rpc>
  absl::Status Call(const CallOptions& call, bool retry, Rpc&& rpc) const {
    const Clock::time_point deadline = DeadlineIn(call.timeout_s > 0 ? call.timeout_s : options.timeout_s);
    double backoff = options.initial_backoff_s;
    thread_local std::minstd_rand jitter(std::random_device{}());
    for (int attempt = 1;; ++attempt) {
      grpc::ClientContext context;
      Prepare(&context, call, deadline);
      const grpc::Status status = rpc(&context);
      if (status.ok() || !retry || status.error_code() != grpc::StatusCode::UNAVAILABLE ||
          attempt >= options.max_attempts) {
        return FromGrpc(status);
      }
      const double sleep_s = backoff * std::uniform_real_distribution<double>(0.8, 1.2)(jitter);
      if (DeadlineIn(sleep_s) >= deadline) return FromGrpc(status);
      std::this_thread::sleep_for(std::chrono::duration<double>(sleep_s));
      backoff = std::min(backoff * options.backoff_multiplier, options.max_backoff_s);
    }
  }
};

}  // namespace motionprior::client

#endif  // MOTIONPRIOR_CLIENT_CLIENT_IMPL_H_
