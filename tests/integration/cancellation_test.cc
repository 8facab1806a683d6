// Deadlines, cancellation and x-request-id end to end, with real processes:
// the four services, grace-llm on the OpenAI-compatible test server
// (tests/services/llm/fake_openai_server.h). A client whose deadline passes
// or who cancels makes the orchestrator cancel its backend calls, and
// grace-llm then closes its HTTP request at once (the fake server sees the
// connection closed) instead of waiting 30 s for an answer nobody reads.
// The request id travels with every backend call, into every service's log
// and into the errors returned.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include "tests/integration/test_support.h"
#include "tests/services/llm/fake_openai_server.h"
#include "tools/grace/client/process.h"

namespace grace::itest {
namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using grace::testing::FakeOpenAiServer;

double MsSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

template <typename Pred>
bool WaitFor(Pred pred, std::chrono::milliseconds limit) {
  const auto end = Clock::now() + limit;
  while (!pred()) {
    if (Clock::now() > end) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Scene `index` of the fixture, one action: one HTTP request at the fake
// server (each test asks a scene the warm-up did not, so the L1 cache does
// not answer it).
grace::v1::AssessRequest OneAction(const Fixture& f, size_t index) {
  auto scenes = FixtureScenes(f, index + 1);
  grace::v1::AssessRequest r = scenes.at(index);
  r.clear_actions();
  r.add_actions(grace::v1::ACTION_CARRY_DRINKS);
  return r;
}

class EndToEndTest : public ::testing::Test {
 protected:
  void StartWith(const Fixture& f, const std::string& name, const std::string& log_level = "info") {
    fake_.Start();
    StackSpec spec;
    spec.llm_args = {"--backend", "openai-chat", "--base-url", fake_.base_url(), "--model-id", "slow-model",
                     "--cache-l2", "none"};
    spec.log_level = log_level;
    auto stack = StartStack(f, TestDir(name), spec);
    ASSERT_TRUE(stack.ok()) << stack.status().ToString();
    stack_ = std::move(*stack);
    stub_ = OrchestratorStub(stack_->orchestrator().address());
    // Warm-up: the threads serving needs exist before the baseline is read.
    grpc::ClientContext ctx;
    grace::v1::AssessResponse resp;
    ASSERT_TRUE(stub_->Assess(&ctx, OneAction(f, 0), &resp).ok());
    std::this_thread::sleep_for(300ms);
    baseline_threads_ = client::OwnThreadCount(llm().pid());
    ASSERT_GT(baseline_threads_, 0);
  }
  client::ServiceProcess& llm() { return *stack_->llms().at(0); }

  // No worker of grace-llm still runs or queues the ended call, and its own
  // threads are back to their count before it (gRPC's self-sizing pools are
  // not compared: client::IsGrpcPoolThread).
  void ExpectLlmThreadsBackToBaseline() {
    auto worker_calls = [&] {
      const std::string text = Metrics(llm());
      if (text.find("grace_llm_worker_calls{") == std::string::npos) return -1.0;
      return client::SumMetric(text, "grace_llm_worker_calls");
    };
    EXPECT_TRUE(WaitFor([&] { return worker_calls() == 0; }, 10s)) << "grace_llm_worker_calls: " << worker_calls();
    EXPECT_TRUE(WaitFor([&] { return client::OwnThreadCount(llm().pid()) <= baseline_threads_; }, 10s))
        << "grace-llm threads outside gRPC's pools: " << client::OwnThreadCount(llm().pid())
        << ", before: " << baseline_threads_ << " (" << client::DescribeThreads(client::ThreadsByName(llm().pid()))
        << ")";
  }

  FakeOpenAiServer fake_;
  std::unique_ptr<client::Stack> stack_;
  std::unique_ptr<grace::v1::OrchestratorService::Stub> stub_;
  int baseline_threads_ = 0;
};

TEST_F(EndToEndTest, DeadlineEndsTheAssessAndClosesTheLlmBackendConnection) {
  GRACE_REQUIRE_STACK(f);
  ASSERT_NO_FATAL_FAILURE(StartWith(f, "e2e-deadline"));
  const auto request = OneAction(f, 1);  // before the clock starts
  fake_.set_slow_ms(30000);
  fake_.SetMode(FakeOpenAiServer::Mode::kSlow);
  const int before = fake_.requests();
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 500ms);
  grace::v1::AssessResponse resp;
  const auto start = Clock::now();
  const grpc::Status s = stub_->Assess(&ctx, request, &resp);
  const double call_ms = MsSince(start);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << s.error_message();
  // The bound is 700 ms; 1.5 s is accepted on a loaded machine.
  EXPECT_LT(call_ms, 1500);
  EXPECT_EQ(fake_.requests(), before + 1);
  ASSERT_TRUE(WaitFor([&] { return fake_.abandoned() == 1; }, 2s)) << client::TailOfFile(llm().log_file());
  EXPECT_LT(fake_.last_abandoned_after_ms(), 1000);
  std::cout << "deadline 500 ms: DEADLINE_EXCEEDED after " << call_ms << " ms, the fake server saw the connection "
            << "closed " << fake_.last_abandoned_after_ms() << " ms after the request\n";
  ExpectLlmThreadsBackToBaseline();
}

TEST_F(EndToEndTest, ClientCancelCancelsTheBackendCallsAndClosesTheLlmBackendConnection) {
  GRACE_REQUIRE_STACK(f);
  ASSERT_NO_FATAL_FAILURE(StartWith(f, "e2e-cancel"));
  fake_.set_slow_ms(30000);
  fake_.SetMode(FakeOpenAiServer::Mode::kSlow);
  const int before = fake_.requests();
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 60s);  // only the cancel can end it early
  grpc::Status status;
  std::thread caller([&] {
    grace::v1::AssessResponse resp;
    status = stub_->Assess(&ctx, OneAction(f, 2), &resp);
  });
  ASSERT_TRUE(WaitFor([&] { return fake_.requests() == before + 1; }, 5s));
  std::this_thread::sleep_for(200ms);
  const auto cancelled_at = Clock::now();
  ctx.TryCancel();
  caller.join();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::CANCELLED) << status.error_message();
  // Without the orchestrator's cancel, grace-llm would hold the request
  // until its own --backend-timeout-ms.
  ASSERT_TRUE(WaitFor([&] { return fake_.abandoned() == 1; }, 2s)) << client::TailOfFile(llm().log_file());
  const double closed_ms = MsSince(cancelled_at);
  EXPECT_LT(closed_ms, 1000);
  std::cout << "client cancel after 200 ms: the fake server saw the connection closed within " << closed_ms
            << " ms of the cancel\n";
  ExpectLlmThreadsBackToBaseline();
}

TEST_F(EndToEndTest, RequestIdTravelsToEveryServiceLogAndIntoTheError) {
  GRACE_REQUIRE_STACK(f);
  ASSERT_NO_FATAL_FAILURE(StartWith(f, "e2e-request-id", "debug"));
  const std::string id = "itest-req-42";
  // The LLM answers 500 every time: grace-llm retries, then the Assess fails.
  fake_.SetMode(FakeOpenAiServer::Mode::kServerError);
  grpc::ClientContext ctx;
  ctx.AddMetadata("x-request-id", id);
  ctx.set_deadline(std::chrono::system_clock::now() + 20s);
  grace::v1::AssessResponse resp;
  const grpc::Status s = stub_->Assess(&ctx, OneAction(f, 3), &resp);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error_message().find("(request id " + id + ")"), std::string::npos) << s.error_message();
  const auto& sent_back = ctx.GetServerInitialMetadata();
  const auto it = sent_back.find("x-request-id");
  ASSERT_NE(it, sent_back.end());
  EXPECT_EQ(std::string(it->second.data(), it->second.size()), id);
  fake_.SetMode(FakeOpenAiServer::Mode::kOk);

  // Every service logged the call under the id (the gate and the llm
  // answered Classify and Score, or failed it; the orchestrator failed).
  const std::string mark = "[req " + id + "]";
  for (client::ServiceProcess* p : {&stack_->orchestrator(), &llm(), stack_->gates().at(0).get()}) {
    EXPECT_TRUE(WaitFor([&] { return ReadFile(p->log_file()).find(mark) != std::string::npos; }, 3s))
        << p->name() << " never logged " << mark << ":\n" << client::TailOfFile(p->log_file(), 30);
  }
  // grace-llm's HTTP warnings carry it too (they are written on its worker
  // threads, not by the interceptor).
  const std::string llm_log = ReadFile(llm().log_file());
  EXPECT_NE(llm_log.find(mark + " backend POST http://"), std::string::npos) << client::TailOfFile(llm().log_file(), 30);

  // The autoencoder hears of it on a call that reaches it: an explanation.
  grpc::ClientContext explain_ctx;
  explain_ctx.AddMetadata("x-request-id", id + "-explain");
  grace::v1::ExplainScoresRequest explain;
  *explain.mutable_scene() = OneAction(f, 0).scene();
  for (int a = 1; a <= 9; ++a) {  // the twin's nine actions
    auto* score = explain.add_human_scores();
    score->set_action(static_cast<grace::v1::Action>(a));
    score->set_score(3);
  }
  grace::v1::ExplainScoresResponse explained;
  const grpc::Status explained_status = stub_->Explain(&explain_ctx, explain, &explained);
  EXPECT_TRUE(explained_status.ok()) << explained_status.error_message();
  client::ServiceProcess& ae = *stack_->autoencoders().at(0);
  EXPECT_TRUE(WaitFor([&] { return ReadFile(ae.log_file()).find("[req " + id + "-explain]") != std::string::npos; },
                      3s))
      << client::TailOfFile(ae.log_file(), 30);

  // No id, or one that could not go into a log line as it is (gRPC itself
  // refuses to send control characters): a new one.
  for (const std::string& given : {std::string(), std::string("bad id; with \"quotes\""), std::string(200, 'x')}) {
    grpc::ClientContext c;
    if (!given.empty()) c.AddMetadata("x-request-id", given);
    grace::v1::AssessResponse r;
    (void)stub_->Assess(&c, OneAction(f, 0), &r);
    const auto got = c.GetServerInitialMetadata().find("x-request-id");
    ASSERT_NE(got, c.GetServerInitialMetadata().end());
    const std::string made(got->second.data(), got->second.size());
    EXPECT_EQ(made.size(), 32u) << made;
    EXPECT_NE(made, given);
  }
}

}  // namespace
}  // namespace grace::itest
