#include "server/work_limiter.h"

#include <ATen/Parallel.h>

#include <chrono>

namespace motionprior::server {

WorkLimiter::WorkLimiter(int workers, int torch_threads)
    : workers_(workers < 1 ? 1 : workers), torch_threads_(torch_threads < 1 ? 1 : torch_threads) {}

WorkLimiter::Permit::~Permit() {
  if (owner_ != nullptr) owner_->Release();
}

void WorkLimiter::Release() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    --in_use_;
  }
  available_.notify_one();
}

absl::Status CheckCallAlive(grpc::ServerContext* context) {
  if (context == nullptr) return absl::OkStatus();
  // The deadline first: a call past it is also marked cancelled.
  if (std::chrono::system_clock::now() >= context->deadline()) {
    return absl::DeadlineExceededError("the deadline passed before the work started");
  }
  if (context->IsCancelled()) return absl::CancelledError("the client cancelled the call");
  return absl::OkStatus();
}

absl::Status WorkLimiter::Acquire(grpc::ServerContext* context, std::unique_ptr<Permit>* permit) {
  if (absl::Status alive = CheckCallAlive(context); !alive.ok()) return alive;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    // Wake up now and then to notice a cancelled call (IsCancelled has no wait handle).
    while (in_use_ >= workers_) {
      available_.wait_for(lock, std::chrono::milliseconds(20));
      if (in_use_ < workers_) break;
      if (absl::Status alive = CheckCallAlive(context); !alive.ok()) return alive;
    }
    ++in_use_;
  }
  *permit = std::make_unique<Permit>(this);
  // gRPC threads come and go; each sets its own OpenMP team size once.
  thread_local int configured_threads = 0;
  if (configured_threads != torch_threads_) {
    at::set_num_threads(torch_threads_);
    configured_threads = torch_threads_;
  }
  return absl::OkStatus();
}

}  // namespace motionprior::server
