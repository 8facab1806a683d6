// Soak: the four services under a paced mix of every call form for a given
// time -- valid unary and batch calls, bad input, whole streams, streams
// cancelled mid-way -- with a SIGHUP reload of the gate and the autoencoder
// half way. At the end: no valid call failed, every service still runs, its
// resident memory grew less than 5% after warm-up, and its open file
// descriptors and threads are back to where they were, idle, after warm-up.
//
// Knobs (environment; a bad value fails the test naming it):
//   GRACE_SOAK_SECONDS        length of the load (default 60; the ctest)
//   GRACE_SOAK_RATE           calls per second over all workers (default 200)
//   GRACE_SOAK_CANCEL_STREAMS 1 = include streams cancelled mid-way (default 1)
//   GRACE_SOAK_SETTLE_SECONDS how long the processes may take, once the load
//                             stops, to get back to the baseline's file
//                             descriptors and threads (default 60)
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/types.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "tests/integration/test_support.h"
#include "tools/grace/client/process.h"
#include "tools/grace/client/scene_file.h"

namespace grace::itest {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// An integer knob from the environment within [lo, hi]; an error names it.
StatusOr<int> EnvInt(const char* name, int fallback, int lo, int hi) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  char* end = nullptr;
  const long n = std::strtol(v, &end, 10);
  if (*end != '\0' || n < lo || n > hi) {
    return InvalidArgument(std::string(name) + "='" + v + "': expected a whole number in " + std::to_string(lo) +
                           ".." + std::to_string(hi));
  }
  return static_cast<int>(n);
}

struct ProcSample {
  int64_t rss = 0;
  int fds = 0;
  int threads = 0;
  // Threads of gRPC's own pools (its executor, "default-executor", grows to
  // 2 x cores and never shrinks; its event engine pool likewise grows under
  // load): when they reach their size after the warm-up sample is taken is
  // up to gRPC, so they are checked against a cap, not the warm-up count.
  int pooled = 0;
  int own() const { return threads - pooled; }
  std::string thread_names;  // "grpc_global_tim x1, default-execu x4, ..." (for a failure message)
};

ProcSample Sample(pid_t pid) {
  ProcSample s;
  s.rss = client::ResidentBytes(pid);
  std::error_code ec;
  for (auto it = fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec);
       !ec && it != fs::directory_iterator(); it.increment(ec)) {
    ++s.fds;
  }
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("Threads:", 0) == 0) s.threads = std::atoi(line.c_str() + 8);
  }
  const auto names = client::ThreadsByName(pid);
  for (const auto& [name, n] : names) {
    if (client::IsGrpcPoolThread(name)) s.pooled += n;
  }
  s.thread_names = client::DescribeThreads(names);
  return s;
}

// What the workers did, and the first few failures of valid calls.
struct Tally {
  std::atomic<int64_t> unary{0}, batch{0}, bad{0}, streams{0}, cancelled{0}, failed{0};
  std::mutex mu;
  std::vector<std::string> failures;
  void Fail(const std::string& what) {
    ++failed;
    std::lock_guard<std::mutex> lock(mu);
    if (failures.size() < 10) failures.push_back(what);
  }
};

std::unique_ptr<grpc::ClientContext> Context(int ms) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(ms));
  return ctx;
}

// One stream of n requests. cancel_after >= 0: cancel once that many
// answers have come back (the client hangs up while the server still works).
void Stream(grace::v1::OrchestratorService::Stub& stub, const std::vector<grace::v1::AssessRequest>& pool,
            size_t start, int n, int cancel_after, Tally* tally) {
  auto ctx = Context(10000);
  auto stream = stub.AssessStream(ctx.get());
  for (int i = 0; i < n; ++i) {
    if (!stream->Write(pool[(start + i) % pool.size()])) break;
  }
  if (cancel_after < 0) stream->WritesDone();
  grace::v1::AssessResponse response;
  int read = 0;
  while (stream->Read(&response)) {
    ++read;
    if (cancel_after >= 0 && read == cancel_after) ctx->TryCancel();
  }
  const grpc::Status st = stream->Finish();
  if (cancel_after >= 0) {
    ++tally->cancelled;
    if (!st.ok() && st.error_code() != grpc::StatusCode::CANCELLED) {
      tally->Fail("cancelled stream ended with " + std::to_string(st.error_code()) + ": " + st.error_message());
    }
    return;
  }
  ++tally->streams;
  if (!st.ok() || read != n) {
    tally->Fail("stream: " + std::to_string(read) + "/" + std::to_string(n) + " answers, status " +
                std::to_string(st.error_code()) + " " + st.error_message());
  }
}

void Worker(const std::string& address, const std::vector<grace::v1::AssessRequest>& pool, int worker,
            double calls_per_s, Clock::time_point end, bool cancel_streams, Tally* tally) {
  auto stub = OrchestratorStub(address);
  const auto period = std::chrono::duration<double>(1.0 / calls_per_s);
  auto next = Clock::now();
  for (size_t i = worker * 7919; Clock::now() < end; ++i) {
    next += std::chrono::duration_cast<Clock::duration>(period);
    std::this_thread::sleep_until(next);
    const auto& request = pool[i % pool.size()];
    switch (i % 20) {
      case 14:
      case 15: {  // AssessBatch of 10
        grace::v1::AssessBatchRequest req;
        for (int k = 0; k < 10; ++k) *req.add_requests() = pool[(i + k) % pool.size()];
        grace::v1::AssessBatchResponse resp;
        auto ctx = Context(10000);
        const grpc::Status st = stub->AssessBatch(ctx.get(), req, &resp);
        ++tally->batch;
        if (!st.ok() || resp.responses_size() != 10) {
          tally->Fail("AssessBatch: " + std::to_string(st.error_code()) + " " + st.error_message());
          break;
        }
        for (const auto& r : resp.responses()) {
          if (r.has_error()) tally->Fail("AssessBatch item " + r.scene_id() + ": " + r.error().message());
        }
        break;
      }
      case 16: {  // bad input: 5 features instead of 29 must be refused, not crash or hang
        grace::v1::AssessRequest bad = request;
        bad.mutable_scene()->mutable_features()->Truncate(5);
        grace::v1::AssessResponse resp;
        auto ctx = Context(5000);
        const grpc::Status st = stub->Assess(ctx.get(), bad, &resp);
        ++tally->bad;
        if (st.error_code() != grpc::StatusCode::INVALID_ARGUMENT) {
          tally->Fail("bad input answered " + std::to_string(st.error_code()) + " " + st.error_message() +
                      ", expected INVALID_ARGUMENT");
        }
        break;
      }
      case 17:
        Stream(*stub, pool, i, 8, -1, tally);
        break;
      case 18:
        if (cancel_streams) {
          Stream(*stub, pool, i, 16, 2, tally);
          break;
        }
        [[fallthrough]];
      default: {
        grace::v1::AssessResponse resp;
        auto ctx = Context(5000);
        const grpc::Status st = stub->Assess(ctx.get(), request, &resp);
        ++tally->unary;
        if (!st.ok()) tally->Fail("Assess: " + std::to_string(st.error_code()) + " " + st.error_message());
      }
    }
  }
}

std::string Mb(int64_t bytes) {
  std::ostringstream os;
  os.precision(1);
  os << std::fixed << bytes / 1048576.0 << " MB";
  return os.str();
}

TEST(Soak, MixedLoadWithReloadFailsNoValidCallAndReturnsToBaseline) {
  GRACE_REQUIRE_STACK(f);
  auto seconds = EnvInt("GRACE_SOAK_SECONDS", 60, 10, 86400);
  auto rate = EnvInt("GRACE_SOAK_RATE", 200, 1, 100000);
  auto cancel = EnvInt("GRACE_SOAK_CANCEL_STREAMS", 1, 0, 1);
  auto settle_limit = EnvInt("GRACE_SOAK_SETTLE_SECONDS", 60, 1, 3600);
  for (const Status& st : {seconds.status(), rate.status(), cancel.status(), settle_limit.status()}) {
    ASSERT_TRUE(st.ok()) << st.ToString();
  }

  const std::string dir = TestDir("soak");
  // Own copies of the artifacts: SIGHUP reloads them from these paths.
  Fixture local = f;
  local.gate_model = dir + "/gate.model";
  local.autoencoder_model = dir + "/autoencoder.model";
  fs::copy_file(f.gate_model, local.gate_model, fs::copy_options::overwrite_existing);
  fs::copy_file(f.autoencoder_model, local.autoencoder_model, fs::copy_options::overwrite_existing);
  auto stack = StartStack(local, dir);
  ASSERT_TRUE(stack.ok()) << stack.status().ToString();

  // The fixture's scenes with their explanations (all three routes).
  auto file = client::ReadSceneFile(f.data);
  ASSERT_TRUE(file.ok()) << file.status().ToString();
  ASSERT_FALSE(file->requests.empty());
  const std::vector<grace::v1::AssessRequest>& pool = file->requests;

  const std::vector<client::ServiceProcess*> procs = (*stack)->All();
  const int workers = 4;
  Tally tally;
  // Runs the workers until `end`, then waits for them.
  auto load = [&](Clock::time_point end) {
    std::vector<std::thread> threads;
    for (int w = 0; w < workers; ++w) {
      threads.emplace_back(Worker, (*stack)->orchestrator().address(), std::cref(pool), w,
                           static_cast<double>(*rate) / workers, end, *cancel == 1, &tally);
    }
    return threads;
  };
  std::vector<ProcSample> idle, warm, last;
  for (auto* p : procs) idle.push_back(Sample(p->pid()));
  // Warm-up: a fifth of the run, at least 5 s. Channels connect and gRPC's
  // thread pools grow on first traffic, so the baseline is taken after it,
  // once idle again (1 s).
  const auto warm_time = std::max(std::chrono::seconds(5), std::chrono::seconds(*seconds / 5));
  for (auto& t : load(Clock::now() + warm_time)) t.join();
  std::this_thread::sleep_for(std::chrono::seconds(1));
  for (auto* p : procs) warm.push_back(Sample(p->pid()));
  // The rest, with a reload of both models half way.
  const auto start = Clock::now();
  const auto rest = std::chrono::seconds(*seconds) - warm_time;
  auto threads = load(start + rest);
  std::this_thread::sleep_until(start + rest / 2);
  (*stack)->gates()[0]->Signal(SIGHUP);
  (*stack)->autoencoders()[0]->Signal(SIGHUP);
  for (auto& t : threads) t.join();

  // Idle again: gRPC's idle pool threads and closed connections go away
  // lazily (an orchestrator once had 17 threads against 16 ten seconds after
  // the load), so poll until every process is back to its baseline, for at
  // most GRACE_SOAK_SETTLE_SECONDS; a leaked thread or descriptor never
  // comes back and fails the checks below with the last sample.
  // gRPC's pools are sized from the cores (executor 2 x cores); twice that
  // again leaves room for the event engine's pool, and a thread leaked per
  // call or per stream still passes it within seconds.
  const int pool_cap = 4 * static_cast<int>(std::max(2u, std::thread::hardware_concurrency()));
  const auto settle_start = Clock::now();
  const auto settle_end = settle_start + std::chrono::seconds(*settle_limit);
  bool settled = false;
  while (!settled) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    last.clear();
    settled = true;
    for (size_t i = 0; i < procs.size(); ++i) {
      last.push_back(Sample(procs[i]->pid()));
      settled = settled && last[i].fds <= warm[i].fds && last[i].own() <= warm[i].own() &&
                last[i].pooled <= std::max(warm[i].pooled, pool_cap);
    }
    if (Clock::now() >= settle_end) break;
  }
  const double settle_s = std::chrono::duration<double>(Clock::now() - settle_start).count();

  std::ostringstream report;
  report << "soak " << *seconds << " s at " << *rate << " calls/s: " << tally.unary << " unary, " << tally.batch
         << " batches of 10, " << tally.bad << " bad inputs, " << tally.streams << " streams, " << tally.cancelled
         << " cancelled streams, " << tally.failed << " failed; " << (settled ? "back to baseline" : "NOT back to baseline")
         << " " << settle_s << " s after the load (limit " << *settle_limit << " s)\n";
  for (size_t i = 0; i < procs.size(); ++i) {
    report << "  " << procs[i]->name() << ": rss " << Mb(idle[i].rss) << " at start, " << Mb(warm[i].rss)
           << " after warm-up, " << Mb(last[i].rss) << " at the end (" << std::showpos
           << (warm[i].rss ? 100.0 * (last[i].rss - warm[i].rss) / warm[i].rss : 0) << std::noshowpos
           << "%); fds " << idle[i].fds << " / " << warm[i].fds << " / " << last[i].fds << "; threads "
           << idle[i].threads << " / " << warm[i].threads << " / " << last[i].threads << " (gRPC pools " << idle[i].pooled
           << " / " << warm[i].pooled << " / " << last[i].pooled << ")\n";
  }
  std::cout << report.str();
  {
    std::lock_guard<std::mutex> lock(tally.mu);
    for (const auto& failure : tally.failures) ADD_FAILURE() << "valid call failed: " << failure;
  }
  EXPECT_EQ(tally.failed, 0);
  EXPECT_GT(tally.unary, 0);
  for (size_t i = 0; i < procs.size(); ++i) {
    EXPECT_TRUE(procs[i]->Running()) << procs[i]->name() << " died; log " << procs[i]->log_file() << ":\n"
                                     << client::TailOfFile(procs[i]->log_file());
    // The reload half way is part of the check: CI once saw the autoencoder
    // end 5.2% up, the parse's freed pages kept by glibc after SIGHUP
    // (Reloadable now trims after a load).
    EXPECT_LE(last[i].rss, warm[i].rss * 105 / 100) << procs[i]->name() << " grew more than 5% after warm-up";
    EXPECT_LE(last[i].fds, warm[i].fds) << procs[i]->name() << " holds more file descriptors than after warm-up";
    EXPECT_LE(last[i].pooled, std::max(warm[i].pooled, pool_cap))
        << procs[i]->name() << " runs more gRPC pool threads than their cap " << pool_cap << ": "
        << last[i].thread_names;
    EXPECT_LE(last[i].own(), warm[i].own())
        << procs[i]->name() << " runs more threads (outside gRPC's pools) than after warm-up: " << warm[i].thread_names << " after warm-up, "
        << last[i].thread_names << " at the end";
  }
}

}  // namespace
}  // namespace grace::itest
