// The OpenAI-compatible backends and the HTTP client against a real HTTP
// server on loopback, one test per server behaviour.
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <spdlog/spdlog.h>
#include <sstream>

#include "common/data/twin.h"
#include "common/llm/backend.h"
#include "common/llm/prompt.h"
#include "tests/common/core/time_scale.h"
#include "tests/services/llm/fake_openai_server.h"

namespace grace::llm {
namespace {

using ::testing::HasSubstr;
using testing::FakeOpenAiServer;
using Mode = FakeOpenAiServer::Mode;

// A timing input of a test (a deadline, an attempt's timeout, a server's
// delay), scaled like the bounds (GRACE_TEST_TIME_SCALE, 1 in the normal
// suite): under TSan a request takes several times longer to reach the fake
// server, and a 300 ms deadline would pass before it does. Inputs and bounds
// scale together, so every test keeps its proportions (a deadline inside the
// attempt's timeout, a Retry-After beyond the deadline).
int ScaledInput(int ms) { return static_cast<int>(grace::test_time::ScaledMs(ms)); }

class OpenAiBackendTest : public ::testing::Test {
 protected:
  void SetUp() override {
    server_.Start();
    scene_ = data::GenerateScene(7, "s7", core::Robot::kPepper);
  }

  std::unique_ptr<Backend> Make(bool chat, HttpOptions http = Fast()) {
    BackendConfig c;
    c.kind = chat ? "openai-chat" : "openai-completions";
    c.model_id = "test-model";
    c.base_url = server_.base_url();
    c.api_key_env = "GRACE_TEST_OPENAI_KEY";
    c.http = http;
    auto b = MakeBackend(c);
    EXPECT_TRUE(b.ok()) << b.status().ToString();
    return std::move(*b);
  }

  static HttpOptions Fast() {
    HttpOptions o;
    o.connect_timeout_ms = ScaledInput(1000);
    o.total_timeout_ms = ScaledInput(2000);
    o.max_retries = 2;
    o.backoff_initial_ms = 10;
    o.backoff_max_ms = 50;
    return o;
  }

  StatusOr<TopK> Ask(Backend& b, std::string_view template_id) {
    const PromptTemplate* t = *FindPromptTemplate(template_id);
    prompt_ = t->Build(scene_, core::Action::kCarryDrinks);
    return b.Query({&prompt_, t->form, kScoreLetters, &scene_, core::Action::kCarryDrinks});
  }

  FakeOpenAiServer server_;
  core::Scene scene_;
  Prompt prompt_;
};

void ExpectProbs(const TopK& topk, const std::array<double, 5>& want) {
  auto d = ReadLetters(topk, 5);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  const double sum = want[0] + want[1] + want[2] + want[3] + want[4];
  for (int j = 0; j < 5; ++j) EXPECT_NEAR(d->probability[j], want[j] / sum, 1e-12) << "letter " << j;
}

TEST_F(OpenAiBackendTest, ChatReadsLettersInEveryTokenForm) {
  server_.SetAnswer("carry drinks", {0.1, 0.2, 0.3, 0.3, 0.1});
  auto b = Make(true);
  auto t = Ask(*b, "chat-letter");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ExpectProbs(*t, {0.1, 0.2, 0.3, 0.3, 0.1});
  // The fake answers "A", " B", "C.", ... -- all read as letters.
  EXPECT_EQ(t->tokens[1].token, " B");
  EXPECT_EQ(t->tokens[2].token, "C.");
}

TEST_F(OpenAiBackendTest, CompletionsEchoMethodScoresEachLetter) {
  server_.SetAnswer("carry drinks", {0.05, 0.05, 0.2, 0.5, 0.1});  // sums to 0.9: renormalised
  auto b = Make(false);
  auto t = Ask(*b, "zhang-davinci");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(server_.requests(), 5);  // one request per letter
  ExpectProbs(*t, {0.05, 0.05, 0.2, 0.5, 0.1});
}

TEST_F(OpenAiBackendTest, CompletionsNextTokenForQuestionPrompts) {
  server_.SetAnswer("carry drinks", {0.4, 0.3, 0.1, 0.1, 0.1});
  auto b = Make(false);
  auto t = Ask(*b, "zhang-flan-t5");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(server_.requests(), 1);
  ExpectProbs(*t, {0.4, 0.3, 0.1, 0.1, 0.1});
}

TEST(TokenLetterTest, ToleratedForms) {
  EXPECT_EQ(TokenLetter("A", 5), 'A');
  EXPECT_EQ(TokenLetter(" B", 5), 'B');
  EXPECT_EQ(TokenLetter("C.", 5), 'C');
  EXPECT_EQ(TokenLetter("\xE2\x96\x81" "D", 5), 'D');
  EXPECT_EQ(TokenLetter("E", 3), std::nullopt);
  EXPECT_EQ(TokenLetter("The", 5), std::nullopt);
  EXPECT_EQ(TokenLetter("a", 5), std::nullopt);
  // Missing letters are renormalised over those present.
  TopK t{{{"A", std::log(0.2)}, {" A", std::log(0.1)}, {"B", std::log(0.3)}, {"x", -0.1}}, ""};
  auto d = ReadLetters(t, 5);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->present, 2);
  EXPECT_NEAR(d->probability[0], 0.5, 1e-12);
  EXPECT_NEAR(d->probability[1], 0.5, 1e-12);
  EXPECT_NEAR(d->Expected(), 1.5, 1e-12);
}

TEST_F(OpenAiBackendTest, SlowAnswerTimesOutAfterRetries) {
  server_.set_slow_ms(ScaledInput(600));
  server_.SetMode(Mode::kSlow);
  HttpOptions o = Fast();
  o.total_timeout_ms = ScaledInput(150);
  o.max_retries = 1;
  auto b = Make(true, o);
  auto t = Ask(*b, "chat-letter");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kDeadlineExceeded);
  EXPECT_THAT(t.status().message(), HasSubstr("attempt 2 of 2"));
  EXPECT_EQ(server_.requests(), 2);
}

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

// The call's deadline, shorter than --backend-timeout-ms, ends the attempt
// (the server sees its connection closed) and leaves no time for a retry.
TEST_F(OpenAiBackendTest, CallDeadlineBoundsTheAttemptAndStopsRetrying) {
  server_.set_slow_ms(30000);
  server_.SetMode(Mode::kSlow);
  auto b = Make(true);  // 2 s per attempt, 2 retries
  const PromptTemplate* t = *FindPromptTemplate("chat-letter");
  prompt_ = t->Build(scene_, core::Action::kCarryDrinks);
  const int deadline_ms = ScaledInput(300);  // inside the attempt's 2 s (scaled alike)
  const CallContext call = CallContext::WithTimeout(std::chrono::milliseconds(deadline_ms));
  const auto start = std::chrono::steady_clock::now();
  auto r = b->Query({&prompt_, t->form, kScoreLetters, &scene_, core::Action::kCarryDrinks, &call});
  const double ms = MsSince(start);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDeadlineExceeded);
  EXPECT_THAT(r.status().message(), HasSubstr("at the call's deadline"));
  EXPECT_GE(ms, deadline_ms - 10);
  EXPECT_LT(ms, deadline_ms + grace::test_time::ScaledMs(300));
  EXPECT_EQ(server_.requests(), 1);
  for (int i = 0; i < 100 && server_.abandoned() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server_.abandoned(), 1);
}

// A call cancelled while its request is in flight stops the transfer within
// a poll interval and is not retried.
TEST_F(OpenAiBackendTest, CancelledCallStopsTheTransfer) {
  server_.set_slow_ms(30000);
  server_.SetMode(Mode::kSlow);
  auto b = Make(true);
  const PromptTemplate* t = *FindPromptTemplate("chat-letter");
  prompt_ = t->Build(scene_, core::Action::kCarryDrinks);
  auto flag = std::make_shared<std::atomic<bool>>(false);
  const CallContext call(CallContext::Clock::time_point::max(), flag);
  std::thread canceller([&] {
    while (server_.requests() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    *flag = true;
  });
  auto r = b->Query({&prompt_, t->form, kScoreLetters, &scene_, core::Action::kCarryDrinks, &call});
  const auto returned = std::chrono::steady_clock::now();
  canceller.join();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
  EXPECT_THAT(r.status().message(), HasSubstr("cancelled during backend POST"));
  EXPECT_EQ(server_.requests(), 1);
  for (int i = 0; i < 100 && server_.abandoned() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(server_.abandoned(), 1);
  EXPECT_LT(MsSince(returned), grace::test_time::ScaledMs(1000));
}

// A retry whose backoff would end after the deadline is not made.
TEST_F(OpenAiBackendTest, NoRetryThatCannotFinishBeforeTheDeadline) {
  // Retry-After (whole seconds) stays beyond the deadline at any scale.
  server_.set_retry_after(std::to_string(static_cast<int>(std::ceil(grace::test_time::TimeScale()))));
  server_.SetMode(Mode::kTooManyRequests);
  auto b = Make(true);
  const PromptTemplate* t = *FindPromptTemplate("chat-letter");
  prompt_ = t->Build(scene_, core::Action::kCarryDrinks);
  const CallContext call = CallContext::WithTimeout(std::chrono::milliseconds(ScaledInput(500)));
  const auto start = std::chrono::steady_clock::now();
  auto r = b->Query({&prompt_, t->form, kScoreLetters, &scene_, core::Action::kCarryDrinks, &call});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kResourceExhausted);
  EXPECT_THAT(r.status().message(), HasSubstr("no retry: the call's deadline"));
  EXPECT_EQ(server_.requests(), 1);
  EXPECT_LT(MsSince(start), grace::test_time::ScaledMs(300));
}

TEST_F(OpenAiBackendTest, SlowOnceThenRetrySucceeds) {
  server_.set_slow_ms(ScaledInput(600));
  server_.SetMode(Mode::kSlow, 1);
  HttpOptions o = Fast();
  o.total_timeout_ms = ScaledInput(300);
  auto b = Make(true, o);
  auto t = Ask(*b, "chat-letter");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(server_.requests(), 2);
}

TEST_F(OpenAiBackendTest, TooManyRequestsHonoursRetryAfter) {
  server_.set_retry_after("1");
  server_.SetMode(Mode::kTooManyRequests, 1);
  auto b = Make(true);
  const auto start = std::chrono::steady_clock::now();
  auto t = Ask(*b, "chat-letter");
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(server_.requests(), 2);
  // Backoff alone would wait at most 10 ms; Retry-After says 1 s.
  EXPECT_GE(waited, 0.95);
}

TEST_F(OpenAiBackendTest, TooManyRequestsExhausted) {
  server_.set_retry_after("0");
  server_.SetMode(Mode::kTooManyRequests);
  auto b = Make(true);
  auto t = Ask(*b, "chat-letter");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kResourceExhausted);
  EXPECT_THAT(t.status().message(), HasSubstr("HTTP 429"));
  EXPECT_EQ(server_.requests(), 3);
}

TEST_F(OpenAiBackendTest, RetryAfterLongerThanAllowedGivesUpAtOnce) {
  server_.set_retry_after("3600");
  server_.SetMode(Mode::kTooManyRequests);
  auto b = Make(true);
  auto t = Ask(*b, "chat-letter");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kResourceExhausted);
  EXPECT_THAT(t.status().message(), HasSubstr("Retry-After 3600"));
  EXPECT_EQ(server_.requests(), 1);
}

TEST_F(OpenAiBackendTest, ServerErrorRetriedThenUnavailable) {
  server_.SetMode(Mode::kServerError, 2);
  auto b = Make(true);
  auto ok = Ask(*b, "chat-letter");
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  EXPECT_EQ(server_.requests(), 3);

  server_.SetMode(Mode::kServerError);
  auto t = Ask(*b, "chat-letter");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kUnavailable);
  EXPECT_THAT(t.status().message(), HasSubstr("HTTP 500"));
}

TEST_F(OpenAiBackendTest, MalformedJsonIsInternalAndNotRetried) {
  server_.SetMode(Mode::kMalformedJson);
  auto b = Make(true);
  auto t = Ask(*b, "chat-letter");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kInternal);
  EXPECT_THAT(t.status().message(), HasSubstr("malformed JSON"));
  EXPECT_EQ(server_.requests(), 1);
}

TEST_F(OpenAiBackendTest, NoLogprobsQuotesTheAnswer) {
  server_.SetMode(Mode::kNoLogprobs);
  for (bool chat : {true, false}) {
    auto b = Make(chat);
    auto t = Ask(*b, chat ? "chat-letter" : "zhang-flan-t5");
    ASSERT_FALSE(t.ok());
    EXPECT_EQ(t.status().code(), StatusCode::kFailedPrecondition);
    EXPECT_THAT(t.status().message(), HasSubstr("without logprobs"));
    EXPECT_THAT(t.status().message(), HasSubstr("C'"));
  }
}

TEST_F(OpenAiBackendTest, WrongContentType) {
  server_.SetMode(Mode::kWrongContentType);
  auto b = Make(true);
  auto t = Ask(*b, "chat-letter");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kInternal);
  EXPECT_THAT(t.status().message(), HasSubstr("text/html"));
}

// A body over --backend-max-response-bytes (1 MiB) is cut off, not read
// into memory, and not asked for again.
TEST_F(OpenAiBackendTest, HugeAnswerBodyIsRefusedNotRead) {
  server_.SetMode(Mode::kHugeBody);
  auto b = Make(true);
  auto t = Ask(*b, "chat-letter");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(t.status().message(), HasSubstr("--backend-max-response-bytes"));
  EXPECT_THAT(t.status().message(), HasSubstr("1048576"));
  EXPECT_EQ(server_.requests(), 1);
}

TEST_F(OpenAiBackendTest, AnswerWithoutLettersIsAnErrorQuotingIt) {
  server_.SetMode(Mode::kNoLetters);
  auto b = Make(true);
  auto t = Ask(*b, "chat-letter");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(t.status().message(), HasSubstr("answered 'The'"));
}

TEST_F(OpenAiBackendTest, ConnectionRefusedIsUnavailable) {
  BackendConfig c;
  c.kind = "openai-chat";
  c.model_id = "m";
  const int port = server_.port();
  server_.Stop();
  c.base_url = "http://127.0.0.1:" + std::to_string(port);
  c.http = Fast();
  auto b = MakeBackend(c);
  ASSERT_TRUE(b.ok());
  auto t = Ask(**b, "chat-letter");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), StatusCode::kUnavailable);
}

TEST_F(OpenAiBackendTest, ApiKeyFromEnvironmentIsSentAndNotShown) {
  setenv("GRACE_TEST_OPENAI_KEY", "sk-test-123", 1);
  auto b = Make(true);
  unsetenv("GRACE_TEST_OPENAI_KEY");
  ASSERT_TRUE(Ask(*b, "chat-letter").ok());
  EXPECT_EQ(server_.last_authorization(), "Bearer sk-test-123");
  for (const auto& [k, v] : b->Details()) EXPECT_THAT(v, ::testing::Not(HasSubstr("sk-test")));
  EXPECT_EQ(b->Details().at("api_key"), "set");
}

TEST_F(OpenAiBackendTest, ApiKeyFile) {
  const std::string path = ::testing::TempDir() + "/grace_key.txt";
  FILE* f = std::fopen(path.c_str(), "w");
  std::fputs("  sk-file-456\n", f);
  std::fclose(f);
  BackendConfig c;
  c.kind = "openai-chat";
  c.model_id = "m";
  c.base_url = server_.base_url() + "/v1/";
  c.api_key_file = path;
  auto b = MakeBackend(c);
  ASSERT_TRUE(b.ok());
  ASSERT_TRUE(Ask(**b, "chat-letter").ok());
  EXPECT_EQ(server_.last_authorization(), "Bearer sk-file-456");
  c.api_key_file = path + ".missing";
  EXPECT_EQ(MakeBackend(c).status().code(), StatusCode::kFailedPrecondition);
}

TEST_F(OpenAiBackendTest, ConnectionsAreReusedAndConcurrencyIsBounded) {
  HttpOptions o = Fast();
  o.max_concurrency = 2;
  auto b = Make(true, o);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(Ask(*b, "chat-letter").ok());
  EXPECT_EQ(server_.connections(), 1);  // keep-alive: one connection for 10 requests

  server_.set_slow_ms(100);
  server_.SetMode(Mode::kSlow);
  std::vector<std::thread> threads;
  std::atomic<int> ok{0};
  for (int i = 0; i < 8; ++i) {
    threads.emplace_back([&] {
      const PromptTemplate* t = *FindPromptTemplate("chat-letter");
      Prompt p = t->Build(scene_, core::Action::kCarryDrinks);
      if (b->Query({&p, t->form, kScoreLetters, &scene_, core::Action::kCarryDrinks}).ok()) ++ok;
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(ok.load(), 8);
  EXPECT_EQ(server_.max_in_flight(), 2);
}

TEST(OpenAiConfigTest, MissingSettingsSayWhatToConfigure) {
  BackendConfig c;
  c.kind = "openai-chat";
  auto b = MakeBackend(c);
  EXPECT_EQ(b.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(b.status().message(), HasSubstr("--base-url"));
  c.base_url = "http://x";
  EXPECT_THAT(MakeBackend(c).status().message(), HasSubstr("--model-id"));
  c.kind = "gpt";
  EXPECT_EQ(MakeBackend(c).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(EndpointUrl("http://h:1/v1/", "completions"), "http://h:1/v1/completions");
  EXPECT_EQ(EndpointUrl("http://h:1", "chat/completions"), "http://h:1/v1/chat/completions");
}

TEST(OpenAiConfigTest, ApiKeyOverPlainHttpToANetworkHostIsRefused) {
  setenv("GRACE_TEST_OPENAI_KEY", "sk-never-in-clear", 1);
  BackendConfig c;
  c.kind = "openai-chat";
  c.model_id = "m";
  c.api_key_env = "GRACE_TEST_OPENAI_KEY";
  c.base_url = "http://llm.example.com:8000/v1";
  auto refused = MakeBackend(c);
  EXPECT_EQ(refused.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(refused.status().message(), HasSubstr("--allow-insecure-http"));
  EXPECT_THAT(refused.status().message(), HasSubstr("llm.example.com"));
  EXPECT_THAT(refused.status().message(), ::testing::Not(HasSubstr("sk-never")));
  // User info does not hide the host; IPv6 brackets are read.
  c.base_url = "http://u@10.0.0.7:8000";
  EXPECT_EQ(MakeBackend(c).status().code(), StatusCode::kFailedPrecondition);
  c.base_url = "http://[fd00::1]:8000";
  EXPECT_EQ(MakeBackend(c).status().code(), StatusCode::kFailedPrecondition);
  // Loopback, https and the explicit opt-in are fine.
  for (const char* ok : {"http://127.0.0.1:8000", "http://localhost:8000/v1", "http://[::1]:8000",
                         "https://llm.example.com/v1"}) {
    c.base_url = ok;
    EXPECT_TRUE(MakeBackend(c).ok()) << ok;
  }
  c.base_url = "http://llm.example.com:8000/v1";
  c.allow_insecure_http = true;
  EXPECT_TRUE(MakeBackend(c).ok());
  // Without a key there is nothing to protect.
  unsetenv("GRACE_TEST_OPENAI_KEY");
  c.allow_insecure_http = false;
  EXPECT_TRUE(MakeBackend(c).ok());
  EXPECT_EQ(CheckKeyTransport("http://127.example.com:1").code(), StatusCode::kFailedPrecondition);
}

// An error body goes to the log (truncated), never into the Status that
// reaches gRPC callers.
TEST_F(OpenAiBackendTest, ErrorBodiesAreLoggedButNotReturned) {
  std::ostringstream log;
  auto previous = spdlog::default_logger();
  auto logger = std::make_shared<spdlog::logger>("capture", std::make_shared<spdlog::sinks::ostream_sink_mt>(log));
  spdlog::set_default_logger(logger);
  auto b = Make(true);
  server_.SetMode(Mode::kServerError);
  auto failed = Ask(*b, "chat-letter");
  server_.SetMode(Mode::kMalformedJson);
  auto malformed = Ask(*b, "chat-letter");
  spdlog::set_default_logger(previous);
  ASSERT_FALSE(failed.ok());
  EXPECT_THAT(failed.status().message(), HasSubstr("HTTP 500"));
  EXPECT_THAT(failed.status().message(), ::testing::Not(HasSubstr("internal error")));
  EXPECT_THAT(malformed.status().message(), ::testing::Not(HasSubstr("choices")));
  EXPECT_THAT(log.str(), HasSubstr(R"({"error":{"message":"internal error"}})"));
  EXPECT_THAT(log.str(), HasSubstr(R"({"choices": [ {"message": )"));
  EXPECT_EQ(BodyExcerpt(std::string(500, 'x')), std::string(kLoggedBodyBytes, 'x') + "...");
  EXPECT_EQ(BodyExcerpt("a\nb"), "a b");
}

}  // namespace
}  // namespace grace::llm
