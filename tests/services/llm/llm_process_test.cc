// grace-llm as real processes: two replicas sharing a real redis-server, a
// corrupt SQLite file refused at start, and the caller's deadline and
// cancellation reaching the backend's HTTP connection.
#include <fcntl.h>

#include <filesystem>
#include <fstream>

#include <grpcpp/grpcpp.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <hiredis/hiredis.h>

#include "common/api/convert.h"
#include "common/data/twin.h"
#include "grace/v1/llm.grpc.pb.h"
#include "tests/common/core/time_scale.h"
#include "tests/services/llm/fake_openai_server.h"
#include "tools/grace/client/process.h"
#include "tests/services/llm/process_util.h"

namespace grace::testing {
namespace {

const std::string kGraceLlm = std::string(GRACE_BINARY_DIR) + "/services/llm/grace-llm";

std::string Temp(const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) / ("grace_llmp_" + std::to_string(getpid()) + "_" + name))
      .string();
}


std::unique_ptr<grace::v1::LlmService::Stub> Connect(int port) {
  return grace::v1::LlmService::NewStub(
      grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials()));
}


template <typename Pred>
bool WaitFor(Pred pred, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

// grace-llm on the OpenAI-compatible test server, no L2, and a first call
// answered so that the threads serving needs exist; then the backend
// answers only after 30 s.
class SlowBackendTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(access(kGraceLlm.c_str(), X_OK), 0) << kGraceLlm << " not built";
    backend_.Start();
    const std::string port_file = Temp("slow.port");
    std::filesystem::remove(port_file);
    llm_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{kGraceLlm, "--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0",
                                 "--port-file", port_file, "--backend", "openai-chat", "--base-url",
                                 backend_.base_url(), "--model-id", "slow-model", "--cache-l2", "none"},
        Temp("slow.log"));
    const int port = ReadGrpcPort(port_file, std::chrono::seconds(20));
    ASSERT_GT(port, 0) << llm_->Log();
    const int metrics_port = ReadPort(port_file, "metrics", std::chrono::seconds(1));
    ASSERT_GT(metrics_port, 0) << llm_->Log();
    metrics_url_ = "http://127.0.0.1:" + std::to_string(metrics_port) + "/metrics";
    stub_ = Connect(port);
    grace::v1::ScoreResponse resp;
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub_->Score(&ctx, Request("warm-up", false), &resp).ok()) << llm_->Log();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    baseline_threads_ = client::OwnThreadCount(llm_->pid());
    ASSERT_GT(baseline_threads_, 0);
    backend_.set_slow_ms(30000);
    backend_.SetMode(FakeOpenAiServer::Mode::kSlow);
  }

  // One action (one HTTP request) unless every action is asked for.
  static grace::v1::ScoreRequest Request(const std::string& id, bool one_action = true) {
    grace::v1::ScoreRequest req;
    api::SceneToProto(data::GenerateScene(std::hash<std::string>{}(id), id, core::Robot::kPepper), req.add_scenes());
    if (one_action) req.add_actions(grace::v1::ACTION_CARRY_DRINKS);
    return req;
  }

  // Calls on grace-llm's worker pool, running or queued; -1 unreadable.
  double WorkerCalls() const {
    auto text = client::HttpGet(metrics_url_);
    if (!text.ok() || text->find("grace_llm_worker_calls{") == std::string::npos) return -1;
    return client::SumMetric(*text, "grace_llm_worker_calls");
  }

  // Nothing of the ended call is left: no worker still runs or queues it,
  // and the process's own threads are back to their count before it
  // (gRPC's self-sizing pools are not compared: client::IsGrpcPoolThread).
  void ExpectNothingLeftBehind() {
    EXPECT_TRUE(WaitFor([&] { return WorkerCalls() == 0; }, std::chrono::seconds(10)))
        << "grace_llm_worker_calls: " << WorkerCalls();
    EXPECT_TRUE(WaitFor([&] { return client::OwnThreadCount(llm_->pid()) <= baseline_threads_; },
                        std::chrono::seconds(10)))
        << "threads outside gRPC's pools: " << client::OwnThreadCount(llm_->pid())
        << ", before the call: " << baseline_threads_ << " ("
        << client::DescribeThreads(client::ThreadsByName(llm_->pid())) << ")";
    RecordProperty("own_threads_before", baseline_threads_);
    RecordProperty("own_threads_after", client::OwnThreadCount(llm_->pid()));
  }

  FakeOpenAiServer backend_;
  std::unique_ptr<ChildProcess> llm_;
  std::unique_ptr<grace::v1::LlmService::Stub> stub_;
  std::string metrics_url_;
  int baseline_threads_ = 0;
};

TEST_F(SlowBackendTest, DeadlineEndsTheCallAndClosesTheBackendConnection) {
  const int before = backend_.requests();
  const auto start = std::chrono::steady_clock::now();
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(500));
  grace::v1::ScoreResponse resp;
  const auto status = stub_->Score(&ctx, Request("deadline"), &resp);
  const double call_ms = MsSince(start);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << status.error_message();
  EXPECT_LT(call_ms, 700);
  RecordProperty("call_ms", static_cast<int>(call_ms));
  EXPECT_EQ(backend_.requests(), before + 1);
  // grace-llm gave the HTTP attempt only what was left of the 500 ms: the
  // server sees the connection closed then, not after --backend-timeout-ms.
  ASSERT_TRUE(WaitFor([&] { return backend_.abandoned() == 1; }, std::chrono::seconds(2))) << llm_->Log();
  EXPECT_LT(backend_.last_abandoned_after_ms(), 1000);
  EXPECT_GE(backend_.last_abandoned_after_ms(), 300);
  RecordProperty("backend_saw_close_after_ms", backend_.last_abandoned_after_ms());
  ExpectNothingLeftBehind();
}

TEST_F(SlowBackendTest, CancelledCallStopsItsBackendRequest) {
  const int before = backend_.requests();
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
  grpc::Status status;
  std::thread caller([&] {
    grace::v1::ScoreResponse resp;
    status = stub_->Score(&ctx, Request("cancelled"), &resp);
  });
  ASSERT_TRUE(WaitFor([&] { return backend_.requests() == before + 1; }, std::chrono::seconds(5)));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(WorkerCalls(), 1);  // the call holds a worker while its backend request waits
  const auto cancelled_at = std::chrono::steady_clock::now();
  ctx.TryCancel();
  caller.join();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::CANCELLED) << status.error_message();
  // Upper bounds, scaled under the sanitizers (tests/common/core/time_scale.h):
  // under TSan with ctest -j2 on a loaded machine the close took over 2 s
  // once, with no report, while the same test alone passed twice. Still far
  // below the fake server's 30 s, which an uncancelled request would wait.
  ASSERT_TRUE(WaitFor([&] { return backend_.abandoned() == 1; },
                      std::chrono::milliseconds(static_cast<int>(test_time::ScaledMs(2000)))))
      << llm_->Log();
  EXPECT_LT(MsSince(cancelled_at), test_time::ScaledMs(1000));
  RecordProperty("backend_saw_close_after_cancel_ms", static_cast<int>(MsSince(cancelled_at)));
  EXPECT_EQ(backend_.requests(), before + 1);  // not retried
  ExpectNothingLeftBehind();
  // The service goes on: once the backend answers, the same scene is scored.
  backend_.SetMode(FakeOpenAiServer::Mode::kOk);
  grpc::ClientContext again;
  grace::v1::ScoreResponse resp;
  const auto ok = stub_->Score(&again, Request("cancelled"), &resp);
  ASSERT_TRUE(ok.ok()) << ok.error_message();
  EXPECT_EQ(resp.results(0).scores(0).cache_tier(), grace::v1::CACHE_TIER_BACKEND);
}

TEST(LlmProcessTest, TwoReplicasShareTheRedisCache) {
  const std::string redis = FindRedisServer();
  if (redis.empty()) GTEST_SKIP() << "redis-server is not installed (apt-get install redis-server)";
  ASSERT_EQ(access(kGraceLlm.c_str(), X_OK), 0) << kGraceLlm << " not built";
  const int redis_port = FreePort();
  ChildProcess redis_server({redis, "--port", std::to_string(redis_port), "--bind", "127.0.0.1", "--save", "",
                             "--appendonly", "no"},
                            Temp("redis.log"));
  for (int i = 0; i < 200 && !RedisAnswers(redis_port); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(RedisAnswers(redis_port)) << redis_server.Log();

  FakeOpenAiServer backend;
  backend.Start();
  auto start = [&](const std::string& name) {
    const std::string port_file = Temp(name + ".port");
    std::filesystem::remove(port_file);
    auto p = std::make_unique<ChildProcess>(
        std::vector<std::string>{kGraceLlm, "--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0",
                                 "--port-file", port_file, "--backend", "openai-chat", "--base-url",
                                 backend.base_url(), "--model-id", "shared-model", "--cache-l2",
                                 "redis://127.0.0.1:" + std::to_string(redis_port)},
        Temp(name + ".log"));
    return std::make_pair(std::move(p), ReadGrpcPort(port_file, std::chrono::seconds(20)));
  };
  auto [a, a_port] = start("a");
  ASSERT_GT(a_port, 0) << a->Log();
  auto [b, b_port] = start("b");
  ASSERT_GT(b_port, 0) << b->Log();

  grace::v1::ScoreRequest req;
  api::SceneToProto(data::GenerateScene(5, "redis-scene", core::Robot::kPr2), req.add_scenes());
  grace::v1::ScoreResponse first, second;
  {
    grpc::ClientContext ctx;
    auto s = Connect(a_port)->Score(&ctx, req, &first);
    ASSERT_TRUE(s.ok()) << s.error_message() << a->Log();
  }
  ASSERT_EQ(first.results(0).scores_size(), 9);
  EXPECT_EQ(first.results(0).scores(0).cache_tier(), grace::v1::CACHE_TIER_BACKEND);
  const int calls = backend.requests();
  EXPECT_EQ(calls, 9);
  {
    grpc::ClientContext ctx;
    auto s = Connect(b_port)->Score(&ctx, req, &second);
    ASSERT_TRUE(s.ok()) << s.error_message() << b->Log();
  }
  EXPECT_EQ(backend.requests(), calls);  // the second replica did not ask the backend
  for (int i = 0; i < 9; ++i) {
    EXPECT_EQ(second.results(0).scores(i).cache_tier(), grace::v1::CACHE_TIER_L2_REDIS);
    EXPECT_EQ(second.results(0).scores(i).expected_score(), first.results(0).scores(i).expected_score());
  }
  grace::v1::CacheStats stats;
  grpc::ClientContext ctx;
  ASSERT_TRUE(Connect(b_port)->GetCacheStats(&ctx, {}, &stats).ok());
  EXPECT_EQ(stats.l2_kind(), "redis");
  EXPECT_EQ(stats.l2_entries(), 9);
  EXPECT_EQ(stats.hits_l2(), 9);
}

TEST(LlmProcessTest, CorruptSqliteFileStopsTheServiceWithAClearMessage) {
  ASSERT_EQ(access(kGraceLlm.c_str(), X_OK), 0) << kGraceLlm << " not built";
  const std::string path = Temp("corrupt.sqlite");
  {
    std::ofstream out(path, std::ios::binary);
    out << "this is not a database, it is a text file that happens to be called .sqlite\n";
    for (int i = 0; i < 2048; ++i) out.put(static_cast<char>(i % 256));
  }
  ChildProcess p({kGraceLlm, "--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0", "--cache-l2",
                  "sqlite:" + path},
                 Temp("corrupt.log"));
  const int code = p.WaitExit(std::chrono::seconds(20));
  EXPECT_EQ(code, 2) << p.Log();
  EXPECT_THAT(p.Log(), ::testing::HasSubstr("not a database"));
  EXPECT_THAT(p.Log(), ::testing::HasSubstr(path));
}

TEST(LlmProcessTest, RunsWithNoFlagsOnSimAndDefaultSqlite) {
  ASSERT_EQ(access(kGraceLlm.c_str(), X_OK), 0) << kGraceLlm << " not built";
  const std::string dir = Temp("cachedir");
  std::filesystem::remove_all(dir);
  const std::string port_file = Temp("noflags.port");
  std::filesystem::remove(port_file);
  // Only where to listen and where the default cache goes (env fallbacks).
  setenv("GRACE_CACHE_DIR", dir.c_str(), 1);
  setenv("GRACE_LISTEN", "127.0.0.1:0", 1);
  setenv("GRACE_METRICS_LISTEN", "127.0.0.1:0", 1);
  setenv("GRACE_PORT_FILE", port_file.c_str(), 1);
  ChildProcess p({kGraceLlm}, Temp("noflags.log"));
  for (const char* v : {"GRACE_CACHE_DIR", "GRACE_LISTEN", "GRACE_METRICS_LISTEN", "GRACE_PORT_FILE"}) unsetenv(v);
  const int port = ReadGrpcPort(port_file, std::chrono::seconds(20));
  ASSERT_GT(port, 0) << p.Log();
  grace::v1::ScoreRequest req;
  api::SceneToProto(data::GenerateScene(9, "x", core::Robot::kUnspecified), req.add_scenes());
  grace::v1::ScoreResponse resp;
  grpc::ClientContext ctx;
  ASSERT_TRUE(Connect(port)->Score(&ctx, req, &resp).ok());
  EXPECT_TRUE(resp.simulated());
  EXPECT_EQ(resp.results(0).scores_size(), 8);
  EXPECT_TRUE(std::filesystem::exists(dir + "/llm-cache.sqlite"));
}

}  // namespace
}  // namespace grace::testing
