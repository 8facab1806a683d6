#include "services/orchestrator/assess_stream.h"

#include <algorithm>

namespace grace::services::orchestrator {

AssessStreamReactor::AssessStreamReactor(Assessor* assessor, grpc::CallbackServerContext* context)
    : assessor_(assessor), context_(context) {
  reading_ = std::make_unique<Entry>();
  StartRead(&reading_->request);
}

void AssessStreamReactor::OnReadDone(bool ok) {
  if (!ok) {
    bool finish;
    {
      std::lock_guard<std::mutex> lock(mu_);
      reads_done_ = true;
      finish = ShouldFinishLocked();
    }
    if (finish) Finish(FinalStatus());
    return;
  }
  Entry* entry = reading_.get();
  bool read_more;
  {
    std::lock_guard<std::mutex> lock(mu_);
    entries_[next_seq_++] = std::move(reading_);
    ++in_flight_;
    read_more = in_flight_ < std::max(1, assessor_->options().stream_window);
    if (read_more) {
      reading_ = std::make_unique<Entry>();
    } else {
      paused_ = true;
    }
  }
  if (read_more) StartRead(&reading_->request);
  entry->item.request = &entry->request;
  entry->item.response = &entry->response;
  std::vector<Entry*> group;
  {
    std::lock_guard<std::mutex> lock(mu_);
    waiting_.push_back(entry);
    if (groups_in_flight_ < kGroupsInFlight) {
      ++groups_in_flight_;
      group.swap(waiting_);
    }
  }
  if (!group.empty()) StartGroup(std::move(group));
}

void AssessStreamReactor::OnWriteDone(bool ok) {
  Entry* write = nullptr;
  bool resume = false;
  bool finish = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    entries_.erase(next_write_);
    ++next_write_;
    writing_ = false;
    --in_flight_;
    if (!ok) broken_ = true;
    write = NextWriteLocked();
    if (paused_ && !reads_done_ && !broken_ && in_flight_ < std::max(1, assessor_->options().stream_window)) {
      paused_ = false;
      resume = true;
      reading_ = std::make_unique<Entry>();
    }
    finish = ShouldFinishLocked();
  }
  if (resume) StartRead(&reading_->request);
  if (write != nullptr) StartWrite(&write->response);
  if (finish) Finish(FinalStatus());
}

void AssessStreamReactor::StartGroup(std::vector<Entry*> group) {
  std::vector<AssessItem*> items;
  items.reserve(group.size());
  for (Entry* e : group) items.push_back(&e->item);
  refs_.fetch_add(1, std::memory_order_relaxed);
  assessor_->Run(std::move(items), assessor_->DeadlineFor(*context_),
                 [this, group = std::move(group)] { OnAssessed(group); });
}

void AssessStreamReactor::OnAssessed(const std::vector<Entry*>& group) {
  Entry* write = nullptr;
  std::vector<Entry*> next;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (Entry* e : group) e->assessed = true;
    write = NextWriteLocked();
    if (waiting_.empty()) {
      --groups_in_flight_;
    } else {
      next.swap(waiting_);
    }
  }
  if (write != nullptr) StartWrite(&write->response);
  if (!next.empty()) StartGroup(std::move(next));
  Unref();
}

AssessStreamReactor::Entry* AssessStreamReactor::NextWriteLocked() {
  if (writing_ || broken_ || finished_) return nullptr;
  auto it = entries_.find(next_write_);
  if (it == entries_.end() || !it->second->assessed) return nullptr;
  writing_ = true;
  return it->second.get();
}

bool AssessStreamReactor::ShouldFinishLocked() {
  if (finished_) return false;
  if (broken_ || (reads_done_ && in_flight_ == 0 && !writing_)) {
    finished_ = true;
    return true;
  }
  return false;
}

grpc::Status AssessStreamReactor::FinalStatus() const {
  return broken_ ? grpc::Status(grpc::StatusCode::CANCELLED, "stream broken while writing answers")
                 : grpc::Status::OK;
}

void AssessStreamReactor::Unref() {
  if (refs_.fetch_sub(1, std::memory_order_acq_rel) == 1) delete this;
}

}  // namespace grace::services::orchestrator
