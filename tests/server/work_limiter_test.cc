// WorkLimiter's admission by size: large work never takes the last free slot
// (with two or more workers) and waiting small calls go first. Calls without
// a gRPC context never give up, so the threads here wait until let in.
#include "server/work_limiter.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace motionprior::server {
namespace {

using std::chrono::milliseconds;
using Permit = std::unique_ptr<WorkLimiter::Permit>;

Permit AcquireNow(WorkLimiter& limiter, WorkSize size) {
  Permit permit;
  EXPECT_TRUE(limiter.Acquire(nullptr, size, &permit).ok());
  return permit;
}

// Acquires on a thread of its own and records the order it got in.
class Waiter {
 public:
  Waiter(WorkLimiter& limiter, WorkSize size, std::vector<int>* order, std::mutex* order_mutex, int id)
      : thread_([&limiter, size, order, order_mutex, id, this] {
          Permit permit;
          ASSERT_TRUE(limiter.Acquire(nullptr, size, &permit).ok());
          {
            std::lock_guard<std::mutex> lock(*order_mutex);
            order->push_back(id);
          }
          admitted_ = true;
          while (!release_) std::this_thread::sleep_for(milliseconds(1));
        }) {}
  ~Waiter() {
    release_ = true;
    thread_.join();
  }
  bool admitted() const { return admitted_; }

 private:
  std::atomic<bool> admitted_{false}, release_{false};
  std::thread thread_;
};

bool Eventually(const std::function<bool()>& condition) {
  for (int i = 0; i < 2000 && !condition(); ++i) std::this_thread::sleep_for(milliseconds(1));
  return condition();
}

TEST(WorkLimiterTest, LargeWorkLeavesASlotForSmallCalls) {
  WorkLimiter limiter(/*workers=*/2, /*torch_threads=*/1);
  EXPECT_EQ(limiter.large_workers(), 1);
  std::vector<int> order;
  std::mutex order_mutex;
  Permit large = AcquireNow(limiter, WorkSize::kLarge);
  Waiter second_large(limiter, WorkSize::kLarge, &order, &order_mutex, 1);
  std::this_thread::sleep_for(milliseconds(60));
  EXPECT_FALSE(second_large.admitted()) << "a second large call took the last slot";
  Permit small = AcquireNow(limiter, WorkSize::kSmall);  // At once, beside the large one.
  small.reset();
  large.reset();
  EXPECT_TRUE(Eventually([&] { return second_large.admitted(); }));
}

TEST(WorkLimiterTest, WaitingSmallCallsGoBeforeWaitingLargeOnes) {
  WorkLimiter limiter(/*workers=*/1, /*torch_threads=*/1);
  EXPECT_EQ(limiter.large_workers(), 1);  // One worker: large calls may use it.
  std::vector<int> order;
  std::mutex order_mutex;
  Permit busy = AcquireNow(limiter, WorkSize::kSmall);
  auto large = std::make_unique<Waiter>(limiter, WorkSize::kLarge, &order, &order_mutex, 1);
  std::this_thread::sleep_for(milliseconds(30));  // The large call waits first...
  auto small = std::make_unique<Waiter>(limiter, WorkSize::kSmall, &order, &order_mutex, 2);
  std::this_thread::sleep_for(milliseconds(30));
  busy.reset();
  ASSERT_TRUE(Eventually([&] { return small->admitted(); }));  // ...the small one goes first.
  EXPECT_FALSE(large->admitted());
  small.reset();
  ASSERT_TRUE(Eventually([&] { return large->admitted(); }));
  large.reset();
  EXPECT_EQ(order, (std::vector<int>{2, 1}));
}

TEST(WorkLimiterTest, LargeWorkersCanBeSetAndAreBoundedByTheWorkers) {
  EXPECT_EQ(WorkLimiter(4, 1).large_workers(), 3);
  EXPECT_EQ(WorkLimiter(4, 1, 2).large_workers(), 2);
  EXPECT_EQ(WorkLimiter(2, 1, 5).large_workers(), 2);
  EXPECT_EQ(DecodeWorkSize(kSmallDecodeFrames, false), WorkSize::kSmall);
  EXPECT_EQ(DecodeWorkSize(kSmallDecodeFrames + 1, false), WorkSize::kLarge);
  EXPECT_EQ(DecodeWorkSize(10, true), WorkSize::kLarge);
}

}  // namespace
}  // namespace motionprior::server
