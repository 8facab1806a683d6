// One AssessStream call: reads requests while at most stream_window are in
// flight, writes answers in request order. Requests are assessed in groups:
// while kGroupsInFlight groups of this stream are at the backends, newly
// read requests wait and then go together (one gate and one llm call for all
// of them), so a busy stream gets the batch form's cost per scene and an
// idle one the unary form's latency. Deletes itself when gRPC is done with it
// and no assessment still refers to its entries.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "common/rpc/handover_reactor.h"
#include "grace/v1/orchestrator.pb.h"
#include "services/orchestrator/assess_item.h"
#include "services/orchestrator/assessor.h"

namespace grace::services::orchestrator {

// Its StartRead, StartWrite and Finish tell TSan about gRPC's hand-over
// (rpc::HandOverBidiReactor); each reaction takes what gRPC orders before it.
class AssessStreamReactor final
    : public rpc::HandOverBidiReactor<grace::v1::AssessRequest, grace::v1::AssessResponse> {
 public:
  // Starts reading; the assessor must outlive the call. token (may be null)
  // is the stream's --max-inflight slot, held until the reactor goes.
  // request_id goes with every backend call of the stream (its initial
  // metadata must already carry it); a client cancel cancels them.
  AssessStreamReactor(Assessor* assessor, grpc::CallbackServerContext* context,
                      std::shared_ptr<void> token = nullptr, std::string request_id = "");

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override;
  void OnDone() override {
    rpc::tsan::TakeOverAtDone(this);
    Unref();
  }

 private:
  // One request of the stream, from its read until its answer is written.
  struct Entry {
    grace::v1::AssessRequest request;
    grace::v1::AssessResponse response;
    AssessItem item;
    bool assessed = false;
    int64_t bytes = 0;  // of the request, for the byte window
  };
  // Whether another request may be read now (under mu_).
  bool WindowOpenLocked() const;

  static constexpr int kGroupsInFlight = 2;

  // Entries stay in entries_ (so their pointers stay valid) until written.
  void StartGroup(std::vector<Entry*> group);
  void OnAssessed(const std::vector<Entry*>& group);
  Entry* NextWriteLocked();
  bool ShouldFinishLocked();
  grpc::Status FinalStatus() const;
  void Unref();

  Assessor* assessor_;
  // Read once at the start: the context is freed after OnDone, while groups
  // may still be in flight.
  std::chrono::system_clock::time_point client_deadline_;
  const std::string request_id_;
  const std::shared_ptr<CallCancellation> cancellation_ = std::make_shared<CallCancellation>();
  std::mutex mu_;
  std::unique_ptr<Entry> reading_;
  std::map<uint64_t, std::unique_ptr<Entry>> entries_;  // by sequence number
  uint64_t next_seq_ = 0;
  uint64_t next_write_ = 0;
  int in_flight_ = 0;
  int64_t bytes_in_flight_ = 0;
  std::shared_ptr<void> token_;
  bool paused_ = false;
  std::vector<Entry*> waiting_;  // read, not yet sent to the backends
  int groups_in_flight_ = 0;
  bool reads_done_ = false;
  bool writing_ = false;
  bool broken_ = false;
  bool finished_ = false;
  // One for gRPC (released in OnDone), one per group in flight.
  std::atomic<int> refs_{1};
};

}  // namespace grace::services::orchestrator
