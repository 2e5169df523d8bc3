#include "server/work_limiter.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <chrono>

namespace motionprior::server {
namespace {

int LargeWorkers(int workers, int requested) {
  if (requested > 0) return std::min(requested, workers);
  return std::max(1, workers - 1);
}

}  // namespace

WorkLimiter::WorkLimiter(int workers, int torch_threads, int large_workers)
    : workers_(std::max(1, workers)),
      large_workers_(LargeWorkers(workers_, large_workers)),
      torch_threads_(std::max(1, torch_threads)) {}

WorkLimiter::Permit::~Permit() {
  if (owner_ != nullptr) owner_->Release(size_);
}

void WorkLimiter::Release(WorkSize size) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    --in_use_;
    if (size == WorkSize::kLarge) --large_in_use_;
  }
  available_.notify_all();  // Waiters differ in what they may take.
}

bool WorkLimiter::CanStart(WorkSize size) const {
  if (in_use_ >= workers_) return false;
  if (size == WorkSize::kSmall) return true;
  return large_in_use_ < large_workers_ && small_waiting_ == 0;
}

WorkSize DecodeWorkSize(int64_t frames, bool vertices) {
  return vertices || frames > kSmallDecodeFrames ? WorkSize::kLarge : WorkSize::kSmall;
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

WorkLoad WorkLimiter::Load() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {in_use_ - large_in_use_, large_in_use_, small_waiting_, large_waiting_};
}

absl::Status WorkLimiter::Acquire(grpc::ServerContext* context, WorkSize size, std::unique_ptr<Permit>* permit) {
  if (absl::Status alive = CheckCallAlive(context); !alive.ok()) return alive;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    const bool small = size == WorkSize::kSmall;
    int& waiting = small ? small_waiting_ : large_waiting_;
    ++waiting;
    // Wake up now and then to notice a cancelled call (IsCancelled has no wait handle).
    while (!CanStart(size)) {
      available_.wait_for(lock, std::chrono::milliseconds(20));
      if (CanStart(size)) break;
      if (absl::Status alive = CheckCallAlive(context); !alive.ok()) {
        --waiting;
        if (small) available_.notify_all();  // A large call may go now.
        return alive;
      }
    }
    --waiting;
    ++in_use_;
    if (!small) ++large_in_use_;
  }
  *permit = std::make_unique<Permit>(this, size);
  // gRPC threads come and go; each sets its own OpenMP team size once.
  thread_local int configured_threads = 0;
  if (configured_threads != torch_threads_) {
    at::set_num_threads(torch_threads_);
    configured_threads = torch_threads_;
  }
  return absl::OkStatus();
}

}  // namespace motionprior::server
