// The worker pool and ParallelFor: every index once, the lowest failure
// reported, the queue bound, and no deadlock when pool tasks fan out on the
// same pool.
#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/llm/call_context.h"
#include "common/llm/worker_pool.h"

namespace grace::llm {
namespace {

using ::testing::HasSubstr;

template <typename Pred>
bool WaitFor(Pred pred, std::chrono::milliseconds limit = std::chrono::seconds(5)) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

TEST(ParallelForTest, RunsEveryIndexOnceWithAndWithoutAPool) {
  WorkerPool pool(4, 16);
  // Helpers are taken only from threads idle at the start.
  ASSERT_TRUE(WaitFor([&] { return pool.idle() == 4; }));
  for (WorkerPool* p : {&pool, static_cast<WorkerPool*>(nullptr)}) {
    std::mutex mu;
    std::multiset<size_t> seen;
    std::set<std::thread::id> threads;
    ASSERT_TRUE(ParallelFor(p, 200, 4, [&](size_t i) {
                  {
                    std::lock_guard lock(mu);
                    seen.insert(i);
                    threads.insert(std::this_thread::get_id());
                  }
                  // The first item waits for a helper to take another one,
                  // however slowly threads are scheduled.
                  if (i == 0) {
                    WaitFor([&] {
                      std::lock_guard lock(mu);
                      return threads.size() > 1;
                    });
                  }
                  return Status::Ok();
                }).ok());
    ASSERT_EQ(seen.size(), 200u);
    for (size_t i = 0; i < 200; ++i) EXPECT_EQ(seen.count(i), 1u) << i;
    EXPECT_GT(threads.size(), 1u);
    EXPECT_LE(threads.size(), 4u);
  }
}

TEST(ParallelForTest, OneAtATimeRunsOnTheCallingThread) {
  WorkerPool pool(4, 16);
  const auto self = std::this_thread::get_id();
  int n = 0;
  ASSERT_TRUE(ParallelFor(&pool, 50, 1, [&](size_t) {
                EXPECT_EQ(std::this_thread::get_id(), self);
                ++n;
                return Status::Ok();
              }).ok());
  EXPECT_EQ(n, 50);
  EXPECT_TRUE(ParallelFor(&pool, 0, 8, [](size_t) { return Internal("never called"); }).ok());
}

TEST(ParallelForTest, ReportsTheLowestFailingIndexAndStopsStartingNewOnes) {
  WorkerPool pool(3, 16);
  std::atomic<int> calls{0};
  const Status s = ParallelFor(&pool, 1000, 4, [&](size_t i) {
    ++calls;
    std::this_thread::sleep_for(std::chrono::microseconds(100));
    if (i == 7 || i == 9) return InvalidArgument("item " + std::to_string(i));
    return Status::Ok();
  });
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "item 7");
  EXPECT_LT(calls.load(), 100);
}

TEST(WorkerPoolTest, RefusesBeyondTheQueueBound) {
  WorkerPool pool(1, 2);
  std::atomic<bool> release{false};
  std::atomic<int> done{0};
  auto block = [&] {
    while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ++done;
  };
  ASSERT_TRUE(pool.TrySubmit(block));
  ASSERT_TRUE(WaitFor([&] { return pool.busy() == 1; }));
  EXPECT_TRUE(pool.TrySubmit(block));
  EXPECT_TRUE(pool.TrySubmit(block));
  EXPECT_EQ(pool.queued(), 2u);
  EXPECT_FALSE(pool.TrySubmit(block));
  EXPECT_FALSE(pool.TrySubmitToIdle(block));  // no thread is idle
  release = true;
  EXPECT_TRUE(WaitFor([&] { return done == 3; }));
}

// Pool tasks that run a ParallelFor on their own pool finish even when
// every thread is such a task: ParallelFor never waits for a queued helper.
TEST(WorkerPoolTest, TasksFanningOutOnTheirOwnPoolDoNotDeadlock) {
  WorkerPool pool(3, 64);
  std::atomic<int> items{0}, tasks{0};
  for (int t = 0; t < 12; ++t) {
    ASSERT_TRUE(pool.TrySubmit([&] {
      ASSERT_TRUE(ParallelFor(&pool, 20, 8, [&](size_t) {
                    std::this_thread::sleep_for(std::chrono::microseconds(300));
                    ++items;
                    return Status::Ok();
                  }).ok());
      ++tasks;
    }));
  }
  EXPECT_TRUE(WaitFor([&] { return tasks == 12; }, std::chrono::seconds(20)));
  EXPECT_EQ(items.load(), 240);
}

TEST(CallContextTest, DeadlineAndCancellation) {
  const CallContext none;
  EXPECT_FALSE(none.bounded());
  EXPECT_TRUE(none.Check("x").ok());
  EXPECT_EQ(none.Bound(std::chrono::milliseconds(250)), std::chrono::milliseconds(250));

  const CallContext soon = CallContext::WithTimeout(std::chrono::milliseconds(50));
  EXPECT_TRUE(soon.bounded());
  EXPECT_LE(soon.Bound(std::chrono::seconds(10)), std::chrono::milliseconds(50));
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  EXPECT_EQ(soon.remaining(), std::chrono::milliseconds(0));
  const Status late = soon.Check("before the backend POST");
  EXPECT_EQ(late.code(), StatusCode::kDeadlineExceeded);
  EXPECT_THAT(late.message(), HasSubstr("deadline passed before the backend POST"));

  auto flag = std::make_shared<std::atomic<bool>>(false);
  const CallContext call(CallContext::Clock::time_point::max(), flag);
  EXPECT_TRUE(call.bounded());
  EXPECT_TRUE(call.Check("x").ok());
  *flag = true;
  EXPECT_EQ(call.Check("while waiting").code(), StatusCode::kCancelled);
}

}  // namespace
}  // namespace grace::llm
