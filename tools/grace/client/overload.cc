#include "tools/grace/client/overload.h"

#include <fmt/format.h>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include "common/rpc/channel.h"
#include "common/rpc/metrics.h"
#include "common/rpc/tsan_handover.h"
#include "grace/v1/orchestrator.grpc.pb.h"

namespace grace::client {
namespace {

using Clock = std::chrono::steady_clock;

struct Outcome {
  std::vector<double> served_ms, refused_ms;
  int64_t sent = 0, not_sent = 0, other = 0;
  std::map<std::string, int64_t> codes;

  void Merge(Outcome&& o) {
    served_ms.insert(served_ms.end(), o.served_ms.begin(), o.served_ms.end());
    refused_ms.insert(refused_ms.end(), o.refused_ms.begin(), o.refused_ms.end());
    sent += o.sent;
    not_sent += o.not_sent;
    other += o.other;
    for (auto& [k, v] : o.codes) codes[k] += v;
  }
};

// One connection's share of the open-loop schedule: a sender thread issues
// a unary Assess every `interval` (latency counted from the scheduled time,
// so a late sender does not hide queueing), this thread collects answers.
Outcome OpenLoop(const std::shared_ptr<grpc::Channel>& channel, const OverloadOptions& o, Clock::duration interval,
                 Clock::time_point begin, Clock::time_point end, size_t seed) {
  struct Call {
    grpc::ClientContext ctx;
    grpc::Status status;
    grace::v1::AssessResponse response;
    std::unique_ptr<grpc::ClientAsyncResponseReader<grace::v1::AssessResponse>> reader;
    Clock::time_point scheduled;
  };
  auto stub = grace::v1::OrchestratorService::NewStub(channel);
  grpc::CompletionQueue cq;
  std::atomic<int> outstanding{0};
  std::atomic<bool> sender_done{false};
  Outcome out;
  std::thread sender([&] {
    size_t next = seed;
    for (Clock::time_point at = begin; at < end; at += interval) {
      std::this_thread::sleep_until(at);
      if (outstanding.load() >= o.max_outstanding) {
        ++out.not_sent;  // only the sender writes these two
        continue;
      }
      auto* call = new Call();
      call->scheduled = at;
      call->ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(o.load.deadline_ms));
      ++outstanding;
      ++out.sent;
      call->reader = stub->AsyncAssess(&call->ctx, o.load.pool[next++ % o.load.pool.size()], &cq);
      // The call goes to the completion queue as its tag; the loop below
      // reads it (scheduled, status) once cq returns the tag, which gRPC
      // orders after this Finish inside its uninstrumented queue (TSan saw
      // the write of `scheduled` here and its read there as a race).
      rpc::tsan::HandOver(call, rpc::tsan::Edge::kStart);
      call->reader->Finish(&call->response, &call->status, call);
    }
    sender_done = true;
  });
  Outcome got;
  void* tag;
  bool ok;
  // Until the schedule is over and every call sent has come back.
  for (;;) {
    const auto wait_until = std::chrono::system_clock::now() + std::chrono::milliseconds(50);
    const auto r = cq.AsyncNext(&tag, &ok, wait_until);
    if (r == grpc::CompletionQueue::GOT_EVENT) {
      std::unique_ptr<Call> call(static_cast<Call*>(tag));
      rpc::tsan::TakeOver(call.get(), rpc::tsan::Edge::kStart);
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - call->scheduled).count();
      const grpc::Status& s = call->status;
      if (s.ok()) {
        got.served_ms.push_back(ms);
      } else if (s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) {
        got.refused_ms.push_back(ms);
      } else {
        ++got.other;
        ++got.codes[std::string(rpc::GrpcCodeName(s.error_code()))];
      }
      --outstanding;
    } else if (r == grpc::CompletionQueue::SHUTDOWN) {
      break;
    }
    if (sender_done.load() && outstanding.load() == 0) break;
  }
  sender.join();
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) delete static_cast<Call*>(tag);
  got.sent = out.sent;
  got.not_sent = out.not_sent;
  return got;
}

OverloadRun OneOverloadRun(const OverloadOptions& o, const std::vector<std::shared_ptr<grpc::Channel>>& channels,
                           double rate, int run) {
  const double per_channel = rate / static_cast<double>(channels.size());
  const auto interval = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / per_channel));
  const auto begin = Clock::now() + std::chrono::milliseconds(100);
  const auto end = begin + std::chrono::microseconds(static_cast<int64_t>(o.load.duration_s * 1e6));
  std::vector<std::thread> threads;
  std::mutex mu;
  Outcome total;
  for (size_t c = 0; c < channels.size(); ++c) {
    threads.emplace_back([&, c] {
      // Each channel's schedule is offset so the calls interleave.
      const auto offset = interval * static_cast<int64_t>(c) / static_cast<int64_t>(channels.size());
      Outcome part = OpenLoop(channels[c], o, interval, begin + offset, end, static_cast<size_t>(run * 7919 + c * 104729));
      std::lock_guard<std::mutex> lock(mu);
      total.Merge(std::move(part));
    });
  }
  for (auto& t : threads) t.join();
  OverloadRun r;
  r.sent = total.sent;
  r.not_sent = total.not_sent;
  r.served = static_cast<int64_t>(total.served_ms.size());
  r.refused = static_cast<int64_t>(total.refused_ms.size());
  r.other_errors = total.other;
  r.error_codes = total.codes;
  r.offered_per_s = static_cast<double>(r.sent) / o.load.duration_s;
  r.served_per_s = static_cast<double>(r.served) / o.load.duration_s;
  r.served_p50_ms = Percentile(total.served_ms, 0.50);
  r.served_p99_ms = Percentile(total.served_ms, 0.99);
  r.refused_p99_ms = Percentile(total.refused_ms, 0.99);
  r.refused_share = r.sent > 0 ? static_cast<double>(r.refused) / static_cast<double>(r.sent) : 0;
  return r;
}

}  // namespace

StatusOr<OverloadReport> RunOverload(const OverloadOptions& o) {
  if (o.load.pool.empty()) return InvalidArgument("overload: no scenes to send");
  if (o.factor <= 0 || o.factor > 10) return InvalidArgument("overload: --overload-factor must be in (0, 10]");
  OverloadReport report;
  report.options = o;
  // Unloaded: one call at a time, the median of as many runs as the
  // overload gets (one run's p99 is a handful of calls: a single preempted
  // call on a shared machine moved it 5x).
  LoadOptions unloaded = o.load;
  unloaded.mode = "unary";
  unloaded.concurrency = 1;
  unloaded.connections = 1;
  GRACE_ASSIGN_OR_RETURN(const LoadReport idle, RunLoad(unloaded));
  report.unloaded_p50_ms = idle.median.p50_ms;
  report.unloaded_p99_ms = idle.median.p99_ms;
  // Capacity: closed loop at the limit.
  LoadOptions capacity = o.load;
  capacity.mode = "unary";
  capacity.concurrency = o.capacity_concurrency;
  capacity.runs = 1;
  GRACE_ASSIGN_OR_RETURN(const LoadReport full, RunLoad(capacity));
  report.capacity_per_s = full.median.calls_per_s;
  if (report.capacity_per_s <= 0) return Unavailable("overload: the capacity run answered no call");
  GRACE_ASSIGN_OR_RETURN(const std::string target, rpc::ResolveTarget(o.load.target));
  GRACE_ASSIGN_OR_RETURN(const auto credentials, rpc::MakeChannelCredentials(o.load.security));
  std::vector<std::shared_ptr<grpc::Channel>> channels;
  for (int i = 0; i < std::max(1, o.load.connections); ++i) {
    channels.push_back(NewBenchChannel(target, 1000 + i, credentials, o.load.security));
  }
  for (int run = 0; run < std::max(1, o.load.runs); ++run) {
    report.runs.push_back(OneOverloadRun(o, channels, o.factor * report.capacity_per_s, run));
  }
  auto med = [&](auto field) {
    std::vector<double> v;
    for (const auto& r : report.runs) v.push_back(static_cast<double>(r.*field));
    return Median(v);
  };
  OverloadRun& m = report.median;
  m.offered_per_s = med(&OverloadRun::offered_per_s);
  m.sent = static_cast<int64_t>(med(&OverloadRun::sent));
  m.served = static_cast<int64_t>(med(&OverloadRun::served));
  m.refused = static_cast<int64_t>(med(&OverloadRun::refused));
  m.not_sent = static_cast<int64_t>(med(&OverloadRun::not_sent));
  m.served_per_s = med(&OverloadRun::served_per_s);
  m.served_p50_ms = med(&OverloadRun::served_p50_ms);
  m.served_p99_ms = med(&OverloadRun::served_p99_ms);
  m.refused_p99_ms = med(&OverloadRun::refused_p99_ms);
  m.refused_share = med(&OverloadRun::refused_share);
  for (const auto& r : report.runs) {
    m.other_errors += r.other_errors;
    for (const auto& [k, v] : r.error_codes) m.error_codes[k] += v;
  }
  report.p99_ratio = report.unloaded_p99_ms > 0 ? m.served_p99_ms / report.unloaded_p99_ms : 0;
  return report;
}

nlohmann::json OverloadRun::ToJson() const {
  return {{"offered_per_s", offered_per_s}, {"sent", sent},
          {"served", served},               {"refused", refused},
          {"other_errors", other_errors},   {"error_codes", error_codes},
          {"not_sent", not_sent},           {"served_per_s", served_per_s},
          {"served_p50_ms", served_p50_ms}, {"served_p99_ms", served_p99_ms},
          {"refused_p99_ms", refused_p99_ms}, {"refused_share", refused_share}};
}

nlohmann::json OverloadReport::ToJson() const {
  nlohmann::json runs_json = nlohmann::json::array();
  for (const auto& r : runs) runs_json.push_back(r.ToJson());
  return {{"mode", "overload"},
          {"target", options.load.target},
          {"factor", options.factor},
          {"capacity_concurrency", options.capacity_concurrency},
          {"connections", options.load.connections},
          {"duration_s", options.load.duration_s},
          {"unloaded_p50_ms", unloaded_p50_ms},
          {"unloaded_p99_ms", unloaded_p99_ms},
          {"capacity_per_s", capacity_per_s},
          {"runs", runs_json},
          {"median", median.ToJson()},
          {"served_p99_over_unloaded_p99", p99_ratio}};
}

std::string OverloadReport::ToText() const {
  std::string out = fmt::format(
      "bench assess --mode overload: unloaded p50 {:.2f} ms p99 {:.2f} ms; capacity {:.0f} calls/s at {} in flight; "
      "offering {:.1f}x = {:.0f} calls/s open loop, {} run(s) of {:.0f} s\n",
      unloaded_p50_ms, unloaded_p99_ms, capacity_per_s, options.capacity_concurrency, options.factor,
      options.factor * capacity_per_s, runs.size(), options.load.duration_s);
  auto line = [&](const std::string& label, const OverloadRun& r) {
    out += fmt::format("  {:<8} sent {:>7.0f}/s served {:>7.0f}/s  p50 {:7.2f} ms  p99 {:7.2f} ms  refused {:5.1f}% "
                       "(p99 {:6.2f} ms)  other errors {}  not sent {}\n",
                       label, r.offered_per_s, r.served_per_s, r.served_p50_ms, r.served_p99_ms,
                       100 * r.refused_share, r.refused_p99_ms, r.other_errors, r.not_sent);
  };
  for (size_t i = 0; i < runs.size(); ++i) line(fmt::format("run {}", i + 1), runs[i]);
  line("median", median);
  for (const auto& [code, n] : median.error_codes) out += fmt::format("  other errors {}: {}\n", code, n);
  out += fmt::format("  served p99 / unloaded p99 = {:.2f}\n", p99_ratio);
  return out;
}

}  // namespace grace::client
