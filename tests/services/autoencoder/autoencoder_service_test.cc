// grace-autoencoder over real gRPC on loopback: Correct / Explain agree with the model
// called directly, validation names the field, health waits for the model,
// hot reload swaps the model id without a failed call, a bad artifact keeps
// the old model, and the binary exits 2 on a bad artifact.
#include "services/autoencoder/autoencoder_service.h"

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

#include "common/rpc/channel.h"
#include "common/rpc/health.h"
#include "common/rpc/server.h"
#include "tests/services/autoencoder/tiny_ae.h"
#include "tests/services/common/loopback.h"

namespace grace::services::autoencoder {
namespace {

using namespace std::chrono_literals;
using grace::v1::ActionScore;

constexpr grace::v1::Action kDbActions[8] = {
    grace::v1::ACTION_VACUUM_CLEANING,  grace::v1::ACTION_MOPPING_THE_FLOOR, grace::v1::ACTION_CARRY_WARM_FOOD,
    grace::v1::ACTION_CARRY_COLD_FOOD,  grace::v1::ACTION_CARRY_DRINKS,      grace::v1::ACTION_CARRY_SMALL_OBJECTS,
    grace::v1::ACTION_CARRY_BIG_OBJECTS, grace::v1::ACTION_CLEANING};

// Scores for the 8 MANNERS-DB slots, listed in reverse order to show the
// service maps actions to slots rather than relying on order.
void AddScores(google::protobuf::RepeatedPtrField<ActionScore>* out, double base, bool arrow = false) {
  for (int s = 7; s >= 0; --s) {
    auto* a = out->Add();
    a->set_action(s == 7 && arrow ? grace::v1::ACTION_STARTING_CONVERSATION : kDbActions[s]);
    a->set_score(1.0 + std::fmod(base + s * 0.7, 4.0));
  }
}

class AeServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::TempDir("grace-autoencoder-test");
    path_ = dir_ + "/ae.json";
    testing::WriteTinyAe(path_, "ae-one", 1);
    server_ = std::make_unique<rpc::Server>("autoencoder", testing::LoopbackOptions());
    service_ = std::make_unique<AutoencoderService>(path_, &server_->metrics());
    server_->AddService(service_.get());
    ASSERT_TRUE(server_->Start().ok());
    target_ = "127.0.0.1:" + std::to_string(server_->grpc_port());
    channel_ = grpc::CreateChannel(target_, grpc::InsecureChannelCredentials());
    stub_ = grace::v1::AutoencoderService::NewStub(channel_);
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  void LoadAndServe() {
    ASSERT_TRUE(service_->Load().ok());
    server_->SetServing(true);
  }
  grpc::Status Correct(const grace::v1::CorrectRequest& req, grace::v1::CorrectResponse* resp) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 5s);
    return stub_->Correct(&ctx, req, resp);
  }
  grpc::Status Explain(const grace::v1::ExplainRequest& req, grace::v1::ExplainResponse* resp) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 5s);
    return stub_->Explain(&ctx, req, resp);
  }

  std::string dir_, path_, target_;
  std::unique_ptr<rpc::Server> server_;
  std::unique_ptr<AutoencoderService> service_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<grace::v1::AutoencoderService::Stub> stub_;
};

TEST_F(AeServiceTest, NotServingAndUnavailableUntilTheModelIsLoaded) {
  EXPECT_EQ(rpc::CheckHealth(channel_, "", 2s).value(), rpc::HealthState::kNotServing);
  grace::v1::CorrectRequest req;
  AddScores(req.add_items()->mutable_llm_scores(), 1.0);
  grace::v1::CorrectResponse resp;
  EXPECT_EQ(Correct(req, &resp).error_code(), grpc::StatusCode::UNAVAILABLE);
  LoadAndServe();
  EXPECT_EQ(rpc::CheckHealth(channel_, "", 2s).value(), rpc::HealthState::kServing);
  EXPECT_TRUE(Correct(req, &resp).ok());
}

TEST_F(AeServiceTest, CorrectMatchesTheModelInSlotOrder) {
  LoadAndServe();
  grace::v1::CorrectRequest req;
  for (int i = 0; i < 3; ++i) {
    auto* item = req.add_items();
    AddScores(item->mutable_llm_scores(), 0.9 * i, /*arrow=*/i == 1);
    auto* label = item->mutable_explanation()->add_labels();
    label->set_category(grace::v1::EXPLANATION_CATEGORY_ROBOT_PROXIMITY);
    label->set_pole(grace::v1::POLE_NEGATIVE);
  }
  grace::v1::CorrectResponse resp;
  ASSERT_TRUE(Correct(req, &resp).ok());
  EXPECT_EQ(resp.model_id(), "ae-one");
  ASSERT_EQ(resp.items_size(), 3);

  const auto loaded = service_->current();
  const auto& model = loaded->model;
  Eigen::MatrixXf s(3, 8), e = Eigen::MatrixXf::Constant(3, 7, 0.5f);
  for (int i = 0; i < 3; ++i) {
    for (int slot = 0; slot < 8; ++slot) s(i, slot) = 1.0f + std::fmod(0.9f * i + slot * 0.7f, 4.0f);
    e(i, 5) = 0.0f;  // robot_proximity, close
  }
  const auto expected = model->Correct(s, e);
  for (int i = 0; i < 3; ++i) {
    const auto& out = resp.items(i);
    ASSERT_EQ(out.corrected_scores_size(), 8);
    for (int slot = 0; slot < 8; ++slot) {
      const auto want = slot == 7 && i == 1 ? grace::v1::ACTION_STARTING_CONVERSATION : kDbActions[slot];
      EXPECT_EQ(out.corrected_scores(slot).action(), want);
      EXPECT_NEAR(out.corrected_scores(slot).score(), expected.scores(i, slot), 1e-5);
      EXPECT_GE(out.corrected_scores(slot).score(), 1.0);
      EXPECT_LE(out.corrected_scores(slot).score(), 5.0);
    }
    ASSERT_EQ(out.reconstructed_explanation_size(), 7);
    for (int c = 0; c < 7; ++c) {
      const auto& l = out.reconstructed_explanation(c);
      EXPECT_EQ(l.category(), c + 1);
      EXPECT_NEAR(l.value(), expected.explanations(i, c), 1e-5);
      EXPECT_NEAR(l.probability(), std::max(l.value(), 1 - l.value()), 1e-9);
      EXPECT_EQ(l.pole(), l.value() > 0.5 ? grace::v1::POLE_POSITIVE : grace::v1::POLE_NEGATIVE);
    }
  }
}

TEST_F(AeServiceTest, ExplainGivesMostLikelyFirstAndMatchesTheModel) {
  LoadAndServe();
  grace::v1::ExplainRequest req;
  AddScores(req.add_items()->mutable_human_scores(), 0.3);
  AddScores(req.add_items()->mutable_human_scores(), 2.1);
  grace::v1::ExplainResponse resp;
  ASSERT_TRUE(Explain(req, &resp).ok());
  ASSERT_EQ(resp.items_size(), 2);
  const auto loaded = service_->current();
  const auto& model = loaded->model;
  Eigen::MatrixXf s(2, 8);
  for (int slot = 0; slot < 8; ++slot) {
    s(0, slot) = 1.0f + std::fmod(0.3f + slot * 0.7f, 4.0f);
    s(1, slot) = 1.0f + std::fmod(2.1f + slot * 0.7f, 4.0f);
  }
  const auto expected = model->Explain(s);
  for (int i = 0; i < 2; ++i) {
    const auto& out = resp.items(i);
    ASSERT_EQ(out.explanations_size(), 7);
    for (int k = 0; k < 7; ++k) {
      const auto& l = out.explanations(k);
      EXPECT_NEAR(l.value(), expected.explanations(i, l.category() - 1), 1e-5);
      EXPECT_NEAR(l.probability(), std::max(l.value(), 1 - l.value()), 1e-9);
      if (k > 0) {
        EXPECT_GE(out.explanations(k - 1).probability(), l.probability());
      }
    }
    ASSERT_EQ(out.reconstructed_scores_size(), 8);
    EXPECT_NEAR(out.reconstructed_scores(3).score(), expected.scores(i, 3), 1e-5);
  }
}

TEST_F(AeServiceTest, WhatifRanksTheOpenCategoriesAndMatchesTheModel) {
  LoadAndServe();
  grace::v1::WhatifRequest req;
  AddScores(req.add_items()->mutable_llm_scores(), 0.4);
  auto* known = req.add_items();
  AddScores(known->mutable_llm_scores(), 1.7);
  auto* label = known->mutable_explanation()->add_labels();
  label->set_category(grace::v1::EXPLANATION_CATEGORY_CROWD);
  label->set_pole(grace::v1::POLE_NEGATIVE);
  grace::v1::WhatifResponse resp;
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 5s);
    const grpc::Status st = stub_->Whatif(&ctx, req, &resp);
    ASSERT_TRUE(st.ok()) << st.error_message();
  }
  EXPECT_EQ(resp.model_id(), "ae-one");
  ASSERT_EQ(resp.items_size(), 2);
  EXPECT_EQ(resp.items(0).questions_size(), 7);
  ASSERT_EQ(resp.items(1).questions_size(), 6);  // crowd is answered
  const auto loaded = service_->current();
  const auto& model = loaded->model;
  for (int i = 0; i < 2; ++i) {
    const auto& item = resp.items(i);
    ASSERT_EQ(item.current_scores_size(), 8);
    for (int q = 0; q < item.questions_size(); ++q) {
      const auto& question = item.questions(q);
      EXPECT_NE(question.category(), i == 1 ? grace::v1::EXPLANATION_CATEGORY_CROWD : grace::v1::EXPLANATION_CATEGORY_UNSPECIFIED);
      EXPECT_FALSE(question.text().empty());
      if (q > 0) EXPECT_LE(question.expected_change(), item.questions(q - 1).expected_change());
      ASSERT_EQ(question.answers_size(), 2);
      // Each answer's scores are the correction with that answer given.
      const auto& yes = question.answers(0);
      Eigen::MatrixXf s(1, 8), e = Eigen::MatrixXf::Constant(1, 7, 0.5f);
      for (int slot = 0; slot < 8; ++slot) s(0, slot) = 1.0f + std::fmod((i == 0 ? 0.4f : 1.7f) + slot * 0.7f, 4.0f);
      if (i == 1) e(0, 6) = 0.0f;
      e(0, question.category() - 1) = yes.pole() == grace::v1::POLE_POSITIVE ? 1.0f : 0.0f;
      const auto expected = model->Correct(s, e);
      ASSERT_EQ(yes.scores_size(), 8);
      for (int a = 0; a < 8; ++a) {
        // slot order, as Correct answers (the request listed them reversed)
        EXPECT_NEAR(yes.scores(a).score(), expected.scores(0, a), 1e-4);
      }
      EXPECT_GT(yes.probability(), 0.0);
      EXPECT_LT(yes.probability(), 1.0);
    }
  }
  // Free text is refused as in Correct.
  grace::v1::WhatifRequest text;
  auto* t = text.add_items();
  AddScores(t->mutable_llm_scores(), 1.0);
  t->mutable_explanation()->set_text("too close");
  grpc::ClientContext ctx;
  const grpc::Status st = stub_->Whatif(&ctx, text, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("items[0].explanation"), std::string::npos) << st.error_message();
}

// Whatif runs up to 14 forward passes per item: it is bounded by
// --max-batch-items like Correct and Explain.
TEST_F(AeServiceTest, WhatifBeyondMaxBatchItemsIsRefusedNamingTheFlag) {
  LoadAndServe();
  service_->SetLimits({.inflight = nullptr, .max_batch_items = 2});
  grace::v1::WhatifRequest req;
  for (int i = 0; i < 3; ++i) AddScores(req.add_items()->mutable_llm_scores(), 0.3 * i);
  grace::v1::WhatifResponse resp;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 5s);
  const grpc::Status st = stub_->Whatif(&ctx, req, &resp);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("items has 3 items; at most 2"), std::string::npos) << st.error_message();
  EXPECT_NE(st.error_message().find("--max-batch-items"), std::string::npos) << st.error_message();
  EXPECT_EQ(resp.items_size(), 0);
  // At the bound it is served.
  req.mutable_items()->RemoveLast();
  grpc::ClientContext ok_ctx;
  ok_ctx.set_deadline(std::chrono::system_clock::now() + 5s);
  const grpc::Status ok = stub_->Whatif(&ok_ctx, req, &resp);
  ASSERT_TRUE(ok.ok()) << ok.error_message();
  EXPECT_EQ(resp.items_size(), 2);
}

TEST_F(AeServiceTest, BadInputIsInvalidArgumentNamingTheField) {
  LoadAndServe();
  struct Case {
    std::function<void(grace::v1::ExplainInput*)> edit;
    std::string field;
  };
  const std::vector<Case> cases = {
      {[](auto* in) { in->mutable_human_scores(4)->set_score(0); }, "items[2].human_scores[4].score is 0"},
      {[](auto* in) { in->mutable_human_scores(1)->set_score(6); }, "items[2].human_scores[1].score is 6"},
      {[](auto* in) { in->mutable_human_scores(0)->set_score(std::nan("")); }, "items[2].human_scores[0].score"},
      {[](auto* in) { in->mutable_human_scores()->RemoveLast(); }, "items[2].human_scores is missing ACTION_VACUUM"},
      {[](auto* in) { in->mutable_human_scores(2)->set_action(grace::v1::ACTION_CARRY_DRINKS); },
       "ACTION_CARRY_DRINKS is given twice"},
      {[](auto* in) { in->mutable_human_scores(1)->set_action(grace::v1::ACTION_STARTING_CONVERSATION); },
       "fill the same"},
      {[](auto* in) { in->mutable_human_scores(3)->set_action(grace::v1::ACTION_UNSPECIFIED); },
       "items[2].human_scores[3].action is ACTION_UNSPECIFIED"},
      {[](auto* in) { in->mutable_human_scores(3)->set_action(static_cast<grace::v1::Action>(42)); },
       "items[2].human_scores[3].action is 42"},
  };
  for (const Case& c : cases) {
    grace::v1::ExplainRequest req;
    for (int i = 0; i < 3; ++i) AddScores(req.add_items()->mutable_human_scores(), i);
    c.edit(req.mutable_items(2));
    grace::v1::ExplainResponse resp;
    const grpc::Status s = Explain(req, &resp);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.field;
    EXPECT_NE(s.error_message().find(c.field), std::string::npos) << s.error_message();
  }
  // Labels outside [0, 1], duplicate categories and text-only explanations.
  grace::v1::CorrectRequest req;
  AddScores(req.add_items()->mutable_llm_scores(), 1);
  auto* item = req.add_items();
  AddScores(item->mutable_llm_scores(), 2);
  auto* label = item->mutable_explanation()->add_labels();
  label->set_category(grace::v1::EXPLANATION_CATEGORY_SAFETY);
  label->set_value(1.5);
  grace::v1::CorrectResponse resp;
  grpc::Status s = Correct(req, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("items[1].explanation.labels[0].value"), std::string::npos) << s.error_message();
  label->set_value(0.0);
  *item->mutable_explanation()->add_labels() = *label;
  s = Correct(req, &resp);
  EXPECT_NE(s.error_message().find("items[1].explanation.labels[1]"), std::string::npos) << s.error_message();
  item->mutable_explanation()->clear_labels();
  item->mutable_explanation()->set_text("too close to the child");
  s = Correct(req, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("items[1].explanation has free text only"), std::string::npos);
}

TEST_F(AeServiceTest, HotReloadSwapsTheModelWithoutAFailedCall) {
  LoadAndServe();
  std::atomic<bool> stop{false};
  std::atomic<int> calls{0}, failures{0};
  std::set<std::string> ids;
  std::mutex ids_mu;
  std::thread client([&] {
    grace::v1::CorrectRequest req;
    AddScores(req.add_items()->mutable_llm_scores(), 1.0);
    while (!stop) {
      grace::v1::CorrectResponse resp;
      if (!Correct(req, &resp).ok()) ++failures;
      ++calls;
      std::lock_guard<std::mutex> lock(ids_mu);
      ids.insert(resp.model_id());
    }
  });
  while (calls < 20) std::this_thread::sleep_for(1ms);
  testing::WriteTinyAe(path_, "ae-two", 2);
  ASSERT_TRUE(service_->Load().ok());
  const int at_swap = calls;
  while (calls < at_swap + 20) std::this_thread::sleep_for(1ms);
  // A broken file: the reload fails and the old model keeps serving.
  { std::ofstream(path_) << "{not json"; }
  EXPECT_FALSE(service_->Load().ok());
  // A file with a wrong type (it threw out of the reload before).
  { std::ofstream(path_) << "{\"format\": 3}"; }
  EXPECT_FALSE(service_->Load().ok());
  const int at_bad = calls;
  while (calls < at_bad + 20) std::this_thread::sleep_for(1ms);
  stop = true;
  client.join();
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(ids, (std::set<std::string>{"ae-one", "ae-two"}));
  EXPECT_EQ(service_->current()->model->model_id(), "ae-two");

  grpc::ClientContext ctx;
  grace::v1::ModelInfo info;
  ASSERT_TRUE(stub_->GetModelInfo(&ctx, {}, &info).ok());
  EXPECT_EQ(info.service(), "autoencoder");
  EXPECT_EQ(info.model_id(), "ae-two");
  EXPECT_EQ(info.details().at("dataset_kind"), "manners-db");
  const std::string metrics =
      testing::HttpGet("http://127.0.0.1:" + std::to_string(server_->metrics_port()) + "/metrics");
  EXPECT_NE(metrics.find("grace_model_reload_total{result=\"error\",service=\"autoencoder\"} 2"), std::string::npos)
      << metrics;
  EXPECT_NE(metrics.find("grace_model_reload_total{result=\"ok\",service=\"autoencoder\"} 2"), std::string::npos);
  EXPECT_NE(metrics.find("grace_model_info{model=\"ae-two\",service=\"autoencoder\"} 1"), std::string::npos);
}

TEST(AeBinary, BadArtifactExitsWithCode2) {
  const std::string binary = std::string(GRACE_BINARY_DIR) + "/services/autoencoder/grace-autoencoder";
  if (!std::filesystem::exists(binary)) GTEST_SKIP() << binary << " not built";
  const std::string dir = testing::TempDir("grace-autoencoder-bin");
  // The last two threw nlohmann::json::type_error: exit 134 (abort).
  for (const std::string content : {std::string("{\"format\": \"something else\"}"), std::string("{\"format\": 3}"),
                                    std::string("{\"format\": \"grace.autoencoder\", \"version\": 1, "
                                                "\"dataset_kind\": \"manners-db\", \"architecture\": "
                                                "{\"slots\": \"8\"}}")}) {
    { std::ofstream(dir + "/bad.json") << content; }
    const std::string cmd = binary + " --model " + dir +
                            "/bad.json --listen 127.0.0.1:0 --metrics-listen 127.0.0.1:0 " + "--log-level error 2>" +
                            dir + "/err.txt";
    const int rc = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(rc)) << content;
    EXPECT_EQ(WEXITSTATUS(rc), 2) << content;
    std::ifstream err(dir + "/err.txt");
    const std::string text((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find("bad.json"), std::string::npos) << text;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace grace::services::autoencoder
