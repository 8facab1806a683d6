// The interactive loop through real processes (beyond the paper): ranked
// questions on an uncertain scene and the answer that corrects it; the
// preference memory: a remembered explanation corrects a similar scene of
// the same user and never another user's, ForgetUser, a restart with
// SQLite, two orchestrators sharing a real redis-server.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <thread>

#include "tests/integration/test_support.h"
#include "tests/services/llm/process_util.h"
#include "tools/grace/client/process.h"
#include "tools/grace/client/stack.h"

namespace grace::itest {
namespace {

using grace::v1::AssessRequest;
using grace::v1::AssessResponse;

AssessResponse Assess(grace::v1::OrchestratorService::Stub& stub, const AssessRequest& req) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  AssessResponse resp;
  const grpc::Status st = stub.Assess(&ctx, req, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return resp;
}

double MaxDiff(const google::protobuf::RepeatedPtrField<grace::v1::ActionScore>& a,
               const google::protobuf::RepeatedPtrField<grace::v1::ActionScore>& b) {
  if (a.size() != b.size()) return 1e9;
  double d = 0;
  for (int i = 0; i < a.size(); ++i) {
    if (a[i].action() != b[i].action()) return 1e9;
    d = std::max(d, std::abs(a[i].score() - b[i].score()));
  }
  return d;
}

// The first scenes of the fixture the gate routes as uncertain.
std::vector<AssessRequest> UncertainScenes(grace::v1::OrchestratorService::Stub& stub, const Fixture& f, size_t n) {
  grace::v1::AssessBatchRequest req;
  for (auto& r : FixtureScenes(f, 300)) *req.add_requests() = r;
  grpc::ClientContext ctx;
  grace::v1::AssessBatchResponse resp;
  const grpc::Status st = stub.AssessBatch(&ctx, req, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  std::vector<AssessRequest> out;
  for (int i = 0; i < resp.responses_size() && out.size() < n; ++i) {
    if (resp.responses(i).route() == grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION) out.push_back(req.requests(i));
  }
  EXPECT_EQ(out.size(), n) << "too few uncertain scenes among 300";
  return out;
}

AssessRequest WithLabel(AssessRequest r, grace::v1::ExplanationCategory c, grace::v1::Pole pole) {
  auto* l = r.mutable_explanation()->add_labels();
  l->set_category(c);
  l->set_pole(pole);
  return r;
}

AssessRequest ForUser(AssessRequest r, const std::string& user) {
  r.set_user_id(user);
  return r;
}

TEST(Interactive, RankedQuestionsAndTheAnswerThatCorrects) {
  GRACE_REQUIRE_STACK(f);
  auto stack = StartStack(f, TestDir("interactive_questions"));
  ASSERT_TRUE(stack.ok()) << stack.status().ToString();
  auto stub = OrchestratorStub((*stack)->orchestrator().address());
  const auto scenes = UncertainScenes(*stub, f, 1);
  if (HasFailure()) return;
  AssessRequest req = scenes[0];
  req.add_actions(grace::v1::ACTION_CARRY_DRINKS);
  req.add_actions(grace::v1::ACTION_VACUUM_CLEANING);
  const AssessResponse asked = Assess(*stub, req);
  ASSERT_EQ(asked.route(), grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION);
  EXPECT_FALSE(asked.explanation_request().empty());  // kept for older clients
  ASSERT_EQ(asked.questions_size(), 7);
  std::set<int> categories;
  for (int q = 0; q < asked.questions_size(); ++q) {
    const auto& question = asked.questions(q);
    categories.insert(question.category());
    EXPECT_FALSE(question.text().empty());
    EXPECT_EQ(question.text().back(), '?');
    if (q > 0) EXPECT_LE(question.expected_change(), asked.questions(q - 1).expected_change());
    ASSERT_EQ(question.answers_size(), 2);
    EXPECT_NE(question.answers(0).pole(), question.answers(1).pole());
    EXPECT_NEAR(question.answers(0).probability() + question.answers(1).probability(), 1.0, 1e-9);
    for (const auto& a : question.answers()) {
      EXPECT_FALSE(a.label().empty());
      ASSERT_EQ(a.scores_size(), 2);  // the actions asked for, in request order
      EXPECT_EQ(a.scores(0).action(), grace::v1::ACTION_CARRY_DRINKS);
      EXPECT_EQ(a.scores(1).action(), grace::v1::ACTION_VACUUM_CLEANING);
    }
  }
  EXPECT_EQ(categories.size(), 7u);
  EXPECT_GT(asked.questions(0).expected_change(), 0.0);

  // The robot asks the first question; the person says yes.
  const auto& first = asked.questions(0);
  const AssessResponse answered = Assess(*stub, WithLabel(req, first.category(), first.answers(0).pole()));
  EXPECT_EQ(answered.route(), grace::v1::ROUTE_UNCERTAIN_CORRECTED);
  EXPECT_EQ(answered.explanation_source(), grace::v1::EXPLANATION_SOURCE_REQUEST);
  EXPECT_EQ(answered.questions_size(), 0);
  // What the question promised is what the correction gives (float32, and
  // the what-if rows run batched).
  EXPECT_LT(MaxDiff(answered.final_scores(), first.answers(0).scores()), 1e-3);

  const std::string metrics = Metrics((*stack)->orchestrator());
  EXPECT_GE(client::SumMetric(metrics, "grace_questions_asked_total"), 1.0);
  EXPECT_GE(client::SumMetric(metrics, "grace_answers_received_total"), 1.0);
}

struct Memories {
  AssessRequest explained;  // with alice's explanation
  AssessRequest again;      // the same scene, no explanation
};

Memories AliceMemory(const std::vector<AssessRequest>& scenes) {
  Memories m;
  m.explained = ForUser(WithLabel(WithLabel(scenes[0], grace::v1::EXPLANATION_CATEGORY_ROBOT_PROXIMITY,
                                            grace::v1::POLE_NEGATIVE),
                                  grace::v1::EXPLANATION_CATEGORY_HUMAN_STATE, grace::v1::POLE_NEGATIVE),
                        "alice");
  m.again = ForUser(scenes[0], "alice");
  return m;
}

int64_t ForgetUser(grace::v1::OrchestratorService::Stub& stub, const std::string& user) {
  grpc::ClientContext ctx;
  grace::v1::ForgetUserRequest req;
  req.set_user_id(user);
  grace::v1::ForgetUserResponse resp;
  const grpc::Status st = stub.ForgetUser(&ctx, req, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return resp.removed();
}

grace::v1::ListMemoryResponse ListMemory(grace::v1::OrchestratorService::Stub& stub, const std::string& user) {
  grpc::ClientContext ctx;
  grace::v1::ListMemoryRequest req;
  req.set_user_id(user);
  grace::v1::ListMemoryResponse resp;
  const grpc::Status st = stub.ListMemory(&ctx, req, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return resp;
}

StatusOr<std::unique_ptr<client::ServiceProcess>> StartOrchestrator(client::Stack& stack, const std::string& dir,
                                                                    const std::string& name,
                                                                    const std::vector<std::string>& extra) {
  client::ProcessSpec spec;
  spec.name = name;
  spec.binary = client::ServiceBinary(BinDir(), "orchestrator");
  spec.args = {"--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0", "--gate", client::AddressList(stack.gates()),
               "--llm", client::AddressList(stack.llms()), "--autoencoder", client::AddressList(stack.autoencoders())};
  spec.args.insert(spec.args.end(), extra.begin(), extra.end());
  spec.port_file = dir + "/" + name + ".port.json";
  spec.log_file = dir + "/" + name + ".log";
  return client::ServiceProcess::Start(std::move(spec));
}

TEST(Interactive, MemoryCorrectsTheSameUserOnlyAndSurvivesARestartWithSqlite) {
  GRACE_REQUIRE_STACK(f);
  const std::string dir = TestDir("interactive_memory_sqlite");
  const std::string db = dir + "/memory.sqlite";
  std::filesystem::remove(db);
  auto stack = StartStack(f, dir);
  ASSERT_TRUE(stack.ok()) << stack.status().ToString();
  // The stack's own orchestrator has no memory: memory is off by default.
  auto plain = OrchestratorStub((*stack)->orchestrator().address());
  const auto scenes = UncertainScenes(*plain, f, 1);
  if (HasFailure()) return;
  const Memories m = AliceMemory(scenes);
  {
    grpc::ClientContext ctx;
    grace::v1::ForgetUserRequest req;
    req.set_user_id("alice");
    grace::v1::ForgetUserResponse resp;
    EXPECT_EQ(plain->ForgetUser(&ctx, req, &resp).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  }

  auto orchestrator = StartOrchestrator(**stack, dir, "memory-orchestrator", {"--memory", "sqlite:" + db});
  ASSERT_TRUE(orchestrator.ok()) << orchestrator.status().ToString();
  auto stub = OrchestratorStub((*orchestrator)->address());
  const AssessResponse explained = Assess(*stub, m.explained);
  ASSERT_EQ(explained.route(), grace::v1::ROUTE_UNCERTAIN_CORRECTED);
  EXPECT_EQ(explained.explanation_source(), grace::v1::EXPLANATION_SOURCE_REQUEST);

  const AssessResponse recalled = Assess(*stub, m.again);
  ASSERT_EQ(recalled.route(), grace::v1::ROUTE_UNCERTAIN_CORRECTED);
  EXPECT_EQ(recalled.explanation_source(), grace::v1::EXPLANATION_SOURCE_MEMORY);
  ASSERT_EQ(recalled.memory_ids_size(), 1);
  EXPECT_LT(MaxDiff(recalled.final_scores(), explained.final_scores()), 1e-5);
  EXPECT_FALSE(recalled.provisional());

  // Another user, or no user: nothing remembered, the robot asks.
  EXPECT_EQ(Assess(*stub, ForUser(scenes[0], "bob")).route(), grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION);
  AssessRequest anonymous = scenes[0];
  EXPECT_EQ(Assess(*stub, anonymous).route(), grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION);

  const auto listed = ListMemory(*stub, "alice");
  ASSERT_EQ(listed.entries_size(), 1);
  EXPECT_EQ(listed.entries(0).id(), recalled.memory_ids(0));
  EXPECT_EQ(listed.entries(0).user_id(), "alice");
  EXPECT_EQ(listed.entries(0).scene_id(), scenes[0].scene().scene_id());
  EXPECT_EQ(listed.entries(0).labels_size(), 7);
  EXPECT_GT(listed.entries(0).features_size(), 0);
  EXPECT_EQ(ListMemory(*stub, "bob").entries_size(), 0);
  const std::string metrics = Metrics(**orchestrator);
  EXPECT_EQ(client::SumMetric(metrics, "grace_memory_lookups_total", {"result=\"hit\""}), 1.0);
  EXPECT_GE(client::SumMetric(metrics, "grace_memory_lookups_total", {"result=\"miss\""}), 1.0);

  // A restart keeps the memory (SQLite file).
  (*orchestrator)->Terminate();
  orchestrator = StartOrchestrator(**stack, dir, "memory-orchestrator-2", {"--memory", "sqlite:" + db});
  ASSERT_TRUE(orchestrator.ok()) << orchestrator.status().ToString();
  stub = OrchestratorStub((*orchestrator)->address());
  const AssessResponse after_restart = Assess(*stub, m.again);
  EXPECT_EQ(after_restart.explanation_source(), grace::v1::EXPLANATION_SOURCE_MEMORY);
  EXPECT_EQ(after_restart.route(), grace::v1::ROUTE_UNCERTAIN_CORRECTED);

  // ForgetUser: gone, and the robot asks again.
  EXPECT_EQ(ForgetUser(*stub, "alice"), 1);
  EXPECT_EQ(ListMemory(*stub, "alice").entries_size(), 0);
  EXPECT_EQ(Assess(*stub, m.again).route(), grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION);
}

TEST(Interactive, TwoOrchestratorsShareTheMemoryOverRedis) {
  GRACE_REQUIRE_STACK(f);
  const std::string redis = testing::FindRedisServer();
  if (redis.empty()) GTEST_SKIP() << "redis-server is not installed (apt-get install redis-server)";
  const std::string dir = TestDir("interactive_memory_redis");
  const int redis_port = testing::FreePort();
  testing::ChildProcess redis_server({redis, "--port", std::to_string(redis_port), "--bind", "127.0.0.1", "--save",
                                      "", "--appendonly", "no"},
                                     dir + "/redis.log");
  for (int i = 0; i < 200 && !testing::RedisAnswers(redis_port); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(testing::RedisAnswers(redis_port)) << redis_server.Log();
  const std::string memory = "redis://127.0.0.1:" + std::to_string(redis_port);

  auto stack = StartStack(f, dir, StackSpec{.orchestrator_args = {"--memory", memory}});
  ASSERT_TRUE(stack.ok()) << stack.status().ToString();
  auto a = OrchestratorStub((*stack)->orchestrator().address());
  auto second = StartOrchestrator(**stack, dir, "orchestrator-b", {"--memory", memory});
  ASSERT_TRUE(second.ok()) << second.status().ToString();
  auto b = OrchestratorStub((*second)->address());
  const auto scenes = UncertainScenes(*a, f, 1);
  if (HasFailure()) return;
  const Memories m = AliceMemory(scenes);

  const AssessResponse explained = Assess(*a, m.explained);
  ASSERT_EQ(explained.route(), grace::v1::ROUTE_UNCERTAIN_CORRECTED);
  // The other orchestrator knows it.
  const AssessResponse recalled = Assess(*b, m.again);
  EXPECT_EQ(recalled.route(), grace::v1::ROUTE_UNCERTAIN_CORRECTED);
  EXPECT_EQ(recalled.explanation_source(), grace::v1::EXPLANATION_SOURCE_MEMORY);
  EXPECT_LT(MaxDiff(recalled.final_scores(), explained.final_scores()), 1e-5);
  EXPECT_EQ(Assess(*b, ForUser(scenes[0], "bob")).route(), grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION);
  EXPECT_EQ(ListMemory(*a, "alice").entries_size(), 1);
  // Forgotten through one, gone for both.
  EXPECT_EQ(ForgetUser(*b, "alice"), 1);
  EXPECT_EQ(Assess(*a, m.again).route(), grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION);
}

}  // namespace
}  // namespace grace::itest
