// File: work_limiter.h
//
// WorkLimiter: a counting semaphore in front of tensor work, so that N
// request threads (gRPC grows its pool with the load) never run more than
// `workers` forward passes at once, each with `torch_threads` intra-op
// threads: workers x torch_threads = the cores, no oversubscription.
//
// Admission by size, so that small calls are not starved by large ones (two
// large Encodes once held both cores and a 6 ms Decode waited 2.4 s; issue
// 18): large work holds at most `large_workers` slots (default workers - 1,
// at least 1), so with two or more workers a slot is always there for small
// calls, and a waiting small call goes before a waiting large one.
//
// A waiting request gives up when its deadline passes (DEADLINE_EXCEEDED) or
// the client cancels (CANCELLED).
#ifndef MOTIONPRIOR_SERVER_WORK_LIMITER_H_
#define MOTIONPRIOR_SERVER_WORK_LIMITER_H_

#include <grpcpp/server_context.h>

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>

#include "absl/status/status.h"

namespace motionprior::server {

// What a call costs, as the service estimates it before the work starts.
enum class WorkSize {
  kSmall,  // Milliseconds: an Encode without refinement, a Decode of a few thousand frames.
  kLarge,  // Up to seconds: refinement, continuation fits, large decodes (WorkSizeOf* in the service).
};

// What the limiter holds now (the metrics endpoint reads it).
struct WorkLoad {
  int small_running = 0;
  int large_running = 0;
  int small_waiting = 0;
  int large_waiting = 0;
};

class WorkLimiter {
 public:
  // `large_workers` <= 0: workers - 1 (at least 1); at most `workers`.
  WorkLimiter(int workers, int torch_threads, int large_workers = 0);

  // Holds one slot until destroyed. Move-only.
  class Permit {
   public:
    Permit(WorkLimiter* owner, WorkSize size) : owner_(owner), size_(size) {}
    Permit(Permit&& other) noexcept : owner_(other.owner_), size_(other.size_) { other.owner_ = nullptr; }
    Permit& operator=(Permit&&) = delete;
    Permit(const Permit&) = delete;
    ~Permit();

   private:
    WorkLimiter* owner_;  // Not owned; null once moved from.
    WorkSize size_;
  };

  // Waits for a slot that work of `size` may take, giving up on `context`'s
  // deadline or cancellation. Also sets libtorch's intra-op threads for the
  // calling thread.
  absl::Status Acquire(grpc::ServerContext* context, WorkSize size, std::unique_ptr<Permit>* permit);

  int workers() const { return workers_; }
  int large_workers() const { return large_workers_; }
  int torch_threads() const { return torch_threads_; }
  WorkLoad Load() const;

 private:
  void Release(WorkSize size);
  bool CanStart(WorkSize size) const;  // Under mutex_.

  const int workers_;
  const int large_workers_;
  const int torch_threads_;
  mutable std::mutex mutex_;
  std::condition_variable available_;
  int in_use_ = 0;
  int large_in_use_ = 0;
  int small_waiting_ = 0;
  int large_waiting_ = 0;  // Only counted (small ones also steer admission).
};

// Decodes of more frames than this, or with mesh vertices, are large.
inline constexpr int64_t kSmallDecodeFrames = 1000;
// The size of a Decode (also a decoding Sample or job result) of `frames`
// frames in all.
WorkSize DecodeWorkSize(int64_t frames, bool vertices);

// DEADLINE_EXCEEDED / CANCELLED when the call should stop now, else OK.
absl::Status CheckCallAlive(grpc::ServerContext* context);

}  // namespace motionprior::server

#endif  // MOTIONPRIOR_SERVER_WORK_LIMITER_H_
