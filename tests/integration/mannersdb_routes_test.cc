// Real MANNERS-DB scenes (8 action slots, no robot) through real processes,
// set up the way `grace up --data real` does it: the gate trained on the real
// scenes, the autoencoder trained for MANNERS-DB's 8 slots on the SYNTHETIC
// twin's MANNERS-DB view (real MANNERS-DB has no explanations), the llm
// replaying the real flan-t5-xxl answers. An 8-slot scene with a free-text
// explanation must take ROUTE_UNCERTAIN_CORRECTED; a scene whose action
// count does not fit the loaded autoencoder must fail with
// FAILED_PRECONDITION naming the mismatch, without failing its neighbours.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <iostream>
#include <set>
#include <thread>
#include <unordered_set>

#include "common/core/schema.h"
#include "tests/integration/test_support.h"
#include "tools/grace/client/artifacts.h"
#include "tools/grace/client/scene_file.h"

namespace grace::itest {
namespace {
namespace fs = std::filesystem;

using grace::v1::AssessRequest;
using grace::v1::AssessResponse;

std::string RealDir() { return GRACE_MANNERSDB_DIR; }
std::string RealScenes() { return RealDir() + "/not_normallized.csv"; }
std::string T5Results() { return RealDir() + "/manners_db_t5_results.csv"; }

#define GRACE_REQUIRE_REAL_DATA()                                                                   \
  do {                                                                                              \
    std::error_code ec_;                                                                            \
    if (!fs::exists(RealScenes(), ec_) || !fs::exists(T5Results(), ec_))                           \
      GTEST_SKIP() << "real MANNERS-DB not found at " << RealDir() << " (GRACE_MANNERSDB_DIR)";     \
  } while (0)

// The gate and 8-slot autoencoder, trained through the code `grace up` runs
// (client::EnsureGateArtifact / EnsureAutoencoderArtifact) on the shared fixture's
// small twin, so it takes seconds; kept in <build>/tests/integration/
// fixture-mannersdb for the other test processes while the shared fixture
// (its stamp) is unchanged.
struct RealFixture {
  Fixture twin;            // the shared fixture (9-slot autoencoder, small twin)
  std::string dir;
  std::string gate_model;  // trained on real MANNERS-DB
  std::string autoencoder_model;    // 8 slots, trained on the twin's MANNERS-DB view
};

Status TrainReal(const RealFixture& r) {
  // EnsureAutoencoderArtifact takes the twin from DIR/twin: the fixture's small one.
  std::error_code ec;
  fs::remove_all(r.dir + "/twin", ec);
  fs::create_directories(r.dir + "/twin", ec);
  fs::copy_file(r.twin.data, r.dir + "/twin/annotations.csv", fs::copy_options::overwrite_existing, ec);
  if (ec) return Internal("copying " + r.twin.data + ": " + ec.message());
  GRACE_ASSIGN_OR_RETURN(auto data, client::ChooseData(RealDir(), r.dir, GraceBinary()));
  client::TrainPlan plan;
  plan.grace_binary = GraceBinary();
  plan.work_dir = r.dir;
  plan.data = data;
  plan.gate_extra = {"--no-cv", "--candidates", "2"};
  plan.ae_extra = {"--max-epochs", "5"};
  GRACE_RETURN_IF_ERROR(client::EnsureGateArtifact(plan, r.gate_model));
  return client::EnsureAutoencoderArtifact(plan, r.autoencoder_model);
}

std::string ReadStamp(const std::string& path) {
  std::string s;
  std::ifstream(path) >> s;
  return s;
}

StatusOr<RealFixture> RealFixtureFor(const Fixture& twin) {
  RealFixture r;
  r.twin = twin;
  r.dir = BinDir() + "/tests/integration/fixture-mannersdb";
  r.gate_model = r.dir + "/gate.model";
  r.autoencoder_model = r.dir + "/autoencoder.model";
  std::error_code ec;
  fs::create_directories(r.dir, ec);
  const int lock = ::open((r.dir + "/.lock").c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (lock < 0) return Internal("cannot open the fixture lock in " + r.dir);
  flock(lock, LOCK_EX);
  const std::string stamp = ReadStamp(twin.dir + "/stamp");
  Status st = Status::Ok();
  if (stamp.empty() || ReadStamp(r.dir + "/stamp") != stamp || !fs::exists(r.gate_model, ec) ||
      !fs::exists(r.autoencoder_model, ec)) {
    for (const auto& p : {r.dir + "/stamp", r.gate_model, r.autoencoder_model}) fs::remove(p, ec);
    st = TrainReal(r);
    if (st.ok()) std::ofstream(r.dir + "/stamp") << stamp;
  }
  flock(lock, LOCK_UN);
  ::close(lock);
  if (!st.ok()) return st;
  return r;
}

StatusOr<std::unique_ptr<client::Stack>> Start(const RealFixture& r, const std::string& autoencoder_model,
                                               const std::string& name, std::vector<std::string> llm_args,
                                               std::vector<std::string> orchestrator_args = {}) {
  Fixture f = r.twin;
  f.gate_model = r.gate_model;
  f.autoencoder_model = autoencoder_model;
  StackSpec spec;
  spec.orchestrator_args = std::move(orchestrator_args);
  spec.llm_args = std::move(llm_args);
  spec.llm_args.insert(spec.llm_args.end(), {"--cache-l2", "none"});
  return StartStack(f, TestDir(name), spec);
}

std::vector<std::string> ReplayArgs() { return {"--backend", "replay", "--replay", T5Results()}; }
std::vector<std::string> SimArgs() { return {"--backend", "sim", "--sim-preset", "flan-t5-xxl"}; }

// The 100 real test scenes (those with flan-t5 answers), no explanations.
std::vector<AssessRequest> RealTestScenes() {
  auto file = client::ReadSceneFile(RealScenes());
  auto ids = client::ReadSceneIds(T5Results());
  if (!file.ok() || !ids.ok()) return {};
  const std::unordered_set<std::string> keep(ids->begin(), ids->end());
  std::vector<AssessRequest> out;
  for (auto& r : file->requests) {
    if (keep.count(r.scene().scene_id())) out.push_back(std::move(r));
  }
  return out;
}

bool IsCircle(const AssessRequest& r) { return r.scene().features(core::kUsingCircleIndex) >= 0.5; }

std::vector<AssessResponse> AssessAll(grace::v1::OrchestratorService::Stub& stub,
                                      const std::vector<AssessRequest>& requests) {
  grace::v1::AssessBatchRequest req;
  for (const auto& r : requests) *req.add_requests() = r;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  grace::v1::AssessBatchResponse resp;
  const grpc::Status st = stub.AssessBatch(&ctx, req, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  return {resp.responses().begin(), resp.responses().end()};
}

// Scenes the gate calls uncertain, circle and arrow ones first.
std::vector<AssessRequest> Uncertain(const std::vector<AssessRequest>& scenes,
                                     const std::vector<AssessResponse>& answers, size_t max) {
  std::vector<AssessRequest> circle, arrow;
  for (size_t i = 0; i < scenes.size() && i < answers.size(); ++i) {
    if (answers[i].route() != grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION) continue;
    (IsCircle(scenes[i]) ? circle : arrow).push_back(scenes[i]);
  }
  std::vector<AssessRequest> out;
  for (size_t i = 0; out.size() < max && (i < circle.size() || i < arrow.size()); ++i) {
    if (i < circle.size()) out.push_back(circle[i]);
    if (i < arrow.size() && out.size() < max) out.push_back(arrow[i]);
  }
  return out;
}

std::vector<int> ActionsOf(const google::protobuf::RepeatedPtrField<grace::v1::ActionScore>& scores) {
  std::vector<int> out;
  for (const auto& s : scores) out.push_back(s.action());
  return out;
}

std::vector<int> SceneActionNumbers(const AssessRequest& r, core::DatasetKind kind) {
  std::vector<int> out;
  for (core::Action a : core::SceneActions(kind, IsCircle(r))) out.push_back(static_cast<int>(a));
  return out;
}

TEST(MannersDbRoutes, TheAutoencoderIsTrainedForTheEightMannersDbSlots) {
  GRACE_REQUIRE_REAL_DATA();
  GRACE_REQUIRE_STACK(f);
  auto r = RealFixtureFor(f);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  auto ae = client::ReadArtifactInfo(r->autoencoder_model);
  ASSERT_TRUE(ae.ok()) << ae.status().ToString();
  EXPECT_EQ(ae->kind, core::DatasetKind::kMannersDb);
  EXPECT_TRUE(ae->synthetic) << "the 8-slot autoencoder is twin-trained and must say so";
  EXPECT_NE(ae->trained_on.find("manners-db-view"), std::string::npos) << ae->trained_on;
  auto gate = client::ReadArtifactInfo(r->gate_model);
  ASSERT_TRUE(gate.ok()) << gate.status().ToString();
  EXPECT_EQ(gate->kind, core::DatasetKind::kMannersDb);
  EXPECT_FALSE(gate->synthetic) << "the gate is trained on the real scenes";
  // The shared fixture's autoencoder (twin, 9 slots) is the other kind: a
  // stack serving real data refuses it when named, retrains it when default.
  client::TrainPlan plan;
  plan.grace_binary = GraceBinary();
  plan.work_dir = r->dir;
  auto data = client::ChooseData(RealDir(), r->dir, GraceBinary());
  ASSERT_TRUE(data.ok());
  plan.data = *data;
  plan.replace_mismatched = false;
  const Status refused = client::EnsureAutoencoderArtifact(plan, f.autoencoder_model);
  EXPECT_EQ(refused.code(), StatusCode::kFailedPrecondition) << refused.ToString();
  EXPECT_NE(refused.message().find("MANNERS-DB+ (9 actions)"), std::string::npos) << refused.message();
  EXPECT_NE(refused.message().find("MANNERS-DB (8 actions)"), std::string::npos) << refused.message();
}

// --ask-rate R sets the p_uncertain threshold from the gate artifact's
// out-of-fold distribution (the artifact is trained on all 750 real scenes).
// On the 100 real test scenes the share that asks is within 0.10 of R: the
// binomial std of a share of 100 scenes is 0.04 (R 0.2) and 0.05 (R 0.6),
// so 0.10 is about two of them, and the test scenes' probabilities are
// in-sample for the served model while the threshold comes from
// out-of-fold ones (measured shares are in the README).
TEST(MannersDbRoutes, AskRateSetsTheShareOfRealTestScenesThatAsk) {
  GRACE_REQUIRE_REAL_DATA();
  GRACE_REQUIRE_STACK(f);
  auto r = RealFixtureFor(f);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const std::vector<AssessRequest> scenes = RealTestScenes();
  ASSERT_EQ(scenes.size(), 100u);
  for (double rate : {0.2, 0.6}) {
    SCOPED_TRACE("--ask-rate " + std::to_string(rate));
    auto stack = Start(*r, r->autoencoder_model, "mannersdb-ask-rate-" + std::to_string(static_cast<int>(rate * 10)),
                       ReplayArgs(), {"--ask-rate", std::to_string(rate)});
    ASSERT_TRUE(stack.ok()) << stack.status().ToString();
    auto stub = OrchestratorStub((*stack)->orchestrator().address());
    // The orchestrator learns the gate model's threshold from GetModelInfo
    // (asynchronously, at start and on the first scenes of a new model).
    std::string metrics;
    for (int i = 0; i < 100 && metrics.find("grace_ask_threshold{") == std::string::npos; ++i) {
      AssessAll(*stub, {scenes.front()});
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      metrics = Metrics((*stack)->orchestrator());
    }
    ASSERT_NE(metrics.find("grace_ask_threshold{"), std::string::npos) << "the threshold was never learned";
    const std::vector<AssessResponse> answers = AssessAll(*stub, scenes);
    ASSERT_EQ(answers.size(), scenes.size());
    int asking = 0;
    for (const auto& a : answers) {
      ASSERT_FALSE(a.has_error() && a.error().code() != 0) << a.scene_id() << ": " << a.error().message();
      asking += a.route() == grace::v1::ROUTE_UNCERTAIN_NEEDS_EXPLANATION ? 1 : 0;
    }
    std::cout << "--ask-rate " << rate << ": " << asking << " of 100 real test scenes ask\n";
    EXPECT_NEAR(asking / 100.0, rate, 0.10);
  }
}

TEST(MannersDbRoutes, RealSceneWithFreeTextExplanationIsCorrected) {
  GRACE_REQUIRE_REAL_DATA();
  GRACE_REQUIRE_STACK(f);
  auto r = RealFixtureFor(f);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  auto stack = Start(*r, r->autoencoder_model, "mannersdb-replay", ReplayArgs());
  ASSERT_TRUE(stack.ok()) << stack.status().ToString();
  auto stub = OrchestratorStub((*stack)->orchestrator().address());

  const std::vector<AssessRequest> scenes = RealTestScenes();
  ASSERT_EQ(scenes.size(), 100u) << "the flan-t5 result file should cover 100 real scenes";
  const std::vector<AssessResponse> plain = AssessAll(*stub, scenes);
  ASSERT_EQ(plain.size(), scenes.size());
  std::map<std::string, AssessResponse> before;
  std::set<int> routes;
  for (const auto& a : plain) {
    ASSERT_FALSE(a.has_error() && a.error().code() != 0) << a.scene_id() << ": " << a.error().message();
    routes.insert(a.route());
    before[a.scene_id()] = a;
  }
  ASSERT_TRUE(routes.count(grace::v1::ROUTE_CERTAIN)) << "no real test scene was routed CERTAIN";
  const std::vector<AssessRequest> uncertain = Uncertain(scenes, plain, 4);
  ASSERT_FALSE(uncertain.empty()) << "no real test scene was routed UNCERTAIN_NEEDS_EXPLANATION";

  for (AssessRequest req : uncertain) {
    SCOPED_TRACE(req.scene().scene_id() + (IsCircle(req) ? " (circle)" : " (arrow)"));
    req.mutable_explanation()->set_text("The robot is too close to the people.");
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    AssessResponse a;
    const grpc::Status st = stub->Assess(&ctx, req, &a);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(a.route(), grace::v1::ROUTE_UNCERTAIN_CORRECTED);
    // The scene's own 8 actions, slot 8 being cleaning (circle) or starting
    // a conversation (arrow), each corrected.
    const std::vector<int> actions = SceneActionNumbers(req, core::DatasetKind::kMannersDb);
    EXPECT_EQ(ActionsOf(a.corrected_scores()), actions);
    EXPECT_EQ(ActionsOf(a.final_scores()), actions);
    // The LLM scores are the replayed flan-t5 ones, as without explanation.
    const AssessResponse& b = before[req.scene().scene_id()];
    ASSERT_EQ(a.llm_scores_size(), b.llm_scores_size());
    bool changed = false;
    for (int i = 0; i < a.llm_scores_size(); ++i) {
      EXPECT_DOUBLE_EQ(a.llm_scores(i).score(), b.llm_scores(i).score());
      EXPECT_DOUBLE_EQ(a.final_scores(i).score(), a.corrected_scores(i).score());
      EXPECT_GE(a.corrected_scores(i).score(), 1.0);
      EXPECT_LE(a.corrected_scores(i).score(), 5.0);
      changed = changed || std::abs(a.corrected_scores(i).score() - a.llm_scores(i).score()) > 1e-6;
    }
    EXPECT_TRUE(changed) << "the corrected scores equal the LLM scores";
    EXPECT_FALSE(a.provisional());
    EXPECT_FALSE(a.autoencoder_model_id().empty());
    bool close = false;
    for (const auto& u : a.explanation_used()) {
      if (u.category() == grace::v1::EXPLANATION_CATEGORY_ROBOT_PROXIMITY) close = u.value() < 0.5;
    }
    EXPECT_TRUE(close) << "the llm service did not label the text robot_proximity = close";
  }

  // One batch with all three routes: the explained scenes corrected, the
  // others as before.
  std::vector<AssessRequest> mixed = scenes;
  std::set<std::string> explained;
  for (const auto& u : uncertain) explained.insert(u.scene().scene_id());
  for (auto& m : mixed) {
    if (explained.count(m.scene().scene_id())) m.mutable_explanation()->set_text("The robot is too close to the people.");
  }
  const std::vector<AssessResponse> after = AssessAll(*stub, mixed);
  ASSERT_EQ(after.size(), mixed.size());
  std::map<int, int> count;
  for (const auto& a : after) {
    ++count[a.route()];
    const grace::v1::Route expected = explained.count(a.scene_id()) ? grace::v1::ROUTE_UNCERTAIN_CORRECTED
                                                                    : before[a.scene_id()].route();
    EXPECT_EQ(a.route(), expected) << a.scene_id();
  }
  EXPECT_EQ(count[grace::v1::ROUTE_UNCERTAIN_CORRECTED], static_cast<int>(uncertain.size()));
  EXPECT_GT(count[grace::v1::ROUTE_CERTAIN], 0);
  const std::string metrics = Metrics((*stack)->orchestrator());
  EXPECT_NE(metrics.find("grace_route_total{route=\"ROUTE_UNCERTAIN_CORRECTED\"}"), std::string::npos);
}

// Real (8-action) and twin (9-action) uncertain scenes with explanations in
// one batch, against an autoencoder of one kind: the fitting scenes are
// corrected, the others fail alone with FAILED_PRECONDITION naming the kinds.
void ExpectMismatchFailsAlone(const RealFixture& r, const std::string& autoencoder_model, core::DatasetKind ae_kind) {
  auto stack = Start(r, autoencoder_model, ae_kind == core::DatasetKind::kMannersDb ? "mismatch-8" : "mismatch-9", SimArgs());
  ASSERT_TRUE(stack.ok()) << stack.status().ToString();
  auto stub = OrchestratorStub((*stack)->orchestrator().address());
  std::vector<AssessRequest> real = RealTestScenes();
  std::vector<AssessRequest> twin = FixtureScenes(r.twin, 200);
  const auto real_uncertain = Uncertain(real, AssessAll(*stub, real), 3);
  const auto twin_uncertain = Uncertain(twin, AssessAll(*stub, twin), 3);
  ASSERT_FALSE(real_uncertain.empty());
  ASSERT_FALSE(twin_uncertain.empty());
  std::vector<AssessRequest> mixed;
  std::map<std::string, core::DatasetKind> kind_of;
  for (size_t i = 0; i < std::max(real_uncertain.size(), twin_uncertain.size()); ++i) {
    if (i < real_uncertain.size()) {
      mixed.push_back(real_uncertain[i]);
      kind_of[real_uncertain[i].scene().scene_id()] = core::DatasetKind::kMannersDb;
    }
    if (i < twin_uncertain.size()) {
      mixed.push_back(twin_uncertain[i]);
      kind_of[twin_uncertain[i].scene().scene_id()] = core::DatasetKind::kMannersDbPlus;
    }
  }
  for (auto& m : mixed) m.mutable_explanation()->set_text("The robot is too close to the people.");
  const auto answers = AssessAll(*stub, mixed);
  ASSERT_EQ(answers.size(), mixed.size());
  const std::string other = ae_kind == core::DatasetKind::kMannersDb ? "manners-db-plus" : "manners-db";
  for (size_t i = 0; i < answers.size(); ++i) {
    const auto& a = answers[i];
    SCOPED_TRACE(mixed[i].scene().scene_id());
    if (kind_of[mixed[i].scene().scene_id()] == ae_kind) {
      EXPECT_FALSE(a.has_error() && a.error().code() != 0) << a.error().message();
      EXPECT_EQ(a.route(), grace::v1::ROUTE_UNCERTAIN_CORRECTED);
      EXPECT_EQ(ActionsOf(a.corrected_scores()), SceneActionNumbers(mixed[i], ae_kind));
    } else {
      ASSERT_TRUE(a.has_error());
      EXPECT_EQ(a.error().code(), static_cast<int>(grpc::StatusCode::FAILED_PRECONDITION)) << a.error().message();
      EXPECT_NE(a.error().message().find("actions of a " + other + " scene"), std::string::npos) << a.error().message();
      EXPECT_NE(a.error().message().find("serves " + std::string(core::DatasetKindName(ae_kind)) + " scenes"),
                std::string::npos)
          << a.error().message();
    }
  }
  // Unary: the call itself fails with FAILED_PRECONDITION.
  for (const auto& m : mixed) {
    if (kind_of[m.scene().scene_id()] == ae_kind) continue;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    AssessResponse a;
    const grpc::Status st = stub->Assess(&ctx, m, &a);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << st.error_message();
    break;
  }
}

TEST(MannersDbRoutes, TwinSceneAgainstTheEightSlotAutoencoderIsFailedPrecondition) {
  GRACE_REQUIRE_REAL_DATA();
  GRACE_REQUIRE_STACK(f);
  auto r = RealFixtureFor(f);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectMismatchFailsAlone(*r, r->autoencoder_model, core::DatasetKind::kMannersDb);
}

TEST(MannersDbRoutes, RealSceneAgainstTheNineSlotAutoencoderIsFailedPrecondition) {
  GRACE_REQUIRE_REAL_DATA();
  GRACE_REQUIRE_STACK(f);
  auto r = RealFixtureFor(f);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ExpectMismatchFailsAlone(*r, f.autoencoder_model, core::DatasetKind::kMannersDbPlus);
}

}  // namespace
}  // namespace grace::itest
