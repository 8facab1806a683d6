#include "tools/grace/client/load_generator.h"

#include <fmt/format.h>
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <mutex>
#include <semaphore>
#include <thread>

#include "common/rpc/channel.h"
#include "common/rpc/metrics.h"
#include "grace/v1/orchestrator.grpc.pb.h"

namespace grace::client {
namespace {

using Clock = std::chrono::steady_clock;
using grace::v1::AssessBatchRequest;
using grace::v1::AssessBatchResponse;
using grace::v1::AssessRequest;
using grace::v1::AssessResponse;
using grace::v1::OrchestratorService;

// What one thread saw inside the measured window.
struct Tally {
  int64_t calls = 0, scenes = 0, errors = 0;
  std::map<std::string, int64_t> error_codes;
  std::vector<double> latencies_ms;

  void Merge(Tally&& o) {
    calls += o.calls;
    scenes += o.scenes;
    errors += o.errors;
    for (auto& [k, v] : o.error_codes) error_codes[k] += v;
    latencies_ms.insert(latencies_ms.end(), o.latencies_ms.begin(), o.latencies_ms.end());
  }
};

// The measured window: calls that start at or after `begin` and finish by
// `end` count.
struct Window {
  Clock::time_point begin, end;
  bool Counts(Clock::time_point start, Clock::time_point done) const { return start >= begin && done <= end; }
};

// One completion-queue thread driving `inflight` concurrent unary or batch
// calls until the window ends.
class AsyncDriver {
 public:
  AsyncDriver(std::shared_ptr<grpc::Channel> channel, const LoadOptions& o,
              const std::vector<AssessBatchRequest>& batches, int inflight, size_t seed)
      : stub_(OrchestratorService::NewStub(channel)), o_(o), batches_(batches), inflight_(inflight), next_(seed) {}

  Tally Run(const Window& w) {
    for (int i = 0; i < inflight_; ++i) Issue();
    void* tag;
    bool ok;
    while (outstanding_ > 0 && cq_.Next(&tag, &ok)) {
      auto* call = static_cast<Call*>(tag);
      const auto done = Clock::now();
      --outstanding_;
      if (w.Counts(call->start, done)) Record(*call, done);
      delete call;
      if (done < w.end) Issue();
    }
    cq_.Shutdown();
    while (cq_.Next(&tag, &ok)) {
    }
    return std::move(tally_);
  }

 private:
  struct Call {
    grpc::ClientContext ctx;
    grpc::Status status;
    AssessResponse unary;
    AssessBatchResponse batch;
    std::unique_ptr<grpc::ClientAsyncResponseReader<AssessResponse>> unary_reader;
    std::unique_ptr<grpc::ClientAsyncResponseReader<AssessBatchResponse>> batch_reader;
    Clock::time_point start;
    int scenes = 1;
  };

  void Issue() {
    auto* call = new Call();
    call->ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(o_.deadline_ms));
    call->start = Clock::now();
    if (o_.mode == "batch") {
      const auto& req = batches_[next_++ % batches_.size()];
      call->scenes = req.requests_size();
      call->batch_reader = stub_->AsyncAssessBatch(&call->ctx, req, &cq_);
      call->batch_reader->Finish(&call->batch, &call->status, call);
    } else {
      const auto& req = o_.pool[next_++ % o_.pool.size()];
      call->unary_reader = stub_->AsyncAssess(&call->ctx, req, &cq_);
      call->unary_reader->Finish(&call->unary, &call->status, call);
    }
    ++outstanding_;
  }

  void Record(const Call& call, Clock::time_point done) {
    if (!call.status.ok()) {
      ++tally_.errors;
      tally_.error_codes[std::string(rpc::GrpcCodeName(call.status.error_code()))]++;
      return;
    }
    int ok_scenes = call.scenes;
    if (o_.mode == "batch") {
      for (const auto& r : call.batch.responses()) {
        if (r.has_error() && r.error().code() != 0) {
          --ok_scenes;
          ++tally_.errors;
          tally_.error_codes[std::string(rpc::GrpcCodeName(r.error().code()))]++;
        }
      }
    }
    ++tally_.calls;
    tally_.scenes += ok_scenes;
    tally_.latencies_ms.push_back(std::chrono::duration<double, std::milli>(done - call.start).count());
  }

  std::unique_ptr<OrchestratorService::Stub> stub_;
  const LoadOptions& o_;
  const std::vector<AssessBatchRequest>& batches_;
  int inflight_;
  size_t next_;
  int outstanding_ = 0;
  grpc::CompletionQueue cq_;
  Tally tally_;
};

// One bidirectional stream with up to `window` requests in flight: a writer
// and a reader thread; answers come in request order, so the send times
// form a FIFO.
Tally RunStream(const std::shared_ptr<grpc::Channel>& channel, const LoadOptions& o, const Window& w, size_t seed) {
  auto stub = OrchestratorService::NewStub(channel);
  grpc::ClientContext ctx;
  // A stream lives for the whole run; the per-call deadline does not apply.
  ctx.set_deadline(w.end + std::chrono::seconds(30) - Clock::now() + std::chrono::system_clock::now());
  auto stream = stub->AssessStream(&ctx);
  std::counting_semaphore<1 << 16> slots(o.stream_window);
  std::mutex mu;
  std::deque<Clock::time_point> sent;
  std::atomic<bool> writer_done{false};
  std::atomic<int64_t> written{0};
  Tally tally;
  std::thread writer([&] {
    size_t next = seed;
    while (Clock::now() < w.end) {
      if (!slots.try_acquire_for(std::chrono::milliseconds(100))) continue;
      {
        std::lock_guard<std::mutex> lock(mu);
        sent.push_back(Clock::now());
      }
      if (!stream->Write(o.pool[next++ % o.pool.size()])) break;
      ++written;
    }
    writer_done = true;
    stream->WritesDone();
  });
  AssessResponse resp;
  while (stream->Read(&resp)) {
    const auto done = Clock::now();
    Clock::time_point start;
    {
      std::lock_guard<std::mutex> lock(mu);
      start = sent.front();
      sent.pop_front();
    }
    slots.release();
    if (!w.Counts(start, done)) continue;
    if (resp.has_error() && resp.error().code() != 0) {
      ++tally.errors;
      tally.error_codes[std::string(rpc::GrpcCodeName(resp.error().code()))]++;
      continue;
    }
    ++tally.calls;
    ++tally.scenes;
    tally.latencies_ms.push_back(std::chrono::duration<double, std::milli>(done - start).count());
  }
  writer.join();
  const grpc::Status st = stream->Finish();
  if (!st.ok()) {
    ++tally.errors;
    tally.error_codes[std::string(rpc::GrpcCodeName(st.error_code()))]++;
  }
  return tally;
}

RunResult OneRun(const LoadOptions& o, const std::vector<std::shared_ptr<grpc::Channel>>& channels,
                 const std::vector<AssessBatchRequest>& batches, int run) {
  Window w;
  w.begin = Clock::now() + std::chrono::microseconds(static_cast<int64_t>(o.warmup_s * 1e6));
  w.end = w.begin + std::chrono::microseconds(static_cast<int64_t>(o.duration_s * 1e6));
  std::vector<std::thread> threads;
  std::mutex mu;
  Tally total;
  const int workers = o.mode == "stream" ? o.concurrency : static_cast<int>(channels.size());
  for (int t = 0; t < workers; ++t) {
    threads.emplace_back([&, t] {
      const auto& channel = channels[static_cast<size_t>(t) % channels.size()];
      const size_t seed = static_cast<size_t>(run * 7919 + t * 104729);
      Tally tally;
      if (o.mode == "stream") {
        tally = RunStream(channel, o, w, seed);
      } else {
        // Spread the in-flight calls over the connection threads.
        const int inflight = o.concurrency / workers + (t < o.concurrency % workers ? 1 : 0);
        if (inflight == 0) return;
        AsyncDriver driver(channel, o, batches, inflight, seed);
        tally = driver.Run(w);
      }
      std::lock_guard<std::mutex> lock(mu);
      total.Merge(std::move(tally));
    });
  }
  for (auto& t : threads) t.join();
  RunResult r;
  r.seconds = o.duration_s;
  r.calls = total.calls;
  r.scenes = total.scenes;
  r.errors = total.errors;
  r.error_codes = total.error_codes;
  r.calls_per_s = static_cast<double>(r.calls) / r.seconds;
  r.scenes_per_s = static_cast<double>(r.scenes) / r.seconds;
  r.p50_ms = Percentile(total.latencies_ms, 0.50);
  r.p90_ms = Percentile(total.latencies_ms, 0.90);
  r.p99_ms = Percentile(total.latencies_ms, 0.99);
  r.max_ms = total.latencies_ms.empty() ? 0 : *std::max_element(total.latencies_ms.begin(), total.latencies_ms.end());
  return r;
}

}  // namespace

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

double Percentile(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  const size_t k = static_cast<size_t>(std::max(0.0, std::ceil(q * static_cast<double>(v.size())) - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

std::shared_ptr<grpc::Channel> NewBenchChannel(const std::string& target, int index,
                                          const std::shared_ptr<grpc::ChannelCredentials>& credentials,
                                          const rpc::ChannelSecurityOptions& security) {
  grpc::ChannelArguments args;
  rpc::AddChannelSecurityArgs(security, &args);
  // Distinct channel args give each channel its own connection.
  args.SetInt("grace.bench.connection", index);
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetMaxReceiveMessageSize(64 * 1024 * 1024);
  return grpc::CreateCustomChannel(target, credentials, args);
}

RunResult MedianOf(const std::vector<RunResult>& runs) {
  RunResult m;
  auto med = [&](auto field) {
    std::vector<double> v;
    for (const auto& r : runs) v.push_back(static_cast<double>(r.*field));
    return Median(v);
  };
  m.seconds = med(&RunResult::seconds);
  m.calls = static_cast<int64_t>(med(&RunResult::calls));
  m.scenes = static_cast<int64_t>(med(&RunResult::scenes));
  m.calls_per_s = med(&RunResult::calls_per_s);
  m.scenes_per_s = med(&RunResult::scenes_per_s);
  m.p50_ms = med(&RunResult::p50_ms);
  m.p90_ms = med(&RunResult::p90_ms);
  m.p99_ms = med(&RunResult::p99_ms);
  m.max_ms = med(&RunResult::max_ms);
  for (const auto& r : runs) {
    m.errors += r.errors;
    for (const auto& [k, v] : r.error_codes) m.error_codes[k] += v;
  }
  return m;
}

StatusOr<LoadReport> RunLoad(const LoadOptions& o) {
  if (o.mode != "unary" && o.mode != "batch" && o.mode != "stream") {
    return InvalidArgument("--mode '" + o.mode + "' is not unary, batch or stream");
  }
  if (o.pool.empty()) return InvalidArgument("no scenes to send");
  if (o.concurrency < 1 || o.runs < 1 || o.duration_s <= 0 || o.batch_size < 1 || o.connections < 1) {
    return InvalidArgument("--concurrency, --runs, --duration-s, --batch-size and --connections must be positive");
  }
  // Loopback only: this is a benchmark of our own stack, not a load test
  // tool to point at someone else's server.
  const bool loopback = o.target.rfind("127.", 0) == 0 || o.target.rfind("localhost:", 0) == 0 ||
                        o.target.rfind("[::1]:", 0) == 0;
  if (!loopback) return InvalidArgument("--orchestrator must be a loopback address (127.x.x.x:PORT or localhost:PORT)");
  if (o.duration_s > 120 || o.runs > 20) return InvalidArgument("bench is bounded: --duration-s <= 120, --runs <= 20");
  GRACE_ASSIGN_OR_RETURN(const std::string target, rpc::ResolveTarget(o.target));
  std::vector<std::shared_ptr<grpc::Channel>> channels;
  GRACE_ASSIGN_OR_RETURN(const auto credentials, rpc::MakeChannelCredentials(o.security));
  for (int i = 0; i < o.connections; ++i) channels.push_back(NewBenchChannel(target, i, credentials, o.security));
  for (auto& c : channels) {
    if (!c->WaitForConnected(std::chrono::system_clock::now() + std::chrono::seconds(5))) {
      return Unavailable("cannot connect to the orchestrator at " + o.target);
    }
  }
  std::vector<AssessBatchRequest> batches;
  if (o.mode == "batch") {
    const size_t distinct = std::max<size_t>(1, std::min<size_t>(16, o.pool.size() / static_cast<size_t>(o.batch_size)));
    for (size_t b = 0; b < distinct; ++b) {
      AssessBatchRequest req;
      for (int i = 0; i < o.batch_size; ++i) {
        *req.add_requests() = o.pool[(b * static_cast<size_t>(o.batch_size) + static_cast<size_t>(i)) % o.pool.size()];
      }
      batches.push_back(std::move(req));
    }
  }
  LoadReport report;
  report.options = o;
  for (int run = 0; run < o.runs; ++run) report.runs.push_back(OneRun(o, channels, batches, run));
  report.median = MedianOf(report.runs);
  return report;
}

nlohmann::json RunResult::ToJson() const {
  return {{"seconds", seconds},         {"calls", calls},   {"scenes", scenes},   {"errors", errors},
          {"error_codes", error_codes}, {"calls_per_s", calls_per_s}, {"scenes_per_s", scenes_per_s},
          {"p50_ms", p50_ms},           {"p90_ms", p90_ms}, {"p99_ms", p99_ms},   {"max_ms", max_ms}};
}

nlohmann::json LoadReport::ToJson() const {
  nlohmann::json runs_json = nlohmann::json::array();
  for (const auto& r : runs) runs_json.push_back(r.ToJson());
  return {{"mode", options.mode},
          {"target", options.target},
          {"tls", options.security.tls()},
          {"mtls", !options.security.tls_client_cert.empty()},
          {"token", !options.security.token_file.empty()},
          {"concurrency", options.concurrency},
          {"batch_size", options.mode == "batch" ? options.batch_size : 1},
          {"stream_window", options.stream_window},
          {"connections", options.connections},
          {"duration_s", options.duration_s},
          {"warmup_s", options.warmup_s},
          {"distinct_scenes", options.pool.size()},
          {"runs", runs_json},
          {"median", median.ToJson()}};
}

std::string LoadReport::ToText() const {
  const rpc::ChannelSecurityOptions& sec = options.security;
  const std::string transport = !sec.tls()                      ? "plaintext"
                                : sec.tls_client_cert.empty()   ? "TLS"
                                                                : "mTLS";
  std::string out = fmt::format("bench assess --mode {} ({}{}): {} in flight{}, {} run(s) of {:.0f} s ({} distinct scenes)\n",
                                options.mode, transport, sec.token_file.empty() ? "" : " + token", options.concurrency,
                                options.mode == "batch"  ? fmt::format(", {} scenes per call", options.batch_size)
                                : options.mode == "stream" ? fmt::format(" streams x window {}", options.stream_window)
                                                           : "",
                                runs.size(), options.duration_s, options.pool.size());
  auto line = [&](const std::string& label, const RunResult& r) {
    out += fmt::format("  {:<8} {:>9.0f} calls/s {:>10.0f} scenes/s   p50 {:6.2f} ms  p90 {:6.2f} ms  p99 {:6.2f} ms  "
                       "max {:7.2f} ms  errors {}\n",
                       label, r.calls_per_s, r.scenes_per_s, r.p50_ms, r.p90_ms, r.p99_ms, r.max_ms, r.errors);
  };
  for (size_t i = 0; i < runs.size(); ++i) line(fmt::format("run {}", i + 1), runs[i]);
  line("median", median);
  for (const auto& [code, n] : median.error_codes) out += fmt::format("  errors {}: {}\n", code, n);
  return out;
}

}  // namespace grace::client
