// grace-gate over real gRPC on loopback: Classify agrees with the artifact
// loaded directly, labels follow the threshold, validation names scenes[i]
// and the field, MANNERS-DB+ gates need the robot, health waits for the
// model, hot reload swaps the model id without a failed call, the binary
// exits 2 on a bad artifact.
#include "services/gate/gate_service.h"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <set>
#include <thread>

#include <sys/wait.h>

#include <gtest/gtest.h>

#include "common/rpc/health.h"
#include "common/rpc/server.h"
#include "tests/services/gate/tiny_gate.h"

namespace grace::services::gate {
namespace {

using namespace std::chrono_literals;

class GateServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("grace-gate-test");
    path_ = dir_ + "/gate.json";
    model_id_ = testing::WriteTinyGate(path_, core::DatasetKind::kMannersDb, 1);
    server_ = std::make_unique<rpc::Server>("gate", testing::LoopbackOptions());
    service_ = std::make_unique<GateService>(path_, &server_->metrics());
    server_->AddService(service_.get());
    ASSERT_TRUE(server_->Start().ok());
    channel_ = grpc::CreateChannel("127.0.0.1:" + std::to_string(server_->grpc_port()),
                                   grpc::InsecureChannelCredentials());
    stub_ = grace::v1::GateService::NewStub(channel_);
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  void LoadAndServe() {
    ASSERT_TRUE(service_->Load().ok());
    server_->SetServing(true);
  }
  grpc::Status Classify(const grace::v1::ClassifyRequest& req, grace::v1::ClassifyResponse* resp) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 5s);
    return stub_->Classify(&ctx, req, resp);
  }

  std::string dir_, path_, model_id_;
  std::unique_ptr<rpc::Server> server_;
  std::unique_ptr<GateService> service_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<grace::v1::GateService::Stub> stub_;
};

TEST_F(GateServiceTest, NotServingUntilTheModelIsLoaded) {
  EXPECT_EQ(rpc::CheckHealth(channel_, "", 2s).value(), rpc::HealthState::kNotServing);
  grace::v1::ClassifyRequest req;
  *req.add_scenes() = testing::MakeScene("a");
  grace::v1::ClassifyResponse resp;
  EXPECT_EQ(Classify(req, &resp).error_code(), grpc::StatusCode::UNAVAILABLE);
  LoadAndServe();
  EXPECT_EQ(rpc::CheckHealth(channel_, "", 2s).value(), rpc::HealthState::kServing);
  EXPECT_TRUE(Classify(req, &resp).ok());
}

TEST_F(GateServiceTest, ClassifyAgreesWithTheArtifact) {
  LoadAndServe();
  grace::v1::ClassifyRequest req;
  for (int i = 0; i < 12; ++i) {
    auto scene = testing::MakeScene("q" + std::to_string(i), 1 + i % 8, 0.3 + 0.25 * i, i % 3 != 0);
    if (i == 5) scene.set_robot(grace::v1::ROBOT_NAO);  // ignored by a MANNERS-DB gate
    *req.add_scenes() = scene;
  }
  // features_by_name is accepted too.
  auto* named = req.add_scenes();
  named->set_scene_id("named");
  const auto plain = testing::MakeScene("x", 7, 0.5);
  for (int c = 0; c < core::kSceneFeatureCount; ++c) {
    (*named->mutable_features_by_name())[std::string(core::SceneFeatures()[c].key)] = plain.features(c);
  }
  grace::v1::ClassifyResponse resp;
  ASSERT_TRUE(Classify(req, &resp).ok());
  EXPECT_EQ(resp.model_id(), model_id_);
  ASSERT_EQ(resp.results_size(), 13);

  auto model = ml::GatePredictor::Load(path_);
  ASSERT_TRUE(model.ok());
  Eigen::MatrixXd x(13, core::kSceneFeatureCount);
  for (int i = 0; i < 13; ++i) {
    const auto& s = i < 12 ? req.scenes(i) : plain;
    for (int c = 0; c < core::kSceneFeatureCount; ++c) x(i, c) = s.features(c);
  }
  const auto p = (*model)->PredictUncertainProbability(x);
  // p_uncertain is calibrated; the label is the family's rule on the raw
  // probability (GatePredictor::PredictUncertain), which calibration does not move.
  const auto uncertain = (*model)->PredictUncertain(x);
  std::set<int> labels;
  for (int i = 0; i < 13; ++i) {
    const auto& r = resp.results(i);
    EXPECT_EQ(r.scene_id(), i < 12 ? req.scenes(i).scene_id() : "named");
    EXPECT_DOUBLE_EQ(r.p_uncertain(), p[i]);
    EXPECT_EQ(r.label(), uncertain[i] ? grace::v1::CERTAINTY_UNCERTAIN : grace::v1::CERTAINTY_CERTAIN);
    labels.insert(r.label());
  }
  EXPECT_EQ(labels.size(), 2u) << "the tiny gate should tell crowded close scenes from empty ones";
}

TEST_F(GateServiceTest, BadScenesAreInvalidArgumentNamingTheField) {
  LoadAndServe();
  struct Case {
    std::function<void(grace::v1::Scene*)> edit;
    std::string field;
  };
  const std::vector<Case> cases = {
      {[](auto* s) { s->mutable_features()->RemoveLast(); }, "scenes[2].features"},
      {[](auto* s) { s->set_features(4, std::nan("")); }, "scenes[2].features"},
      {[](auto* s) { s->set_features(2, -3); }, "scenes[2].features"},
      {[](auto* s) { s->set_features(0, 0.5); }, "scenes[2].features"},
      {[](auto* s) { s->set_robot(static_cast<grace::v1::Robot>(9)); }, "scenes[2].robot is 9"},
      {[](auto* s) { s->clear_features(); }, "scenes[2].features is empty"},
      {[](auto* s) { (*s->mutable_features_by_name())["number_of_people"] = 1; }, "scenes[2]: give either"},
  };
  for (const Case& c : cases) {
    grace::v1::ClassifyRequest req;
    for (int i = 0; i < 4; ++i) *req.add_scenes() = testing::MakeScene("s" + std::to_string(i));
    c.edit(req.mutable_scenes(2));
    grace::v1::ClassifyResponse resp;
    const grpc::Status s = Classify(req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.field;
    EXPECT_NE(s.error_message().find(c.field), std::string::npos) << c.field << " vs " << s.error_message();
  }
}

TEST_F(GateServiceTest, MannersDbPlusGateNeedsTheRobot) {
  const std::string plus_path = dir_ + "/plus.json";
  testing::WriteTinyGate(plus_path, core::DatasetKind::kMannersDbPlus, 1);
  GateService plus(plus_path, nullptr);
  ASSERT_TRUE(plus.Load().ok());
  grace::v1::ClassifyRequest req;
  *req.add_scenes() = testing::MakeScene("a", 2, 1.0, true, grace::v1::ROBOT_PEPPER);
  *req.add_scenes() = testing::MakeScene("b", 2, 1.0, true, grace::v1::ROBOT_PR2);
  grace::v1::ClassifyResponse resp;
  ASSERT_TRUE(ClassifyScenes(*plus.current()->model, req, &resp).ok());
  ASSERT_EQ(resp.results_size(), 2);
  req.mutable_scenes(1)->set_robot(grace::v1::ROBOT_UNSPECIFIED);
  const Status s = ClassifyScenes(*plus.current()->model, req, &resp);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("scenes[1].robot is ROBOT_UNSPECIFIED"), std::string::npos) << s.message();
}

TEST_F(GateServiceTest, HotReloadSwapsTheModelWithoutAFailedCall) {
  LoadAndServe();
  std::atomic<bool> stop{false};
  std::atomic<int> calls{0}, failures{0};
  std::set<std::string> ids;
  std::mutex ids_mu;
  std::thread client([&] {
    grace::v1::ClassifyRequest req;
    for (int i = 0; i < 8; ++i) *req.add_scenes() = testing::MakeScene("s" + std::to_string(i), 1 + i);
    while (!stop) {
      grace::v1::ClassifyResponse resp;
      if (!Classify(req, &resp).ok()) ++failures;
      ++calls;
      std::lock_guard<std::mutex> lock(ids_mu);
      ids.insert(resp.model_id());
    }
  });
  while (calls < 20) std::this_thread::sleep_for(1ms);
  const std::string second = testing::WriteTinyGate(path_, core::DatasetKind::kMannersDb, 2);
  ASSERT_NE(second, model_id_);
  ASSERT_TRUE(service_->Load().ok());
  int mark = calls;
  while (calls < mark + 20) std::this_thread::sleep_for(1ms);
  { std::ofstream(path_) << "not a gate"; }
  EXPECT_FALSE(service_->Load().ok());
  mark = calls;
  while (calls < mark + 20) std::this_thread::sleep_for(1ms);
  stop = true;
  client.join();
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(ids, (std::set<std::string>{model_id_, second}));

  grpc::ClientContext ctx;
  grace::v1::ModelInfo info;
  ASSERT_TRUE(stub_->GetModelInfo(&ctx, {}, &info).ok());
  EXPECT_EQ(info.service(), "gate");
  EXPECT_EQ(info.model_id(), second);
  EXPECT_EQ(info.details().at("family"), "lr");
  const std::string metrics =
      testing::HttpGet("http://127.0.0.1:" + std::to_string(server_->metrics_port()) + "/metrics");
  EXPECT_NE(metrics.find("grace_model_reload_total{result=\"error\",service=\"gate\"} 1"), std::string::npos)
      << metrics;
  EXPECT_NE(metrics.find("grace_model_info{model=\"" + second + "\",service=\"gate\"} 1"), std::string::npos);
}

TEST(GateBinary, BadArtifactExitsWithCode2) {
  const std::string binary = std::string(GRACE_BINARY_DIR) + "/services/gate/grace-gate";
  if (!std::filesystem::exists(binary)) GTEST_SKIP() << binary << " not built";
  const std::string dir = testing::TempDir("grace-gate-bin");
  for (const std::string content : {"", "{\"artifact_type\": \"grace.autoencoder\"}"}) {
    { std::ofstream(dir + "/bad.json") << content; }
    const std::string cmd = binary + " --model " + dir +
                            "/bad.json --listen 127.0.0.1:0 --metrics-listen 127.0.0.1:0 2>" + dir + "/err.txt";
    const int rc = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(rc));
    EXPECT_EQ(WEXITSTATUS(rc), 2);
    std::ifstream err(dir + "/err.txt");
    const std::string text((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("bad.json"), std::string::npos) << text;
  }
  const int rc = std::system((binary + " --model " + dir + "/missing.json --listen 127.0.0.1:0 "
                              "--metrics-listen 127.0.0.1:0 2>/dev/null").c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace grace::services::gate
