// grace-orchestrator over real gRPC on loopback, with fake gate and llm
// servers (tests/services/orchestrator/fakes.h) and the real autoencoder
// service holding a tiny model: every route, validation naming the field,
// batch and stream agreeing with unary, batched backend calls, concurrent
// gate + llm, deadline propagation, an unreachable backend.
#include "services/orchestrator/orchestrator_service.h"

#include <chrono>
#include <filesystem>
#include <thread>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <prometheus/text_serializer.h>

#include "services/autoencoder/autoencoder_service.h"
#include "tests/common/core/time_scale.h"
#include "tests/services/autoencoder/tiny_ae.h"
#include "tests/services/common/loopback.h"
#include "tests/services/orchestrator/fakes.h"

namespace grace::services::orchestrator {
namespace {

using namespace std::chrono_literals;
using grace::v1::AssessRequest;
using grace::v1::AssessResponse;

class OrchestratorTest : public ::testing::Test {
 protected:
  // Plain gRPC servers instead of rpc::Server: the metrics HTTP server takes
  // about 2 s to stop, too slow for a dozen tests; metrics are read from the
  // registry instead.
  void SetUp() override {
    dir_ = testing::TempDir("grace-orch-test");
    testing::WriteTinyAe(dir_ + "/ae.json", "ae-tiny", 3);
    gate_server_ = std::make_unique<testing::LoopbackServer>(&gate_);
    llm_server_ = std::make_unique<testing::LoopbackServer>(&llm_);
    ae_ = std::make_unique<autoencoder::AutoencoderService>(dir_ + "/ae.json", nullptr);
    ASSERT_TRUE(ae_->Load().ok());
    ae_server_ = std::make_unique<testing::LoopbackServer>(ae_.get());
  }
  void TearDown() override {
    server_.reset();
    service_.reset();
    ae_server_.reset();
    std::filesystem::remove_all(dir_);
  }

  void StartOrchestrator(AssessOptions options = {}, std::string llm_target = "") {
    BackendTargets targets;
    targets.gate = gate_server_->target();
    targets.llm = llm_target.empty() ? llm_server_->target() : llm_target;
    targets.autoencoder = ae_server_->target();
    auto backends = Backends::Create(targets, registry_.get());
    ASSERT_TRUE(backends.ok()) << backends.status().message();
    service_ = std::make_unique<OrchestratorService>(std::move(*backends), options, registry_.get());
    server_ = std::make_unique<testing::LoopbackServer>(service_.get());
    stub_ = grace::v1::OrchestratorService::NewStub(
        grpc::CreateChannel(server_->target(), grpc::InsecureChannelCredentials()));
  }

  std::string Metrics() const {
    return prometheus::TextSerializer().Serialize(registry_->Collect());
  }

  // Backends on the fake servers with one Classify in flight that the gate
  // (delay 20 s) has received; its callback stores the code and sets done.
  std::unique_ptr<Backends> BackendsWithASlowClassify(std::atomic<int>* code, std::atomic<bool>* done) {
    gate_.delay_ms = 20000;
    BackendTargets targets;
    targets.gate = gate_server_->target();
    targets.llm = llm_server_->target();
    targets.autoencoder = ae_server_->target();
    auto backends = Backends::Create(targets, nullptr);
    EXPECT_TRUE(backends.ok()) << backends.status().message();
    if (!backends.ok()) return nullptr;
    auto call = std::make_shared<BackendCall<GateClassify>>();
    *call->request.add_scenes() = testing::MakeScene("slow");
    Invoke(**backends, std::chrono::system_clock::now() + 30s, call, [code, done](auto& answered) {
      *code = static_cast<int>(answered.code);
      *done = true;
    });
    call.reset();
    const auto until = std::chrono::steady_clock::now() + 5s;
    while (gate_.classify_calls == 0 && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(1ms);
    EXPECT_EQ(gate_.classify_calls, 1);
    return std::move(*backends);
  }

  grpc::Status Assess(const AssessRequest& req, AssessResponse* resp, std::chrono::milliseconds deadline = 5s) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + deadline);
    return stub_->Assess(&ctx, req, resp);
  }

  static AssessRequest Request(const std::string& id, int people = 2) {
    AssessRequest r;
    *r.mutable_scene() = testing::MakeScene(id, people);
    return r;
  }

  std::string dir_;
  testing::FakeGate gate_;
  testing::FakeLlm llm_;
  std::unique_ptr<testing::LoopbackServer> gate_server_, llm_server_;
  std::unique_ptr<autoencoder::AutoencoderService> ae_;
  std::unique_ptr<testing::LoopbackServer> ae_server_;
  std::shared_ptr<prometheus::Registry> registry_ = std::make_shared<prometheus::Registry>();
  std::unique_ptr<testing::LoopbackServer> server_;
  std::unique_ptr<OrchestratorService> service_;
  std::unique_ptr<grace::v1::OrchestratorService::Stub> stub_;
};

TEST_F(OrchestratorTest, CertainSceneGetsTheLlmScores) {
  StartOrchestrator();
  AssessResponse resp;
  const AssessRequest req = Request("c1", 3);
  ASSERT_TRUE(Assess(req, &resp).ok());
  EXPECT_EQ(resp.scene_id(), "c1");
  EXPECT_EQ(resp.route(), grace::v1::ROUTE_CERTAIN);
  EXPECT_DOUBLE_EQ(resp.p_uncertain(), 0.1);
  ASSERT_EQ(resp.llm_scores_size(), 8);
  EXPECT_EQ(resp.llm_scores(7).action(), grace::v1::ACTION_CLEANING);
  for (int i = 0; i < 8; ++i) {
    EXPECT_DOUBLE_EQ(resp.llm_scores(i).score(), testing::FakeLlmScore(req.scene(), resp.llm_scores(i).action()));
    EXPECT_DOUBLE_EQ(resp.final_scores(i).score(), resp.llm_scores(i).score());
  }
  EXPECT_EQ(resp.corrected_scores_size(), 0);
  EXPECT_FALSE(resp.provisional());
  EXPECT_EQ(resp.gate_model_id(), "fake-gate-1");
  EXPECT_EQ(resp.llm_model_id(), "fake-llm");
}

TEST_F(OrchestratorTest, UncertainWithoutExplanationIsProvisionalAndAsksWhy) {
  StartOrchestrator();
  AssessResponse resp;
  ASSERT_TRUE(Assess(Request("u1"), &resp).ok());
  EXPECT_EQ(resp.route(), grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION);
  EXPECT_TRUE(resp.provisional());
  EXPECT_NE(resp.explanation_request().find("Please say why"), std::string::npos);
  EXPECT_EQ(resp.final_scores_size(), 8);
  EXPECT_DOUBLE_EQ(resp.final_scores(2).score(), resp.llm_scores(2).score());
  EXPECT_EQ(gate_.classify_calls, 1);
  EXPECT_EQ(llm_.score_calls, 1);
}

TEST_F(OrchestratorTest, UncertainWithLabelsIsCorrectedByTheAutoencoder) {
  StartOrchestrator();
  AssessRequest req = Request("u2");
  auto* label = req.mutable_explanation()->add_labels();
  label->set_category(grace::v1::EXPLANATION_CATEGORY_CROWD);
  label->set_pole(grace::v1::POLE_NEGATIVE);
  AssessResponse resp;
  ASSERT_TRUE(Assess(req, &resp).ok());
  EXPECT_EQ(resp.route(), grace::v1::ROUTE_UNCERTAIN_CORRECTED);
  EXPECT_FALSE(resp.provisional());
  EXPECT_EQ(resp.autoencoder_model_id(), "ae-tiny");
  ASSERT_EQ(resp.corrected_scores_size(), 8);
  ASSERT_EQ(resp.explanation_used_size(), 7);
  EXPECT_DOUBLE_EQ(resp.explanation_used(6).value(), 0.0);  // crowd, crowded

  // The same correction asked of the autoencoder directly.
  grace::v1::CorrectRequest direct;
  auto* item = direct.add_items();
  *item->mutable_llm_scores() = resp.llm_scores();
  *item->mutable_explanation()->mutable_labels() = resp.explanation_used();
  grace::v1::CorrectResponse expected;
  ASSERT_TRUE(autoencoder::CorrectBatch(*ae_->current()->model, direct, &expected).ok());
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(resp.corrected_scores(i).action(), expected.items(0).corrected_scores(i).action());
    EXPECT_DOUBLE_EQ(resp.corrected_scores(i).score(), expected.items(0).corrected_scores(i).score());
    EXPECT_DOUBLE_EQ(resp.final_scores(i).score(), resp.corrected_scores(i).score());
  }
}

TEST_F(OrchestratorTest, FreeTextIsLabelledByTheLlmFirst) {
  StartOrchestrator();
  AssessRequest req = Request("u3");
  req.mutable_explanation()->set_text("the robot is too close to the child");
  req.add_actions(grace::v1::ACTION_CARRY_DRINKS);  // a subset: the AE still needs all eight
  AssessResponse resp;
  ASSERT_TRUE(Assess(req, &resp).ok());
  EXPECT_EQ(resp.route(), grace::v1::ROUTE_UNCERTAIN_CORRECTED);
  EXPECT_EQ(llm_.label_calls, 1);
  EXPECT_EQ(llm_.score_calls, 2);
  ASSERT_EQ(resp.explanation_used_size(), 7);
  EXPECT_EQ(resp.explanation_used(5).pole(), grace::v1::POLE_NEGATIVE);  // proximity: close
  EXPECT_DOUBLE_EQ(resp.explanation_used(5).probability(), 0.8);
  ASSERT_EQ(resp.corrected_scores_size(), 1);
  EXPECT_EQ(resp.corrected_scores(0).action(), grace::v1::ACTION_CARRY_DRINKS);
  ASSERT_EQ(resp.llm_scores_size(), 1);
}

TEST_F(OrchestratorTest, BadInputIsInvalidArgumentNamingTheField) {
  StartOrchestrator();
  struct Case {
    std::function<void(AssessRequest*)> edit;
    std::string field;
  };
  const std::vector<Case> cases = {
      {[](AssessRequest* r) { r->mutable_scene()->mutable_features()->RemoveLast(); }, "scene.features"},
      {[](AssessRequest* r) { r->mutable_scene()->set_features(9, std::nan("")); }, "scene.features"},
      {[](AssessRequest* r) { r->mutable_scene()->set_robot(static_cast<grace::v1::Robot>(7)); }, "scene.robot"},
      {[](AssessRequest* r) { r->add_actions(grace::v1::ACTION_STARTING_CONVERSATION); }, "actions[0]"},
      {[](AssessRequest* r) {
         auto* l = r->mutable_explanation()->add_labels();
         l->set_category(grace::v1::EXPLANATION_CATEGORY_SAFETY);
         l->set_value(2);
       },
       "explanation.labels[0].value"},
      {[](AssessRequest* r) { r->clear_scene(); }, "scene"},
  };
  for (const Case& c : cases) {
    AssessRequest req = Request("c-bad");
    c.edit(&req);
    AssessResponse resp;
    const grpc::Status s = Assess(req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.field;
    EXPECT_NE(s.error_message().find(c.field), std::string::npos) << s.error_message();
  }
  EXPECT_EQ(gate_.classify_calls, 0);  // nothing invalid reached a backend
}

// Mixed requests: every route, a bad item, a subset of actions.
std::vector<AssessRequest> MixedRequests(int n) {
  std::vector<AssessRequest> out;
  for (int i = 0; i < n; ++i) {
    AssessRequest r;
    const std::string id = (i % 3 == 0 ? "u" : "c") + std::to_string(i);
    *r.mutable_scene() = testing::MakeScene(id, 1 + i % 4, 0.5 + 0.1 * (i % 7), i % 2 == 0);
    if (i % 6 == 0) {
      auto* l = r.mutable_explanation()->add_labels();
      l->set_category(grace::v1::EXPLANATION_CATEGORY_SAFETY);
      l->set_value(0.1 * (i % 10));
    }
    if (i % 9 == 3) r.mutable_explanation()->set_text(i % 2 ? "too close" : "busy people");
    if (i % 5 == 4) r.add_actions(grace::v1::ACTION_CARRY_WARM_FOOD);
    if (i % 11 == 10) r.mutable_scene()->set_features(2, -1);  // invalid: fails only itself
    out.push_back(std::move(r));
  }
  return out;
}

// The answer without the request id its error names (each call has its own).
AssessResponse WithoutRequestId(AssessResponse r) {
  if (r.has_error()) {
    std::string m = r.error().message();
    if (const auto at = m.rfind(" (request id "); at != std::string::npos) m.resize(at);
    r.mutable_error()->set_message(m);
  }
  return r;
}

void ExpectSame(const AssessResponse& a0, const AssessResponse& b0, const std::string& where) {
  const AssessResponse a = WithoutRequestId(a0), b = WithoutRequestId(b0);
  EXPECT_EQ(a.SerializeAsString(), b.SerializeAsString()) << where << "\n" << a.DebugString() << "\n" << b.DebugString();
}

TEST_F(OrchestratorTest, BatchAndStreamAgreeWithUnary) {
  AssessOptions options;
  options.max_batch = 7;  // several chunks
  StartOrchestrator(options);
  const auto requests = MixedRequests(40);
  std::vector<AssessResponse> unary(requests.size());
  for (size_t i = 0; i < requests.size(); ++i) {
    const grpc::Status s = Assess(requests[i], &unary[i]);
    if (!s.ok()) {
      EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
      unary[i].Clear();
      unary[i].set_scene_id(requests[i].scene().scene_id());
      unary[i].mutable_error()->set_code(s.error_code());
      unary[i].mutable_error()->set_message(s.error_message());
    }
  }
  grace::v1::AssessBatchRequest batch;
  for (const auto& r : requests) *batch.add_requests() = r;
  grace::v1::AssessBatchResponse batch_resp;
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 10s);
    ASSERT_TRUE(stub_->AssessBatch(&ctx, batch, &batch_resp).ok());
  }
  ASSERT_EQ(batch_resp.responses_size(), static_cast<int>(requests.size()));
  int errors = 0;
  for (size_t i = 0; i < requests.size(); ++i) {
    ExpectSame(batch_resp.responses(i), unary[i], "batch item " + std::to_string(i));
    errors += batch_resp.responses(i).has_error();
  }
  EXPECT_EQ(errors, 3);

  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 10s);
  auto stream = stub_->AssessStream(&ctx);
  std::thread writer([&] {
    for (const auto& r : requests) stream->Write(r);
    stream->WritesDone();
  });
  std::vector<AssessResponse> streamed;
  AssessResponse r;
  while (stream->Read(&r)) streamed.push_back(r);
  writer.join();
  ASSERT_TRUE(stream->Finish().ok());
  ASSERT_EQ(streamed.size(), requests.size());
  for (size_t i = 0; i < requests.size(); ++i) ExpectSame(streamed[i], unary[i], "stream item " + std::to_string(i));
}

TEST_F(OrchestratorTest, BatchMakesOneBackendCallPerChunk) {
  AssessOptions options;
  options.max_batch = 250;
  StartOrchestrator(options);
  grace::v1::AssessBatchRequest batch;
  for (int i = 0; i < 1000; ++i) *batch.add_requests() = Request("c" + std::to_string(i), 1 + i % 5);
  // Uncertain scenes with labels go to one Correct per chunk.
  for (int i = 0; i < 1000; i += 10) {
    auto& r = *batch.mutable_requests(i);
    r.mutable_scene()->set_scene_id("u" + std::to_string(i));
    auto* l = r.mutable_explanation()->add_labels();
    l->set_category(grace::v1::EXPLANATION_CATEGORY_HUMAN_STATE);
    l->set_value(1);
  }
  grace::v1::AssessBatchResponse resp;
  grpc::ClientContext ctx;
  ASSERT_TRUE(stub_->AssessBatch(&ctx, batch, &resp).ok());
  ASSERT_EQ(resp.responses_size(), 1000);
  EXPECT_EQ(gate_.classify_calls, 4);
  EXPECT_EQ(llm_.score_calls, 4);
  int corrected = 0;
  for (const auto& r : resp.responses()) corrected += r.route() == grace::v1::ROUTE_UNCERTAIN_CORRECTED;
  EXPECT_EQ(corrected, 100);
  const std::string own = Metrics();
  // Four Classify and Score calls, four Correct calls for the 100 corrected.
  EXPECT_NE(own.find("grace_orchestrator_backend_requests_total{backend=\"autoencoder\",code=\"OK\"} 4"),
            std::string::npos) << own;
  EXPECT_NE(own.find("grace_orchestrator_backend_requests_total{backend=\"llm\",code=\"OK\"} 4"),
            std::string::npos);
  EXPECT_NE(own.find("grace_route_total{route=\"ROUTE_UNCERTAIN_CORRECTED\"} 100"), std::string::npos) << own;
  EXPECT_NE(own.find("grace_route_total{route=\"ROUTE_CERTAIN\"} 900"), std::string::npos);
  EXPECT_NE(own.find("grace_orchestrator_backend_requests_total{backend=\"gate\",code=\"OK\"} 4"), std::string::npos);
}

TEST_F(OrchestratorTest, RefusedSceneInABatchFailsOnlyItself) {
  StartOrchestrator();
  grace::v1::AssessBatchRequest batch;
  for (int i = 0; i < 5; ++i) *batch.add_requests() = Request(i == 2 ? "reject-me" : "c" + std::to_string(i));
  grace::v1::AssessBatchResponse resp;
  grpc::ClientContext ctx;
  ASSERT_TRUE(stub_->AssessBatch(&ctx, batch, &resp).ok());
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(resp.responses(i).has_error(), i == 2) << i;
  }
  EXPECT_EQ(resp.responses(2).error().code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(resp.responses(2).error().message().find("gate"), std::string::npos);
  EXPECT_EQ(resp.responses(3).route(), grace::v1::ROUTE_CERTAIN);
}

TEST_F(OrchestratorTest, GateAndLlmAreCalledConcurrently) {
  StartOrchestrator();
  AssessResponse warm;
  ASSERT_TRUE(Assess(Request("c0"), &warm).ok());  // connect first
  // Delays and bound grow together under the sanitizers (time_scale.h), so
  // the test still tells concurrent (about 1 delay) from sequential (2).
  const int delay_ms = static_cast<int>(grace::test_time::ScaledMs(300));
  gate_.delay_ms = delay_ms;
  llm_.delay_ms = delay_ms;
  const auto begin = std::chrono::steady_clock::now();
  AssessResponse resp;
  ASSERT_TRUE(Assess(Request("c1"), &resp).ok());
  const double took = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
  EXPECT_GE(took, delay_ms);
  EXPECT_LT(took, delay_ms * 560.0 / 300.0);  // sequential calls would take 2 x delay_ms
}

TEST_F(OrchestratorTest, ClientDeadlinePropagatesToTheBackends) {
  StartOrchestrator();
  AssessResponse warm;
  ASSERT_TRUE(Assess(Request("c0"), &warm).ok());
  // The bound and the gate's delay grow together under the sanitizers
  // (time_scale.h), so the bound still tells a propagated deadline from a
  // wait for the gate.
  gate_.delay_ms = static_cast<int>(grace::test_time::ScaledMs(2000));
  const auto begin = std::chrono::steady_clock::now();
  AssessResponse resp;
  const grpc::Status s = Assess(Request("c1"), &resp, 200ms);
  const double took = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_LT(took, grace::test_time::ScaledMs(600));
  gate_.delay_ms = 0;
}

TEST_F(OrchestratorTest, BackendTimeoutAppliesWhenTheClientSetsNoDeadline) {
  AssessOptions options;
  // Scaled: under TSan even the gate's answer can take 200 ms (time_scale.h).
  options.backend_timeout = std::chrono::milliseconds(static_cast<int64_t>(grace::test_time::ScaledMs(200)));
  StartOrchestrator(options);
  llm_.delay_ms = static_cast<int>(grace::test_time::ScaledMs(2000));  // scaled with the bound, as above
  const auto begin = std::chrono::steady_clock::now();
  grpc::ClientContext ctx;  // no deadline
  AssessResponse resp;
  const grpc::Status s = stub_->Assess(&ctx, Request("c1"), &resp);
  const double took = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - begin).count();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_NE(s.error_message().find("llm backend (--llm"), std::string::npos) << s.error_message();
  EXPECT_LT(took, grace::test_time::ScaledMs(1000));
  llm_.delay_ms = 0;
}

// A port nothing listens on: bind one, then close it.
int DeadPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  socklen_t len = sizeof(addr);
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  close(fd);
  return ntohs(addr.sin_port);
}

TEST_F(OrchestratorTest, UnreachableBackendIsUnavailableNamingTheFlag) {
  const int dead_port = DeadPort();
  StartOrchestrator({}, "127.0.0.1:" + std::to_string(dead_port));
  AssessResponse resp;
  const grpc::Status s = Assess(Request("c1"), &resp, 3s);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_NE(s.error_message().find("llm backend (--llm 127.0.0.1:" + std::to_string(dead_port)), std::string::npos)
      << s.error_message();
}

TEST_F(OrchestratorTest, ExplainReturnsTheAutoencoderExplanations) {
  StartOrchestrator();
  grace::v1::ExplainScoresRequest req;
  *req.mutable_scene() = testing::MakeScene("e1", 2, 1.0, /*circle=*/false);
  const auto actions = core::SceneActions(core::DatasetKind::kMannersDb, false);
  for (size_t i = 0; i < actions.size(); ++i) {
    auto* s = req.add_human_scores();
    s->set_action(static_cast<grace::v1::Action>(actions[actions.size() - 1 - i]));
    s->set_score(1 + i % 5);
  }
  grace::v1::ExplainScoresResponse resp;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub_->Explain(&ctx, req, &resp).ok());
  }
  EXPECT_EQ(resp.scene_id(), "e1");
  EXPECT_EQ(resp.autoencoder_model_id(), "ae-tiny");
  ASSERT_EQ(resp.explanations_size(), 7);
  for (int k = 1; k < 7; ++k) EXPECT_GE(resp.explanations(k - 1).probability(), resp.explanations(k).probability());

  req.mutable_human_scores(3)->set_score(0);
  grpc::ClientContext ctx;
  const grpc::Status s = stub_->Explain(&ctx, req, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("human_scores[3].score is 0"), std::string::npos) << s.error_message();
  req.mutable_human_scores(3)->set_score(3);
  req.mutable_human_scores(0)->set_action(grace::v1::ACTION_CLEANING);  // arrow scene has no cleaning slot
  grpc::ClientContext ctx2;
  EXPECT_EQ(stub_->Explain(&ctx2, req, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(OrchestratorTest, ModelInfoReportsTheBackendsModels) {
  StartOrchestrator();
  grace::v1::ModelInfo info;
  grpc::ClientContext ctx;
  ASSERT_TRUE(stub_->GetModelInfo(&ctx, {}, &info).ok());
  EXPECT_EQ(info.service(), "orchestrator");
  EXPECT_EQ(info.model_id(), "gate=fake-gate-1;llm=fake-llm;autoencoder=ae-tiny");
  EXPECT_EQ(info.details().at("autoencoder_model_id"), "ae-tiny");
  EXPECT_EQ(info.details().at("gate_target"), gate_server_->target());
}

TEST_F(OrchestratorTest, ModelInfoNamesABackendThatDoesNotAnswer) {
  const std::string dead = "127.0.0.1:" + std::to_string(DeadPort());
  StartOrchestrator({}, dead);
  grace::v1::ModelInfo info;
  grpc::ClientContext ctx;
  ASSERT_TRUE(stub_->GetModelInfo(&ctx, {}, &info).ok());
  EXPECT_EQ(info.model_id(), "gate=fake-gate-1;llm=?;autoencoder=ae-tiny");
  EXPECT_EQ(info.build_version(), GRACE_VERSION);
  EXPECT_EQ(info.details().at("llm_target"), dead);
  EXPECT_EQ(info.details().count("llm_model_id"), 0u);
  EXPECT_NE(info.details().at("llm_error").find("llm backend (--llm " + dead), std::string::npos)
      << info.details().at("llm_error");
}

TEST_F(OrchestratorTest, ExplainNamesAMissingHumanScore) {
  StartOrchestrator();
  grace::v1::ExplainScoresRequest req;
  *req.mutable_scene() = testing::MakeScene("e2", 2, 1.0, /*circle=*/true);
  for (core::Action a : core::SceneActions(core::DatasetKind::kMannersDb, true)) {
    if (a == core::Action::kCarryDrinks) continue;
    auto* s = req.add_human_scores();
    s->set_action(static_cast<grace::v1::Action>(a));
    s->set_score(3);
  }
  grace::v1::ExplainScoresResponse resp;
  grpc::ClientContext ctx;
  ctx.AddMetadata("x-request-id", "t-explain-1");
  const grpc::Status s = stub_->Explain(&ctx, req, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  // The caller's request id ends the message, for the operator's logs.
  EXPECT_EQ(s.error_message(),
            "human_scores is missing ACTION_CARRY_DRINKS; give one score for each of the scene's 8 actions "
            "(request id t-explain-1)");
}

}  // namespace
}  // namespace grace::services::orchestrator

namespace grace::services::orchestrator {
namespace {

// Regression tests for the defects of issue 13 (each failed, or under ASan /
// TSan reported, on the code before the fix).

// Fail closed: a gate answer that is not a probability, or a label this
// build does not know, must not route the scene as CERTAIN.
TEST_F(OrchestratorTest, NanOrUnknownGateAnswerIsAnErrorNotCertain) {
  StartOrchestrator();
  for (const std::string id : {"xnan-1", "xlabel-1"}) {
    AssessResponse resp;
    const grpc::Status s = Assess(Request(id), &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INTERNAL) << id;
    EXPECT_NE(s.error_message().find("gate backend (--gate " + gate_server_->target()), std::string::npos)
        << s.error_message();
    EXPECT_NE(resp.route(), grace::v1::ROUTE_CERTAIN) << id;
  }
}

// LabelExplanation and the extra full Score call of one scene fail at the
// same moment on two gRPC threads: both wrote AssessItem::status unlocked (a
// data race TSan reports; with long messages it could corrupt the string).
// Now one failure wins and the answer is a clean error.
TEST_F(OrchestratorTest, SecondStageFailuresTogetherGiveOneCleanError) {
  StartOrchestrator();
  llm_.fail_second_stage = true;
  for (int i = 0; i < 50; ++i) {
    AssessRequest req = Request("u-race-" + std::to_string(i));
    req.mutable_explanation()->set_text("the robot is too close");
    req.add_actions(grace::v1::ACTION_CARRY_DRINKS);  // a subset: the full Score call is needed
    AssessResponse resp;
    const grpc::Status s = Assess(req, &resp);
    ASSERT_EQ(s.error_code(), grpc::StatusCode::INTERNAL) << s.error_message();
    EXPECT_NE(s.error_message().find("fake llm"), std::string::npos) << s.error_message();
    EXPECT_NE(s.error_message().find("failed on purpose"), std::string::npos) << s.error_message();
  }
}

// Every item of a batch fails validation, one chunk per item: each chunk
// finished inside the call that started the next one, nesting one stack
// frame set per chunk (200,000 chunks overflowed the stack).
TEST_F(OrchestratorTest, BatchOfInvalidItemsInTinyChunksDoesNotRecurse) {
  AssessOptions options;
  options.max_batch = 1;
  options.batch_parallelism = 1;
  options.max_batch_items = 1000000;
  StartOrchestrator(options);
  grace::v1::AssessBatchRequest req;
  constexpr int kItems = 200000;
  for (int i = 0; i < kItems; ++i) req.add_requests();  // no scene: INVALID_ARGUMENT each
  grace::v1::AssessBatchResponse resp;
  grpc::ClientContext ctx;
  // 200,000 items take several times longer under TSan (time_scale.h).
  ctx.set_deadline(std::chrono::system_clock::now() +
                   std::chrono::milliseconds(static_cast<int64_t>(grace::test_time::ScaledMs(60000))));
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);  // 200,000 error answers are ~10 MB
  auto stub = grace::v1::OrchestratorService::NewStub(
      grpc::CreateCustomChannel(server_->target(), grpc::InsecureChannelCredentials(), args));
  const grpc::Status s = stub->AssessBatch(&ctx, req, &resp);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_EQ(resp.responses_size(), kItems);
  EXPECT_EQ(resp.responses(kItems - 1).error().code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(gate_.classify_calls, 0);
}

// A client cancels a busy stream: groups are in flight at the (slow)
// backends, more requests wait, writes fail. Finish and OnDone ran while a
// group was in flight, and the next group read the freed server context
// (ASan: heap-use-after-free in StartGroup). The orchestrator must go on
// serving, with nothing left in flight.
TEST_F(OrchestratorTest, CancellingBusyStreamsLeavesTheServerHealthy) {
  AssessOptions options;
  options.stream_window = 16;
  StartOrchestrator(options);
  gate_.delay_ms = 30;
  for (int round = 0; round < 20; ++round) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 10s);
    auto stream = stub_->AssessStream(&ctx);
    for (int i = 0; i < 40; ++i) {
      if (!stream->Write(Request("c-" + std::to_string(round) + "-" + std::to_string(i)))) break;
    }
    AssessResponse r;
    if (round % 2 == 0) stream->Read(&r);  // sometimes after the first answer
    std::this_thread::sleep_for(std::chrono::milliseconds(round % 5 * 7));
    ctx.TryCancel();
    stream->Finish();
  }
  gate_.delay_ms = 0;
  AssessResponse resp;
  ASSERT_TRUE(Assess(Request("after"), &resp).ok());
  EXPECT_EQ(resp.route(), grace::v1::ROUTE_CERTAIN);
  // The service (and its Backends) goes with calls that were cancelled
  // still unwinding; ~Backends must wait for them.
  server_.reset();
  service_.reset();
}

// ~Backends waited at most 5 s, after which a callback still in flight could
// touch the freed stubs; now it cancels what is in flight and waits for it,
// which is quick.
TEST_F(OrchestratorTest, DestroyingBackendsCancelsCallsInFlightAndWaitsForThem) {
  std::atomic<bool> done{false};
  std::atomic<int> code{-1};
  auto backends = BackendsWithASlowClassify(&code, &done);
  ASSERT_TRUE(backends);
  const auto begin = std::chrono::steady_clock::now();
  backends.reset();
  const auto took = std::chrono::steady_clock::now() - begin;
  EXPECT_TRUE(done) << "~Backends returned with the callback still to run";
  EXPECT_EQ(code, static_cast<int>(grpc::StatusCode::CANCELLED));
  EXPECT_LT(took, 2s);
  gate_.delay_ms = 0;
}

// What ~OrchestratorService calls before its assessor and memory go: the
// call in flight is cancelled and its callback has run when Quiesce returns;
// a call started after it fails at once without reaching the backend, and a
// second Quiesce (the one in ~Backends) returns at once.
TEST_F(OrchestratorTest, QuiesceWaitsForCallbacksAndRefusesNewCalls) {
  std::atomic<bool> done{false};
  std::atomic<int> code{-1};
  auto backends = BackendsWithASlowClassify(&code, &done);
  ASSERT_TRUE(backends);
  backends->Quiesce();
  EXPECT_TRUE(done) << "Quiesce returned with the callback still to run";
  EXPECT_EQ(code, static_cast<int>(grpc::StatusCode::CANCELLED));
  EXPECT_TRUE(backends->shutting_down());

  std::atomic<int> late_code{-1};
  auto late = std::make_shared<BackendCall<GateClassify>>();
  *late->request.add_scenes() = testing::MakeScene("late");
  Invoke(*backends, std::chrono::system_clock::now() + 30s, late,
         [&](auto& answered) { late_code = static_cast<int>(answered.code); });
  late.reset();
  EXPECT_EQ(late_code, static_cast<int>(grpc::StatusCode::UNAVAILABLE));
  EXPECT_EQ(gate_.classify_calls, 1);  // never sent
  const auto begin = std::chrono::steady_clock::now();
  backends.reset();
  EXPECT_LT(std::chrono::steady_clock::now() - begin, 1s);
  gate_.delay_ms = 0;
}

}  // namespace
}  // namespace grace::services::orchestrator
