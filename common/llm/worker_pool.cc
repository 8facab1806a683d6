#include "common/llm/worker_pool.h"

#include "common/core/log_mark.h"

#include <algorithm>
#include <atomic>
#include <memory>
#include <optional>

namespace grace::llm {

WorkerPool::WorkerPool(int threads, size_t max_queued) : max_queued_(max_queued) {
  threads_.reserve(static_cast<size_t>(std::max(1, threads)));
  for (int t = 0; t < std::max(1, threads); ++t) threads_.emplace_back([this] { Work(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
}

bool WorkerPool::TrySubmit(std::function<void()> task) { return Push(std::move(task), max_queued_); }

bool WorkerPool::TrySubmitToIdle(std::function<void()> task) { return Push(std::move(task), 0); }

bool WorkerPool::Push(std::function<void()> task, size_t may_wait) {
  {
    std::lock_guard lock(mu_);
    // Queued tasks beyond the idle threads are the ones that wait.
    if (queue_.size() >= static_cast<size_t>(idle_) + may_wait) return false;
    queue_.push_back(std::move(task));
  }
  cv_.notify_one();
  return true;
}

size_t WorkerPool::queued() const {
  std::lock_guard lock(mu_);
  return queue_.size();
}

int WorkerPool::busy() const {
  std::lock_guard lock(mu_);
  return running_;
}

int WorkerPool::idle() const {
  std::lock_guard lock(mu_);
  return idle_;
}

void WorkerPool::Work() {
  for (;;) {
    std::function<void()> task;
    {
      std::unique_lock lock(mu_);
      ++idle_;
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      --idle_;
      if (queue_.empty()) return;  // stopping, and nothing left to run
      task = std::move(queue_.front());
      queue_.pop_front();
      ++running_;
    }
    task();
    task = nullptr;  // what it holds goes before the thread counts as free
    std::lock_guard lock(mu_);
    --running_;
  }
}

namespace {

// One ParallelFor, shared with its helpers: a helper that starts after the
// caller is done finds `closed` and returns without touching fn.
struct ParallelRun {
  ParallelRun(const std::function<Status(size_t)>* f, size_t count) : fn(f), n(count), first_index(count) {}

  void RunItems() {
    for (size_t i = next.fetch_add(1); i < n && !failed.load(); i = next.fetch_add(1)) {
      Status s = (*fn)(i);
      if (s.ok()) continue;
      std::lock_guard lock(mu);
      if (i < first_index) {
        first = std::move(s);
        first_index = i;
      }
      failed = true;
    }
  }

  void Help() {
    {
      std::lock_guard lock(mu);
      if (closed) return;
      ++active;
    }
    RunItems();
    {
      std::lock_guard lock(mu);
      --active;
    }
    cv.notify_all();
  }

  const std::function<Status(size_t)>* fn;
  const size_t n;
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::mutex mu;
  std::condition_variable cv;
  bool closed = false;
  int active = 0;
  Status first;
  size_t first_index;
};

}  // namespace

Status ParallelFor(WorkerPool* pool, size_t n, size_t max_parallel, const std::function<Status(size_t)>& fn) {
  const size_t helpers = std::min(n, std::max<size_t>(1, max_parallel)) - (n > 0 ? 1 : 0);
  if (helpers == 0) {
    for (size_t i = 0; i < n; ++i) GRACE_RETURN_IF_ERROR(fn(i));
    return Status::Ok();
  }
  // Without a pool: threads for this call only, as many as it may use.
  std::optional<WorkerPool> own;
  if (pool == nullptr) own.emplace(static_cast<int>(helpers), helpers);
  auto run = std::make_shared<ParallelRun>(&fn, n);
  for (size_t h = 0; h < helpers; ++h) {
    // The helper's log lines carry the call's request id too.
    auto help = [run, mark = std::string(CurrentLogMark())] {
      const ScopedLogMark marked(mark);
      run->Help();
    };
    if (!(own ? own->TrySubmit(help) : pool->TrySubmitToIdle(help))) break;
  }
  run->RunItems();
  std::unique_lock lock(run->mu);
  run->closed = true;
  run->cv.wait(lock, [&] { return run->active == 0; });
  return run->first;
}

}  // namespace grace::llm
