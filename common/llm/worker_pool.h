// A fixed set of threads taking tasks from a bounded queue: grace-llm runs
// its blocking work here (L2 lookups, backend HTTP), never on gRPC's
// callback threads. The queue bound turns overload into a fast refusal
// instead of a queue that grows.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "common/core/status.h"

namespace grace::llm {

class WorkerPool {
 public:
  // threads >= 1. max_queued: tasks that may wait for a free thread.
  WorkerPool(int threads, size_t max_queued);
  // Runs what is queued, then joins the threads.
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Queues task; false (and task dropped) when max_queued tasks wait already.
  bool TrySubmit(std::function<void()> task);
  // Queues task only when a thread is idle to take it at once: how a task
  // borrows idle threads for its own parallel parts without queueing behind
  // (or ahead of) other calls.
  bool TrySubmitToIdle(std::function<void()> task);

  int threads() const { return static_cast<int>(threads_.size()); }
  size_t max_queued() const { return max_queued_; }
  size_t queued() const;
  // Threads running a task now / waiting for one.
  int busy() const;
  int idle() const;

 private:
  // Queues task when at most may_wait queued tasks would find no idle thread.
  bool Push(std::function<void()> task, size_t may_wait);
  void Work();

  const size_t max_queued_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> queue_;
  int idle_ = 0;     // threads waiting for a task
  int running_ = 0;  // threads running one
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

// Runs fn(i) for every i in [0, n), at most max_parallel at once: on the
// calling thread, helped by idle threads of `pool` (null: threads started
// for this call and joined before returning). After the first failure no
// new index starts; the result is the failure with the lowest index, so
// errors do not depend on timing. Returns when every started fn has
// returned; never waits for a queued task, so a pool task may call it.
Status ParallelFor(WorkerPool* pool, size_t n, size_t max_parallel, const std::function<Status(size_t)>& fn);

}  // namespace grace::llm
