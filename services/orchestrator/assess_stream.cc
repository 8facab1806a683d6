#include "services/orchestrator/assess_stream.h"

#include <algorithm>

namespace grace::services::orchestrator {

AssessStreamReactor::AssessStreamReactor(Assessor* assessor, grpc::CallbackServerContext* context,
                                         std::shared_ptr<void> token, std::string request_id)
    : assessor_(assessor), client_deadline_(context->deadline()), request_id_(std::move(request_id)),
      token_(std::move(token)) {
  reading_ = std::make_unique<Entry>();
  StartRead(&reading_->request);
}

void AssessStreamReactor::OnReadDone(bool ok) {
  const rpc::tsan::Reaction reaction(this, rpc::tsan::Edge::kRead);
  if (!ok) {
    bool finish;
    grpc::Status final_status;
    {
      std::lock_guard<std::mutex> lock(mu_);
      reads_done_ = true;
      finish = ShouldFinishLocked();
      if (finish) final_status = FinalStatus();
    }
    if (finish) Finish(final_status);
    return;
  }
  Entry* entry = reading_.get();
  bool read_more;
  {
    std::lock_guard<std::mutex> lock(mu_);
    // After Finish no further read may start, and nothing read now could be
    // written: drop it.
    if (finished_ || broken_) return;
    entry->bytes = static_cast<int64_t>(entry->request.ByteSizeLong());
    entries_[next_seq_++] = std::move(reading_);
    ++in_flight_;
    bytes_in_flight_ += entry->bytes;
    read_more = WindowOpenLocked();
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
    if (!broken_ && !finished_ && groups_in_flight_ < kGroupsInFlight) {
      ++groups_in_flight_;
      group.swap(waiting_);
    }
  }
  if (!group.empty()) StartGroup(std::move(group));
}

void AssessStreamReactor::OnWriteDone(bool ok) {
  const rpc::tsan::Reaction reaction(this, rpc::tsan::Edge::kWrite);
  Entry* write = nullptr;
  bool resume = false;
  bool finish = false;
  grpc::Status final_status;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (auto it = entries_.find(next_write_); it != entries_.end()) bytes_in_flight_ -= it->second->bytes;
    entries_.erase(next_write_);
    ++next_write_;
    writing_ = false;
    --in_flight_;
    if (!ok) broken_ = true;
    write = NextWriteLocked();
    if (paused_ && !reads_done_ && !broken_ && WindowOpenLocked()) {
      paused_ = false;
      resume = true;
      reading_ = std::make_unique<Entry>();
    }
    finish = ShouldFinishLocked();
    if (finish) final_status = FinalStatus();
  }
  if (resume) StartRead(&reading_->request);
  if (write != nullptr) StartWrite(&write->response);
  if (finish) Finish(final_status);
}

void AssessStreamReactor::StartGroup(std::vector<Entry*> group) {
  std::vector<AssessItem*> items;
  items.reserve(group.size());
  for (Entry* e : group) items.push_back(&e->item);
  refs_.fetch_add(1, std::memory_order_relaxed);
  // Not the context: a group started from OnAssessed may run after Finish
  // and OnDone, when gRPC has freed it.
  assessor_->Run(std::move(items),
                 CallScope(DeadlineFor(client_deadline_, assessor_->options().backend_timeout), request_id_,
                           cancellation_),
                 [this, group = std::move(group)] { OnAssessed(group); });
}

void AssessStreamReactor::OnAssessed(const std::vector<Entry*>& group) {
  Entry* write = nullptr;
  std::vector<Entry*> next;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (Entry* e : group) e->assessed = true;
    write = NextWriteLocked();
    // A broken or finished stream writes nothing more: what waits is dropped
    // rather than sent to the backends.
    if (waiting_.empty() || broken_ || finished_) {
      waiting_.clear();
      --groups_in_flight_;
    } else {
      next.swap(waiting_);
    }
  }
  if (write != nullptr) StartWrite(&write->response);
  if (!next.empty()) StartGroup(std::move(next));
  Unref();
}

// Requests and bytes both: a window of 64 requests of 4 MiB each would
// otherwise hold 256 MiB for one stream. One request is always allowed.
bool AssessStreamReactor::WindowOpenLocked() const {
  const AssessOptions& o = assessor_->options();
  return in_flight_ < std::max(1, o.stream_window) && (in_flight_ == 0 || bytes_in_flight_ < o.stream_window_bytes);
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

// The client is gone: nothing more can be written, so finish now (groups
// still at the backends keep the reactor alive through their references and
// start nothing further).
void AssessStreamReactor::OnCancel() {
  const rpc::tsan::Reaction reaction(this, rpc::tsan::Edge::kStart);
  cancellation_->Cancel();  // the groups at the backends end now, not at their deadline
  bool finish;
  grpc::Status final_status;
  {
    std::lock_guard<std::mutex> lock(mu_);
    broken_ = true;
    waiting_.clear();
    finish = ShouldFinishLocked();
    if (finish) final_status = FinalStatus();
  }
  if (finish) Finish(final_status);
}

void AssessStreamReactor::Unref() {
  if (refs_.fetch_sub(1, std::memory_order_acq_rel) == 1) delete this;
}

}  // namespace grace::services::orchestrator
