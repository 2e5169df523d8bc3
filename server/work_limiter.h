// File: work_limiter.h
//
// WorkLimiter: a counting semaphore in front of tensor work, so that N
// request threads (gRPC grows its pool with the load) never run more than
// `workers` forward passes at once, each with `torch_threads` intra-op
// threads: workers x torch_threads = the cores, no oversubscription.
// A waiting request gives up when its deadline passes (DEADLINE_EXCEEDED) or
// the client cancels (CANCELLED).
#ifndef MOTIONPRIOR_SERVER_WORK_LIMITER_H_
#define MOTIONPRIOR_SERVER_WORK_LIMITER_H_

#include <grpcpp/server_context.h>

#include <condition_variable>
#include <mutex>

#include "absl/status/status.h"

namespace motionprior::server {

class WorkLimiter {
 public:
  WorkLimiter(int workers, int torch_threads);

  // Holds one slot until destroyed. Move-only.
  class Permit {
   public:
    explicit Permit(WorkLimiter* owner) : owner_(owner) {}
    Permit(Permit&& other) noexcept : owner_(other.owner_) { other.owner_ = nullptr; }
    Permit& operator=(Permit&&) = delete;
    Permit(const Permit&) = delete;
    ~Permit();

   private:
    WorkLimiter* owner_;  // Not owned; null once moved from.
  };

  // Waits for a slot, giving up on `context`'s deadline or cancellation.
  // Also sets libtorch's intra-op threads for the calling thread.
  absl::Status Acquire(grpc::ServerContext* context, std::unique_ptr<Permit>* permit);

  int workers() const { return workers_; }
  int torch_threads() const { return torch_threads_; }

 private:
  void Release();

  const int workers_;
  const int torch_threads_;
  std::mutex mutex_;
  std::condition_variable available_;
  int in_use_ = 0;
};

// DEADLINE_EXCEEDED / CANCELLED when the call should stop now, else OK.
absl::Status CheckCallAlive(grpc::ServerContext* context);

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_WORK_LIMITER_H_
