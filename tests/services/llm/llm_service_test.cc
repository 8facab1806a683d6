// grace-llm's gRPC service in-process, over a real loopback gRPC channel,
// against the OpenAI-compatible test server, a real SQLite file and the real
// MANNERS-DB result files.
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include <grpcpp/grpcpp.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/api/convert.h"
#include "common/data/llm_results/llm_results.h"
#include "common/data/mannersdb.h"
#include "common/data/twin.h"
#include "common/llm/scorer.h"
#include "common/rpc/handover_reactor.h"
#include "services/llm/llm_service.h"
#include "tests/services/llm/fake_openai_server.h"

namespace grace::services::llm {
namespace {

using ::testing::HasSubstr;
using grace::llm::LlmScorer;
using grace::llm::ScorerConfig;
using grace::testing::FakeOpenAiServer;
using Mode = FakeOpenAiServer::Mode;

const std::string kDataDir = GRACE_MANNERSDB_DIR;

// One service on a loopback port with its own channel.
class Running {
 public:
  explicit Running(std::unique_ptr<LlmScorer> scorer, LlmServiceOptions options = {})
      : scorer_(std::move(scorer)), service_(scorer_.get(), options) {
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(&service_);
    rpc::HandOverToHandlers(&service_);  // as rpc::Server::Start does (TSan, handover_reactor.h)
    server_ = b.BuildAndStart();
    stub_ = grace::v1::LlmService::NewStub(
        grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials()));
  }
  ~Running() {
    server_->Shutdown(std::chrono::system_clock::now());
    rpc::TakeOverAfterShutdown(&service_);  // the handlers have finished (TSan)
  }

  grpc::Status Score(const grace::v1::ScoreRequest& req, grace::v1::ScoreResponse* resp,
                     std::chrono::milliseconds deadline = std::chrono::seconds(30)) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + deadline);
    return stub_->Score(&ctx, req, resp);
  }
  grace::v1::CacheStats Stats() {
    grpc::ClientContext ctx;
    grace::v1::CacheStats s;
    EXPECT_TRUE(stub_->GetCacheStats(&ctx, {}, &s).ok());
    return s;
  }
  grace::v1::LlmService::Stub& stub() { return *stub_; }
  LlmScorer& scorer() { return *scorer_; }
  const LlmService& service() const { return service_; }

 private:
  std::unique_ptr<LlmScorer> scorer_;
  LlmService service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<grace::v1::LlmService::Stub> stub_;
};

std::unique_ptr<LlmScorer> MakeScorer(ScorerConfig c, std::shared_ptr<prometheus::Registry> registry = nullptr) {
  auto s = LlmScorer::Create(c, std::move(registry));
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return s.ok() ? std::move(*s) : nullptr;
}

ScorerConfig SimConfig() {
  ScorerConfig c;
  c.backend.kind = "sim";
  c.l2 = "none";
  return c;
}

ScorerConfig FakeConfig(const FakeOpenAiServer& server, std::string l2 = "none") {
  ScorerConfig c;
  c.backend.kind = "openai-chat";
  c.backend.model_id = "fake-model";
  c.backend.base_url = server.base_url();
  c.backend.http.total_timeout_ms = 2000;
  c.backend.http.max_retries = 1;
  c.backend.http.backoff_initial_ms = 5;
  c.backend.http.backoff_max_ms = 20;
  c.l2 = std::move(l2);
  return c;
}

grace::v1::ScoreRequest RequestFor(std::initializer_list<core::Scene> scenes) {
  grace::v1::ScoreRequest r;
  for (const auto& s : scenes) api::SceneToProto(s, r.add_scenes());
  return r;
}

core::Scene Scene(uint64_t seed, core::Robot robot = core::Robot::kUnspecified) {
  return data::GenerateScene(seed, "scene-" + std::to_string(seed), robot);
}

std::string TempPath(const std::string& name) {
  const auto p = std::filesystem::path(::testing::TempDir()) / ("grace_llm_" + std::to_string(getpid()) + "_" + name);
  std::filesystem::remove(p);
  std::filesystem::remove(p.string() + "-wal");
  std::filesystem::remove(p.string() + "-shm");
  return p.string();
}

TEST(LlmServiceTest, SimScoresEveryActionOfEachSceneAndCachesThem) {
  Running svc(MakeScorer(SimConfig()));
  auto req = RequestFor({Scene(1), Scene(2, core::Robot::kNao)});
  grace::v1::ScoreResponse resp;
  ASSERT_TRUE(svc.Score(req, &resp).ok());
  EXPECT_TRUE(resp.simulated());
  EXPECT_EQ(resp.backend(), "sim");
  EXPECT_EQ(resp.model_id(), "sim:gpt-4o");
  EXPECT_EQ(resp.template_id(), "manners-plus@1");
  ASSERT_EQ(resp.results_size(), 2);
  EXPECT_EQ(resp.results(0).scene_id(), "scene-1");
  EXPECT_EQ(resp.results(0).scores_size(), 8);  // MANNERS-DB scene
  EXPECT_EQ(resp.results(1).scores_size(), 9);  // with a robot: MANNERS-DB+
  for (const auto& a : resp.results(1).scores()) {
    EXPECT_EQ(a.cache_tier(), grace::v1::CACHE_TIER_BACKEND);
    double sum = 0, expected = 0;
    for (const auto& t : a.top_k()) {
      sum += t.probability();
      expected += (t.token()[0] - 'A' + 1) * t.probability();
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_NEAR(a.expected_score(), expected, 1e-12);
    EXPECT_GE(a.expected_score(), 1.0);
    EXPECT_LE(a.expected_score(), 5.0);
  }
  grace::v1::ScoreResponse again;
  ASSERT_TRUE(svc.Score(req, &again).ok());
  for (const auto& a : again.results(1).scores()) EXPECT_EQ(a.cache_tier(), grace::v1::CACHE_TIER_L1);
  EXPECT_EQ(again.results(1).scores(3).expected_score(), resp.results(1).scores(3).expected_score());
  const auto stats = svc.Stats();
  EXPECT_EQ(stats.hits_l1(), 17);
  EXPECT_EQ(stats.misses(), 17);
  EXPECT_EQ(stats.l1_entries(), 17);
  EXPECT_EQ(stats.l2_kind(), "none");
}

TEST(LlmServiceTest, ExplicitActionsAndBadInputNameTheField) {
  Running svc(MakeScorer(SimConfig()));
  auto req = RequestFor({Scene(3), Scene(4)});
  req.add_actions(grace::v1::ACTION_CARRY_DRINKS);
  grace::v1::ScoreResponse resp;
  ASSERT_TRUE(svc.Score(req, &resp).ok());
  ASSERT_EQ(resp.results(1).scores_size(), 1);
  EXPECT_EQ(resp.results(1).scores(0).action(), grace::v1::ACTION_CARRY_DRINKS);

  req.add_actions(grace::v1::ACTION_UNSPECIFIED);
  auto s = svc.Score(req, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("actions[1]"));

  req = RequestFor({Scene(3), Scene(4)});
  req.mutable_scenes(1)->add_features(1.0);
  s = svc.Score(req, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("scenes[1].features"));

  req = RequestFor({Scene(3), Scene(4)});
  req.mutable_scenes(0)->set_features(2, -3);
  s = svc.Score(req, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("scenes[0].features[2] (number_of_people)"));

  s = svc.Score(grace::v1::ScoreRequest(), &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

struct ModeCase {
  Mode mode;
  grpc::StatusCode code;
  const char* message;
};

TEST(LlmServiceTest, BackendMisbehaviourMapsToStatus) {
  FakeOpenAiServer server;
  server.Start();
  server.set_slow_ms(800);
  server.set_retry_after("0");
  auto config = FakeConfig(server);
  config.backend.http.total_timeout_ms = 200;
  Running svc(MakeScorer(config));
  const ModeCase cases[] = {
      {Mode::kSlow, grpc::StatusCode::DEADLINE_EXCEEDED, "timed out"},
      {Mode::kTooManyRequests, grpc::StatusCode::RESOURCE_EXHAUSTED, "HTTP 429"},
      {Mode::kServerError, grpc::StatusCode::UNAVAILABLE, "HTTP 500"},
      {Mode::kMalformedJson, grpc::StatusCode::INTERNAL, "malformed JSON"},
      {Mode::kNoLogprobs, grpc::StatusCode::FAILED_PRECONDITION, "without logprobs"},
      {Mode::kWrongContentType, grpc::StatusCode::INTERNAL, "text/html"},
      {Mode::kNoLetters, grpc::StatusCode::FAILED_PRECONDITION, "answered 'The'"},
  };
  uint64_t seed = 10;
  for (const auto& c : cases) {
    server.SetMode(c.mode);
    auto req = RequestFor({Scene(++seed)});
    req.add_actions(grace::v1::ACTION_CARRY_DRINKS);
    grace::v1::ScoreResponse resp;
    auto s = svc.Score(req, &resp);
    EXPECT_EQ(s.error_code(), c.code) << "mode " << static_cast<int>(c.mode) << ": " << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr(c.message));
    EXPECT_THAT(s.error_message(), HasSubstr("scenes[0] ('scene-" + std::to_string(seed) + "') action carry_drinks"));
    // Failed answers are not cached: once the server behaves, the same
    // request asks the backend again and succeeds.
    server.SetMode(Mode::kOk);
    const int before = server.requests();
    ASSERT_TRUE(svc.Score(req, &resp).ok());
    EXPECT_EQ(resp.results(0).scores(0).cache_tier(), grace::v1::CACHE_TIER_BACKEND);
    EXPECT_EQ(server.requests(), before + 1);
  }
}

TEST(LlmServiceTest, SqliteEntriesSurviveARestart) {
  FakeOpenAiServer server;
  server.Start();
  const std::string path = TempPath("restart.sqlite");
  auto req = RequestFor({Scene(21)});
  grace::v1::ScoreResponse first;
  {
    Running svc(MakeScorer(FakeConfig(server, "sqlite:" + path)));
    ASSERT_TRUE(svc.Score(req, &first).ok());
    EXPECT_EQ(first.results(0).scores(0).cache_tier(), grace::v1::CACHE_TIER_BACKEND);
    EXPECT_EQ(svc.Stats().l2_entries(), 8);
  }
  const int requests = server.requests();
  EXPECT_EQ(requests, 8);
  Running svc(MakeScorer(FakeConfig(server, "sqlite:" + path)));
  grace::v1::ScoreResponse second;
  ASSERT_TRUE(svc.Score(req, &second).ok());
  EXPECT_EQ(server.requests(), requests);  // no backend call
  for (int a = 0; a < 8; ++a) {
    EXPECT_EQ(second.results(0).scores(a).cache_tier(), grace::v1::CACHE_TIER_L2_SQLITE);
    EXPECT_DOUBLE_EQ(second.results(0).scores(a).expected_score(), first.results(0).scores(a).expected_score());
  }
  EXPECT_EQ(svc.Stats().hits_l2(), 8);
  EXPECT_EQ(svc.Stats().l2_kind(), "sqlite");
}

TEST(LlmServiceTest, CorruptSqliteFileIsAClearErrorAtStart) {
  const std::string path = TempPath("corrupt.sqlite");
  {
    std::ofstream out(path, std::ios::binary);
    for (int i = 0; i < 4096; ++i) out.put(static_cast<char>((i * 7919) % 251));
  }
  auto config = SimConfig();
  config.l2 = "sqlite:" + path;
  auto s = LlmScorer::Create(config);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(s.status().message(), HasSubstr(path));
  EXPECT_THAT(s.status().message(), HasSubstr("not a database"));
}

TEST(LlmServiceTest, HundredConcurrentIdenticalMissesMakeOneBackendCall) {
  FakeOpenAiServer server;
  server.Start();
  server.set_slow_ms(300);
  server.SetMode(Mode::kSlow);
  Running svc(MakeScorer(FakeConfig(server)));
  auto req = RequestFor({Scene(31)});
  req.add_actions(grace::v1::ACTION_CARRY_WARM_FOOD);
  std::vector<std::thread> threads;
  std::atomic<int> ok{0};
  std::vector<double> scores(100);
  for (int i = 0; i < 100; ++i) {
    threads.emplace_back([&, i] {
      grace::v1::ScoreResponse resp;
      if (svc.Score(req, &resp).ok()) {
        ++ok;
        scores[i] = resp.results(0).scores(0).expected_score();
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(ok.load(), 100);
  EXPECT_EQ(server.requests(), 1);
  for (double s : scores) EXPECT_EQ(s, scores[0]);
  const auto stats = svc.Stats();
  EXPECT_EQ(stats.misses(), 1);
  EXPECT_EQ(stats.coalesced() + stats.hits_l1(), 99);
  EXPECT_GT(stats.coalesced(), 0);
}

TEST(LlmServiceTest, LabelExplanationAsksOneTwoShotQueryPerCategory) {
  FakeOpenAiServer server;
  server.Start();
  // Letters: A = +1 pole, B = -1 pole, C = not mentioned.
  server.SetAnswer("about safety", {0.1, 0.8, 0.1, 0.0001, 0.0001});
  server.SetAnswer("about the robot's distance", {0.7, 0.2, 0.1, 0.0001, 0.0001});
  server.SetAnswer("Explanation:", {0.05, 0.05, 0.9, 0.0001, 0.0001});
  Running svc(MakeScorer(FakeConfig(server)));
  grace::v1::LabelExplanationRequest req;
  req.set_text("A child could get hurt, although the robot keeps away from people.");
  grace::v1::LabelExplanationResponse resp;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(svc.stub().LabelExplanation(&ctx, req, &resp).ok());
  }
  EXPECT_EQ(server.requests(), 7);
  EXPECT_FALSE(resp.simulated());
  const auto& labels = resp.explanation().labels();
  ASSERT_EQ(labels.size(), 7);
  EXPECT_EQ(labels[1].category(), grace::v1::EXPLANATION_CATEGORY_SAFETY);
  EXPECT_EQ(labels[1].pole(), grace::v1::POLE_NEGATIVE);
  EXPECT_NEAR(labels[1].probability(), 0.8, 1e-3);
  EXPECT_EQ(labels[5].pole(), grace::v1::POLE_POSITIVE);
  EXPECT_EQ(labels[0].pole(), grace::v1::POLE_NEUTRAL);
  EXPECT_NEAR(labels[0].probability(), 0.9, 1e-3);
  // Cached like scores.
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(svc.stub().LabelExplanation(&ctx, req, &resp).ok());
  }
  EXPECT_EQ(server.requests(), 7);
  req.set_text("  ");
  grpc::ClientContext ctx;
  EXPECT_EQ(svc.stub().LabelExplanation(&ctx, req, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST(LlmServiceTest, SimLabelsWithKeywordsAndSaysSo) {
  Running svc(MakeScorer(SimConfig()));
  grace::v1::LabelExplanationRequest req;
  req.set_text("The robot is too close to the child. The room is too crowded.");
  grace::v1::LabelExplanationResponse resp;
  grpc::ClientContext ctx;
  ASSERT_TRUE(svc.stub().LabelExplanation(&ctx, req, &resp).ok());
  EXPECT_TRUE(resp.simulated());
  EXPECT_EQ(resp.explanation().labels(5).pole(), grace::v1::POLE_NEGATIVE);
  EXPECT_EQ(resp.explanation().labels(6).pole(), grace::v1::POLE_NEGATIVE);
  EXPECT_EQ(resp.explanation().labels(1).pole(), grace::v1::POLE_NEUTRAL);
}

TEST(LlmServiceTest, ModelInfoAndMetrics) {
  FakeOpenAiServer server;
  server.Start();
  auto registry = std::make_shared<prometheus::Registry>();
  auto config = FakeConfig(server);
  setenv("GRACE_TEST_KEY_MI", "sk-secret-789", 1);
  config.backend.api_key_env = "GRACE_TEST_KEY_MI";
  Running svc(MakeScorer(config, registry));
  unsetenv("GRACE_TEST_KEY_MI");
  grace::v1::ModelInfo info;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(svc.stub().GetModelInfo(&ctx, {}, &info).ok());
  }
  EXPECT_EQ(info.service(), "llm");
  EXPECT_EQ(info.model_id(), "fake-model");
  EXPECT_EQ(info.details().at("backend"), "openai-chat");
  EXPECT_EQ(info.details().at("template"), "chat-letter@1");
  for (const auto& [k, v] : info.details()) EXPECT_THAT(v, ::testing::Not(HasSubstr("sk-secret")));

  auto req = RequestFor({Scene(41)});
  grace::v1::ScoreResponse resp;
  ASSERT_TRUE(svc.Score(req, &resp).ok());
  ASSERT_TRUE(svc.Score(req, &resp).ok());
  std::map<std::string, double> values;
  for (const auto& family : registry->Collect()) {
    for (const auto& m : family.metric) {
      std::string key = family.name;
      for (const auto& l : m.label) key += "," + l.name + "=" + l.value;
      values[key] = family.type == prometheus::MetricType::Histogram ? m.histogram.sample_count : m.counter.value;
    }
  }
  EXPECT_EQ((values["grace_llm_cache_lookups_total,result=hit,tier=l1"]), 8);
  EXPECT_EQ((values["grace_llm_cache_lookups_total,result=miss,tier=l1"]), 8);
  EXPECT_EQ((values["grace_llm_backend_requests_total,backend=openai-chat,code=OK"]), 8);
  EXPECT_EQ((values["grace_llm_backend_duration_seconds,backend=openai-chat"]), 8);
}

// The real flan-t5-xxl and text-davinci-003 answers replayed through the
// service: expected scores to 1e-9 and the published scene-mean RMSE.
class ReplayTest : public ::testing::TestWithParam<std::pair<const char*, double>> {};

TEST_P(ReplayTest, ReproducesExpectedScoresAndPublishedRmse) {
  const std::string file = kDataDir + "/" + GetParam().first;
  if (!std::filesystem::exists(file)) GTEST_SKIP() << "real MANNERS-DB not found at " << kDataDir;
  auto ds = data::ReadMannersDbCsv(kDataDir + "/not_normallized.csv");
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  auto rows = data::ReadLlmResultsCsv(file);
  ASSERT_TRUE(rows.ok());
  // Scene-mean human score per (scene, action).
  std::map<std::pair<std::string, core::Action>, std::pair<double, int>> human;
  for (const auto& a : ds->annotations) {
    const auto& scene = ds->scenes[a.scene_index];
    for (int s = 0; s < 8; ++s) {
      auto& h = human[{scene.id, core::SlotAction(ds->kind, s, scene.using_circle())}];
      h.first += a.scores[s];
      h.second += 1;
    }
  }
  ScorerConfig config;
  config.backend.kind = "replay";
  config.backend.replay_files = {file};
  config.l2 = "none";
  Running svc(MakeScorer(config));
  std::map<std::string, const core::Scene*> by_id;
  for (const auto& s : ds->scenes) by_id[s.id] = &s;
  grace::v1::ScoreRequest req;
  std::vector<std::string> order;
  for (const auto& r : *rows) {
    if (order.empty() || order.back() != r.scene_id) {
      if (std::find(order.begin(), order.end(), r.scene_id) == order.end()) {
        order.push_back(r.scene_id);
        api::SceneToProto(*by_id.at(r.scene_id), req.add_scenes());
      }
    }
  }
  ASSERT_EQ(order.size(), 100u);
  grace::v1::ScoreResponse resp;
  auto status = svc.Score(req, &resp);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_FALSE(resp.simulated());
  std::map<std::pair<std::string, core::Action>, double> got;
  for (const auto& scene : resp.results()) {
    for (const auto& a : scene.scores()) got[{scene.scene_id(), static_cast<core::Action>(a.action())}] = a.expected_score();
  }
  ASSERT_EQ(got.size(), 800u);
  double se = 0;
  for (const auto& r : *rows) {
    const double e = got.at({r.scene_id, r.action});
    EXPECT_NEAR(e, data::ExpectedScore(r.probs), 1e-9) << r.scene_id;
    const auto& h = human.at({r.scene_id, r.action});
    se += std::pow(h.first / h.second - e, 2);
  }
  const double rmse = std::sqrt(se / rows->size());
  EXPECT_NEAR(rmse, GetParam().second, 5e-5) << GetParam().first;

  // A scene the files do not have is NOT_FOUND naming scene and action.
  auto miss = RequestFor({Scene(99)});
  miss.add_actions(grace::v1::ACTION_CARRY_DRINKS);
  auto s = svc.Score(miss, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(s.error_message(), HasSubstr("scene 'scene-99' action carry_drinks"));
}

// Polls until pred() holds, at most `limit`; whether it did.
template <typename Pred>
bool WaitFor(Pred pred, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

grace::v1::ScoreRequest OneAction(uint64_t seed) {
  auto req = RequestFor({Scene(seed)});
  req.add_actions(grace::v1::ACTION_CARRY_DRINKS);
  return req;
}

// A call that joins another call's backend query waits only until its own
// deadline, and its worker is free again at once; the first call still
// gets the answer, with one backend request for both.
TEST(LlmServiceTest, SingleFlightWaiterStopsAtItsOwnDeadline) {
  FakeOpenAiServer server;
  server.Start();
  server.set_slow_ms(1200);
  server.SetMode(Mode::kSlow);
  Running svc(MakeScorer(FakeConfig(server)));
  const auto req = OneAction(51);
  grpc::Status leader;
  std::thread first([&] {
    grace::v1::ScoreResponse r;
    leader = svc.Score(req, &r);
  });
  ASSERT_TRUE(WaitFor([&] { return server.requests() == 1; }, std::chrono::seconds(5)));
  const auto start = std::chrono::steady_clock::now();
  grace::v1::ScoreResponse resp;
  const auto waiter = svc.Score(req, &resp, std::chrono::milliseconds(200));
  EXPECT_EQ(waiter.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << waiter.error_message();
  // The waiter's worker thread is released (only the first call's remains).
  EXPECT_TRUE(WaitFor([&] { return svc.service().pool().busy() == 1; }, std::chrono::milliseconds(300)))
      << "busy workers: " << svc.service().pool().busy() << " after " << MsSince(start) << " ms";
  EXPECT_LT(MsSince(start), 800);
  first.join();
  EXPECT_TRUE(leader.ok()) << leader.error_message();
  EXPECT_EQ(server.requests(), 1);
  EXPECT_EQ(svc.Stats().coalesced(), 1);
}

// When the call that asked the backend gives up (its deadline), a call
// waiting for the same answer asks again instead of failing with it.
TEST(LlmServiceTest, WaitersAskAgainWhenTheAskingCallGivesUp) {
  FakeOpenAiServer server;
  server.Start();
  server.set_slow_ms(600);
  server.SetMode(Mode::kSlow);
  Running svc(MakeScorer(FakeConfig(server)));
  const auto req = OneAction(52);
  grpc::Status early;
  std::thread first([&] {
    grace::v1::ScoreResponse r;
    early = svc.Score(req, &r, std::chrono::milliseconds(250));
  });
  ASSERT_TRUE(WaitFor([&] { return server.requests() == 1; }, std::chrono::seconds(5)));
  grace::v1::ScoreResponse resp;
  const auto late = svc.Score(req, &resp, std::chrono::seconds(10));
  first.join();
  EXPECT_EQ(early.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << early.error_message();
  ASSERT_TRUE(late.ok()) << late.error_message();
  EXPECT_EQ(resp.results(0).scores(0).cache_tier(), grace::v1::CACHE_TIER_BACKEND);
  EXPECT_EQ(server.requests(), 2);
  EXPECT_EQ(server.abandoned(), 1);
}

// Cache hits are answered on gRPC's thread even when every worker is busy;
// beyond --max-queued-calls a call that needs a worker is refused at once.
TEST(LlmServiceTest, CacheHitsNeedNoWorkerAndAFullQueueIsRefusedAtOnce) {
  FakeOpenAiServer server;
  server.Start();
  server.set_slow_ms(1500);
  Running svc(MakeScorer(FakeConfig(server)), {.worker_threads = 1, .max_queued_calls = 1});
  grace::v1::ScoreResponse resp;
  ASSERT_TRUE(svc.Score(OneAction(60), &resp).ok());  // into L1
  server.SetMode(Mode::kSlow);
  std::vector<grpc::Status> slow(2);
  std::thread running([&] {
    grace::v1::ScoreResponse r;
    slow[0] = svc.Score(OneAction(61), &r);
  });
  ASSERT_TRUE(WaitFor([&] { return server.requests() == 2; }, std::chrono::seconds(5)));
  std::thread queued([&] {
    grace::v1::ScoreResponse r;
    slow[1] = svc.Score(OneAction(62), &r);
  });
  ASSERT_TRUE(WaitFor([&] { return svc.service().pool().queued() == 1; }, std::chrono::seconds(5)));

  auto start = std::chrono::steady_clock::now();
  const auto refused = svc.Score(OneAction(63), &resp);
  EXPECT_LT(MsSince(start), 500);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(refused.error_message(), HasSubstr("--max-queued-calls"));
  EXPECT_THAT(refused.error_message(), HasSubstr("--worker-threads"));

  start = std::chrono::steady_clock::now();
  const auto hit = svc.Score(OneAction(60), &resp);
  EXPECT_LT(MsSince(start), 500);
  ASSERT_TRUE(hit.ok()) << hit.error_message();
  EXPECT_EQ(resp.results(0).scores(0).cache_tier(), grace::v1::CACHE_TIER_L1);
  running.join();
  queued.join();
  EXPECT_TRUE(slow[0].ok()) << slow[0].error_message();
  EXPECT_TRUE(slow[1].ok()) << slow[1].error_message();
  EXPECT_EQ(server.requests(), 3);
}

INSTANTIATE_TEST_SUITE_P(MannersDb, ReplayTest,
                         ::testing::Values(std::make_pair("manners_db_t5_results.csv", 0.7390),
                                           std::make_pair("manners_db_davinci_results.csv", 0.7370)));

}  // namespace
}  // namespace grace::services::llm

namespace grace::services::llm {
namespace {

// Warm-up: the davinci result file imported into SQLite answers an
// openai-completions backend serving text-davinci-003 without any HTTP call
// (the backend here is a closed port).
TEST(LlmServiceTest, ImportedResultFileWarmsTheCacheForItsModel) {
  const std::string file = kDataDir + "/manners_db_davinci_results.csv";
  if (!std::filesystem::exists(file)) GTEST_SKIP() << "real MANNERS-DB not found at " << kDataDir;
  auto rows = data::ReadLlmResultsCsv(file);
  ASSERT_TRUE(rows.ok());
  const std::string path = TempPath("warm.sqlite");
  {
    auto l2 = grace::llm::OpenL2Cache("sqlite:" + path);
    ASSERT_TRUE(l2.ok());
    for (const auto& row : *rows) {
      grace::llm::CacheRecord r{"text-davinci-003", "zhang-davinci@1", 5, row.prompt,
                                grace::llm::TopKFromProbabilities({row.probs.begin(), row.probs.end()}), 0};
      ASSERT_TRUE((*l2)->Put(r.Key(), r).ok());
    }
  }
  auto ds = data::ReadMannersDbCsv(kDataDir + "/not_normallized.csv");
  ASSERT_TRUE(ds.ok());
  const core::Scene* scene = nullptr;
  for (const auto& s : ds->scenes) {
    if (s.id == "261") scene = &s;
  }
  ASSERT_NE(scene, nullptr);
  ScorerConfig c;
  c.backend.kind = "openai-completions";
  c.backend.model_id = "text-davinci-003";
  c.backend.base_url = "http://127.0.0.1:1";
  c.backend.http.max_retries = 0;
  c.l2 = "sqlite:" + path;
  Running svc(MakeScorer(c));
  grace::v1::ScoreResponse resp;
  auto status = svc.Score(RequestFor({*scene}), &resp);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(resp.template_id(), "zhang-davinci@1");
  ASSERT_EQ(resp.results(0).scores_size(), 8);
  for (const auto& a : resp.results(0).scores()) {
    EXPECT_EQ(a.cache_tier(), grace::v1::CACHE_TIER_L2_SQLITE);
    for (const auto& row : *rows) {
      if (row.scene_id == "261" && static_cast<int>(row.action) == a.action()) {
        EXPECT_NEAR(a.expected_score(), data::ExpectedScore(row.probs), 1e-9);
      }
    }
  }
}

// The prompt-key memo must change nothing but speed: with it and without
// it, first and repeated calls give the same scores, tiers and top-k; a
// scene with the same content under another id is answered from L1.
TEST(LlmServiceTest, PromptKeyMemoGivesTheSameAnswersAsBuildingEveryPrompt) {
  ScorerConfig without = SimConfig();
  without.key_memo_scenes = 0;
  Running plain(MakeScorer(without));
  Running memo(MakeScorer(SimConfig()));
  std::vector<core::Scene> scenes;
  for (uint64_t s = 0; s < 40; ++s) scenes.push_back(Scene(100 + s, s % 2 ? core::Robot::kPr2 : core::Robot::kUnspecified));
  grace::v1::ScoreRequest req;
  for (const auto& s : scenes) api::SceneToProto(s, req.add_scenes());
  for (int round = 0; round < 2; ++round) {
    grace::v1::ScoreResponse a, b;
    ASSERT_TRUE(plain.Score(req, &a).ok());
    ASSERT_TRUE(memo.Score(req, &b).ok());
    EXPECT_EQ(a.SerializeAsString(), b.SerializeAsString()) << "round " << round;
  }
  core::Scene renamed = scenes[3];
  renamed.id = "same-scene-other-id";
  grace::v1::ScoreResponse r;
  ASSERT_TRUE(memo.Score(RequestFor({renamed}), &r).ok());
  ASSERT_EQ(r.results_size(), 1);
  EXPECT_EQ(r.results(0).scene_id(), "same-scene-other-id");
  for (const auto& a : r.results(0).scores()) EXPECT_EQ(a.cache_tier(), grace::v1::CACHE_TIER_L1);
  // A changed feature is a new prompt: asked of the backend, not the memo.
  // (The work radius is in the prompt of circle scenes.)
  auto circle = std::find_if(scenes.begin(), scenes.end(), [](const core::Scene& s) { return s.using_circle(); });
  ASSERT_NE(circle, scenes.end());
  core::Scene moved = *circle;
  moved.features[*core::FeatureIndex("robot_work_radius")] += 0.5;
  ASSERT_TRUE(memo.Score(RequestFor({moved}), &r).ok());
  for (const auto& a : r.results(0).scores()) EXPECT_EQ(a.cache_tier(), grace::v1::CACHE_TIER_BACKEND);
}

TEST(LlmServiceTest, OmitTopKKeepsScoresAndTiersAndDropsTheLetters) {
  Running svc(MakeScorer(SimConfig()));
  auto req = RequestFor({Scene(7), Scene(8, core::Robot::kNao)});
  grace::v1::ScoreResponse full, brief;
  ASSERT_TRUE(svc.Score(req, &full).ok());
  req.set_omit_top_k(true);
  ASSERT_TRUE(svc.Score(req, &brief).ok());
  ASSERT_EQ(brief.results_size(), 2);
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(brief.results(i).scores_size(), full.results(i).scores_size());
    for (int a = 0; a < brief.results(i).scores_size(); ++a) {
      const auto& b = brief.results(i).scores(a);
      const auto& f = full.results(i).scores(a);
      EXPECT_EQ(b.action(), f.action());
      EXPECT_EQ(b.expected_score(), f.expected_score());
      EXPECT_EQ(b.cache_tier(), grace::v1::CACHE_TIER_L1);
      EXPECT_EQ(b.top_k_size(), 0);
      EXPECT_GT(f.top_k_size(), 0);
    }
  }
  EXPECT_LT(brief.ByteSizeLong() * 2, full.ByteSizeLong());
}

}  // namespace
}  // namespace grace::services::llm
