// The limits of issue 13 against a real grace-orchestrator process: the
// probe that took 1.48 GB (3,000,000 empty requests in one AssessBatch) gets
// a fast, clear error with the process staying small; oversized fields are
// INVALID_ARGUMENT naming the field, the limit and its flag before any
// backend call; --max-inflight refuses at once instead of queueing.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "tests/common/core/time_scale.h"
#include "tests/integration/test_support.h"
#include "tools/grace/client/batch_runner.h"
#include "tools/grace/client/process.h"
#include "tools/grace/client/stack.h"

namespace grace::itest {
namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// An orchestrator whose backends are wherever `backend` points (nothing
// listening, by default: the limits act before any backend call).
StatusOr<std::unique_ptr<client::ServiceProcess>> StartOrchestrator(const std::string& dir,
                                                                    std::vector<std::string> extra = {},
                                                                    const std::string& backend = "127.0.0.1:1") {
  client::ProcessSpec spec;
  spec.name = "orchestrator-limits";
  spec.binary = client::ServiceBinary(BinDir(), "orchestrator");
  spec.args = {"--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0", "--gate", backend, "--llm", backend,
               "--autoencoder", backend, "--backend-timeout-ms", "2000"};
  spec.args.insert(spec.args.end(), extra.begin(), extra.end());
  spec.port_file = dir + "/orchestrator.port.json";
  spec.log_file = dir + "/orchestrator.log";
  return client::ServiceProcess::Start(spec);
}

grace::v1::AssessRequest SceneRequest(const std::string& id) {
  grace::v1::AssessRequest r;
  auto* s = r.mutable_scene();
  s->set_scene_id(id);
  const double f[29] = {1, 0, 2, 2, 1, 2, 0, 1, 1, 1.5, 50, 50, 90, 1000, 1000, 180, 1, 0, 0, 1, 0, 0, 0, 50, 0, 50, 0, 0, 2};
  for (double v : f) s->add_features(v);
  return r;
}

TEST(Limits, ThreeMillionEmptyRequestsFailFastAndTheProcessStaysSmall) {
  if (!std::filesystem::exists(client::ServiceBinary(BinDir(), "orchestrator"))) GTEST_SKIP() << "not built";
  const std::string dir = TestDir("limits-probe");
  auto orch = StartOrchestrator(dir);
  ASSERT_TRUE(orch.ok()) << orch.status().ToString();
  auto stub = OrchestratorStub((*orch)->address());
  grace::v1::AssessBatchRequest probe;
  for (int i = 0; i < 3000000; ++i) probe.add_requests();
  ASSERT_GT(probe.ByteSizeLong(), 4u << 20);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 10s);
  grace::v1::AssessBatchResponse resp;
  const auto begin = Clock::now();
  const grpc::Status s = stub->AssessBatch(&ctx, probe, &resp);
  const auto took = Clock::now() - begin;
  EXPECT_TRUE(s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED ||
              s.error_code() == grpc::StatusCode::INVALID_ARGUMENT)
      << s.error_code() << " " << s.error_message();
  // 1 s, scaled under the sanitizers (tests/common/core/time_scale.h).
  const double took_ms = std::chrono::duration<double, std::milli>(took).count();
  EXPECT_LT(took_ms, test_time::ScaledMs(1000)) << took_ms << " ms";
  const int64_t rss = client::ResidentBytes((*orch)->pid());
  EXPECT_GT(rss, 0);
#if !defined(GRACE_ASAN) && !defined(GRACE_TSAN)
  // Not under ASan: there resident memory is mostly ASan's own (shadow
  // memory, the quarantine that holds freed blocks back), about 200 MiB
  // here, so the bound would measure the sanitizer (the soak test is left
  // out of the ASan suite for the same reason). The refusal and its speed
  // are still checked there. Nor under TSan, for its shadow memory (137 MiB
  // in one of three runs of the TSan suite, under 100 MiB in the others).
  EXPECT_LT(rss, 100 << 20) << "orchestrator RSS " << rss / (1 << 20) << " MiB";
#endif
  std::cout << "probe: " << s.error_code() << " after " << std::chrono::duration<double, std::milli>(took).count()
            << " ms, orchestrator RSS " << rss / 1024 << " KiB: " << s.error_message() << "\n";

  // Under the size limit but over --max-batch-items: INVALID_ARGUMENT naming it.
  grace::v1::AssessBatchRequest many;
  for (int i = 0; i < 10001; ++i) many.add_requests();
  grpc::ClientContext ctx2;
  const grpc::Status s2 = stub->AssessBatch(&ctx2, many, &resp);
  EXPECT_EQ(s2.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s2.error_message().find("--max-batch-items"), std::string::npos) << s2.error_message();
  EXPECT_NE(s2.error_message().find("10001"), std::string::npos) << s2.error_message();
  (*orch)->Terminate();
}

TEST(Limits, OversizedSceneIdAndExplanationAreRefusedNamingFieldAndFlag) {
  if (!std::filesystem::exists(client::ServiceBinary(BinDir(), "orchestrator"))) GTEST_SKIP() << "not built";
  const std::string dir = TestDir("limits-fields");
  auto orch = StartOrchestrator(dir);
  ASSERT_TRUE(orch.ok()) << orch.status().ToString();
  auto stub = OrchestratorStub((*orch)->address());
  auto assess = [&](const grace::v1::AssessRequest& r) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 5s);
    grace::v1::AssessResponse resp;
    return stub->Assess(&ctx, r, &resp);
  };
  const grpc::Status long_id = assess(SceneRequest(std::string(257, 'a')));
  EXPECT_EQ(long_id.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(long_id.error_message().find("scene.scene_id is 257 bytes; at most 256 (--max-scene-id-bytes"),
            std::string::npos)
      << long_id.error_message();
  // At the limit the request passes validation (and fails at the missing backends).
  const grpc::Status ok_id = assess(SceneRequest(std::string(256, 'a')));
  EXPECT_EQ(ok_id.error_message().find("--max-scene-id-bytes"), std::string::npos) << ok_id.error_message();

  auto with_text = [](size_t chars) {
    grace::v1::AssessRequest r = SceneRequest("t");
    std::string text;
    for (size_t i = 0; i < chars; ++i) text += "\xC3\xA9";  // é: two bytes, one character
    r.mutable_explanation()->set_text(text);
    return r;
  };
  const grpc::Status long_text = assess(with_text(4001));
  EXPECT_EQ(long_text.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(long_text.error_message().find("explanation.text is 4001 characters; at most 4000 (--max-explanation-chars"),
            std::string::npos)
      << long_text.error_message();
  const grpc::Status ok_text = assess(with_text(4000));
  EXPECT_EQ(ok_text.error_message().find("--max-explanation-chars"), std::string::npos) << ok_text.error_message();
  (*orch)->Terminate();
}

TEST(Limits, MaxInflightRefusesAtOnceBeyondTheLimit) {
  if (!std::filesystem::exists(client::ServiceBinary(BinDir(), "orchestrator"))) GTEST_SKIP() << "not built";
  const std::string dir = TestDir("limits-inflight");
  FakeLlm slow(800ms);  // holds each admitted call ~800 ms
  auto orch = StartOrchestrator(dir, {"--max-inflight", "2"}, slow.address());
  ASSERT_TRUE(orch.ok()) << orch.status().ToString();
  auto stub = OrchestratorStub((*orch)->address());
  constexpr int kCalls = 8;
  std::vector<grpc::Status> results(kCalls);
  std::vector<double> ms(kCalls);
  std::vector<std::thread> threads;
  for (int i = 0; i < kCalls; ++i) {
    threads.emplace_back([&, i] {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + 10s);
      grace::v1::AssessResponse resp;
      const auto begin = Clock::now();
      results[i] = stub->Assess(&ctx, SceneRequest("m" + std::to_string(i)), &resp);
      ms[i] = std::chrono::duration<double, std::milli>(Clock::now() - begin).count();
    });
    if (i == 1) {
      // The first two are in flight before the rest arrive.
      const auto until = Clock::now() + 5s;
      while (slow.calls() < 2 && Clock::now() < until) std::this_thread::sleep_for(1ms);
    }
  }
  for (auto& t : threads) t.join();
  int refused = 0;
  for (int i = 0; i < kCalls; ++i) {
    if (results[i].error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) {
      ++refused;
      EXPECT_NE(results[i].error_message().find("--max-inflight"), std::string::npos) << results[i].error_message();
      // 300 ms, scaled under the sanitizers (TSan once took 310 ms).
      EXPECT_LT(ms[i], test_time::ScaledMs(300)) << "a refusal must be at once, not after a queue";
    }
  }
  EXPECT_EQ(refused, kCalls - 2);
  (*orch)->Terminate();
}

// The value of an unlabelled counter in /metrics text, -1 when absent.
double CounterValue(const std::string& metrics, const std::string& name) {
  size_t at = 0;
  while ((at = metrics.find(name, at)) != std::string::npos) {
    const bool line_start = at == 0 || metrics[at - 1] == '\n';
    const size_t after = at + name.size();
    if (line_start && after < metrics.size() && metrics[after] == ' ') return std::stod(metrics.substr(after + 1));
    at = after;
  }
  return -1;
}

// --client-rate 1 --client-burst 3: one client's first three scenes pass
// (and fail at the missing backends), the rest of a quick burst are
// RESOURCE_EXHAUSTED at once, naming the client (the peer address without
// its port) and the flag; the refusals are counted without a client label.
TEST(Limits, ClientRateRefusesBeyondTheBurstNamingTheClientAndTheFlag) {
  if (!std::filesystem::exists(client::ServiceBinary(BinDir(), "orchestrator"))) GTEST_SKIP() << "not built";
  const std::string dir = TestDir("limits-client-rate");
  auto orch = StartOrchestrator(dir, {"--client-rate", "1", "--client-burst", "3"});
  ASSERT_TRUE(orch.ok()) << orch.status().ToString();
  auto stub = OrchestratorStub((*orch)->address());
  constexpr int kCalls = 10;
  int refused = 0;
  const auto begin = Clock::now();
  for (int i = 0; i < kCalls; ++i) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 5s);
    grace::v1::AssessResponse resp;
    const auto call_begin = Clock::now();
    const grpc::Status s = stub->Assess(&ctx, SceneRequest("r" + std::to_string(i)), &resp);
    if (s.error_code() != grpc::StatusCode::RESOURCE_EXHAUSTED) continue;
    ++refused;
    EXPECT_LT(Clock::now() - call_begin, 300ms) << "a refusal must be at once";
    EXPECT_NE(s.error_message().find("client 'ipv4:127.0.0.1'"), std::string::npos) << s.error_message();
    EXPECT_NE(s.error_message().find("--client-rate"), std::string::npos) << s.error_message();
    EXPECT_NE(s.error_message().find("request id"), std::string::npos) << s.error_message();
  }
  // One more token per second of the burst's duration (generous on a loaded machine).
  const int refill = static_cast<int>(std::chrono::duration<double>(Clock::now() - begin).count());
  EXPECT_LE(refused, kCalls - 3);
  EXPECT_GE(refused, kCalls - 3 - refill);
  EXPECT_EQ(CounterValue(Metrics(**orch), "grace_orchestrator_client_rate_limited_total"), refused);

  // A batch is charged per scene: 5 scenes on an empty bucket are refused.
  grace::v1::AssessBatchRequest batch;
  for (int i = 0; i < 5; ++i) *batch.add_requests() = SceneRequest("b" + std::to_string(i));
  grpc::ClientContext ctx;
  grace::v1::AssessBatchResponse resp;
  EXPECT_EQ(stub->AssessBatch(&ctx, batch, &resp).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  (*orch)->Terminate();
}

// `grace batch` against a whole stack limited to 40 scenes/s per client:
// the refusals are retried with backoff until every scene is answered.
TEST(Limits, GraceBatchBacksOffOnClientRateRefusalsAndAnswersEveryScene) {
  GRACE_REQUIRE_STACK(f);
  const std::string dir = TestDir("limits-batch-backoff");
  StackSpec spec;
  spec.orchestrator_args = {"--client-rate", "40", "--client-burst", "4"};
  auto stack = StartStack(f, dir, spec);
  ASSERT_TRUE(stack.ok()) << stack.status().ToString();
  auto scenes = FixtureScenes(f, 60);
  ASSERT_EQ(scenes.size(), 60u);
  client::BatchOptions o;
  o.orchestrator = (*stack)->orchestrator().address();
  o.out_path = dir + "/out.jsonl";
  o.concurrency = 2;
  o.batch_size = 1;
  o.max_attempts = 12;  // backoff 50 ms doubling to 2 s: ~15 s of patience per scene
  o.progress = false;
  auto summary = RunBatch(scenes, o);
  ASSERT_TRUE(summary.ok()) << summary.status().ToString();
  EXPECT_EQ(summary->scored, 60) << summary->ToText();
  EXPECT_EQ(summary->failed, 0) << summary->ToText();
  EXPECT_GT(summary->retries, 0) << "the rate limit never refused: the test proves nothing";
  EXPECT_GT(CounterValue(Metrics((*stack)->orchestrator()), "grace_orchestrator_client_rate_limited_total"), 0);
  std::cout << "grace batch under --client-rate 40: " << summary->scored << " scored, " << summary->retries
            << " retries, " << summary->wall_seconds << " s\n";
}

}  // namespace
}  // namespace grace::itest
