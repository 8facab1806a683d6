#include "services/orchestrator/assessor.h"

#include <algorithm>
#include <atomic>
#include <memory>

#include "services/orchestrator/group_assessment.h"

namespace grace::services::orchestrator {
namespace {

// Runs the chunks of one batch as groups, at most `parallelism` at a time.
class ChunkedRun : public std::enable_shared_from_this<ChunkedRun> {
 public:
  ChunkedRun(Assessor* assessor, std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done)
      : assessor_(assessor), items_(std::move(items)), scope_(scope), done_(std::move(done)),
        chunk_size_(static_cast<size_t>(std::max(1, assessor->options().max_batch))) {
    chunks_ = (items_.size() + chunk_size_ - 1) / chunk_size_;
    remaining_.store(static_cast<int>(chunks_));
  }

  void Start() {
    if (chunks_ == 0) return done_();
    const size_t parallel =
        std::min(chunks_, static_cast<size_t>(std::max(1, assessor_->options().batch_parallelism)));
    for (size_t i = 0; i < parallel; ++i) Schedule();
  }

 private:
  // A chunk whose items all fail validation finishes inside AssessGroup, so
  // starting the next chunk from its callback would nest one call per chunk
  // (a 100,000-item batch of bad items overflowed the stack). Instead every
  // start is a unit of work on pumping_: only the thread that finds it at
  // zero runs the loop, and units added meanwhile (by its own inline
  // callbacks or by other threads) are run by that loop.
  void Schedule() {
    if (pumping_.fetch_add(1, std::memory_order_acq_rel) > 0) return;
    do {
      StartChunk();
    } while (pumping_.fetch_sub(1, std::memory_order_acq_rel) > 1);
  }

  void StartChunk() {
    const size_t chunk = next_.fetch_add(1);
    if (chunk >= chunks_) return;
    const size_t begin = chunk * chunk_size_;
    const size_t end = std::min(items_.size(), begin + chunk_size_);
    std::vector<AssessItem*> part(items_.begin() + static_cast<std::ptrdiff_t>(begin),
                                  items_.begin() + static_cast<std::ptrdiff_t>(end));
    auto self = shared_from_this();
    AssessGroup(assessor_, std::move(part), scope_, [self] {
      if (self->remaining_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        auto done = std::move(self->done_);
        done();
      } else {
        self->Schedule();
      }
    });
  }

  Assessor* assessor_;
  std::vector<AssessItem*> items_;
  CallScope scope_;
  std::function<void()> done_;
  size_t chunk_size_;
  size_t chunks_ = 0;
  std::atomic<size_t> next_{0};
  std::atomic<int> remaining_{0};
  std::atomic<int> pumping_{0};
};

}  // namespace

Assessor::Assessor(Backends* backends, AssessOptions options, prometheus::Registry* registry,
                   Interaction* interaction)
    : backends_(backends), options_(options), interaction_(interaction) {
  ask_rate_ = std::make_unique<AskRate>(options_.ask_rate, backends_, registry);
  ask_rate_->Refresh();  // with --ask-rate: learn the gate model's threshold before the first scenes
  if (registry != nullptr) {
    auto& family = prometheus::BuildCounter()
                       .Name("grace_route_total")
                       .Help("Assessed scenes by route")
                       .Register(*registry);
    for (int r = 1; r <= 3; ++r) {
      routes_[r] = &family.Add({{"route", grace::v1::Route_Name(static_cast<grace::v1::Route>(r))}});
    }
  }
}

void Assessor::CountRoute(grace::v1::Route route) {
  const int r = static_cast<int>(route);
  if (r > 0 && r < static_cast<int>(routes_.size()) && routes_[r] != nullptr) routes_[r]->Increment();
}

void Assessor::Run(std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done) {
  AssessGroup(this, std::move(items), scope, std::move(done));
}

void Assessor::RunChunked(std::vector<AssessItem*> items, const CallScope& scope, std::function<void()> done) {
  std::make_shared<ChunkedRun>(this, std::move(items), scope, std::move(done))->Start();
}

}  // namespace grace::services::orchestrator
