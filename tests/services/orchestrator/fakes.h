// Test doubles of the gate and llm backends (test-only: the real services
// are tested in their own directories). Scenes whose id starts with "u" are
// uncertain, "reject" scenes are refused with INVALID_ARGUMENT, "xnan" ones
// get p_uncertain NaN and "xlabel" ones a label this build does not know;
// LLM scores are a fixed function of action and scene; calls can be slowed
// down, and the llm's second-stage calls made to fail together.
#pragma once

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "common/api/convert.h"
#include "common/core/schema.h"
#include "common/rpc/handover_reactor.h"
#include "grace/v1/gate.grpc.pb.h"
#include "grace/v1/llm.grpc.pb.h"

namespace grace::testing {

// Sleeps up to ms, returning early when the caller has gone (so servers
// stop quickly after deadline tests).
inline void SlowDown(grpc::ServerContext* context, int ms) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
  while (std::chrono::steady_clock::now() < until && !context->IsCancelled()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

inline double FakeLlmScore(const grace::v1::Scene& scene, int action) {
  return 1.0 + std::fmod(action * 0.37 + scene.features(2) * 0.11 + scene.features(9) * 0.05, 4.0);
}

class FakeGate final : public grace::v1::GateService::Service {
 public:
  std::atomic<int> delay_ms{0};
  std::atomic<int> classify_calls{0};
  std::atomic<int> scenes_seen{0};
  std::string model_id = "fake-gate-1";

  grpc::Status Classify(grpc::ServerContext* context, const grace::v1::ClassifyRequest* req,
                        grace::v1::ClassifyResponse* resp) override {
    ++classify_calls;
    scenes_seen += req->scenes_size();
    if (delay_ms > 0) SlowDown(context, delay_ms);
    for (int i = 0; i < req->scenes_size(); ++i) {
      const std::string& id = req->scenes(i).scene_id();
      if (id.rfind("reject", 0) == 0) {
        return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                            "scenes[" + std::to_string(i) + "].robot is ROBOT_UNSPECIFIED; this gate needs it");
      }
      auto* r = resp->add_results();
      r->set_scene_id(id);
      const bool uncertain = !id.empty() && id[0] == 'u';
      r->set_p_uncertain(uncertain ? 0.9 : 0.1);
      r->set_label(uncertain ? grace::v1::CERTAINTY_UNCERTAIN : grace::v1::CERTAINTY_CERTAIN);
      if (id.rfind("xnan", 0) == 0) r->set_p_uncertain(std::nan(""));
      if (id.rfind("xlabel", 0) == 0) r->set_label(static_cast<grace::v1::Certainty>(7));
    }
    resp->set_model_id(model_id);
    return grpc::Status::OK;
  }
  grpc::Status GetModelInfo(grpc::ServerContext*, const grace::v1::GetModelInfoRequest*,
                            grace::v1::ModelInfo* info) override {
    info->set_service("gate");
    info->set_model_id(model_id);
    return grpc::Status::OK;
  }
};

class FakeLlm final : public grace::v1::LlmService::Service {
 public:
  std::atomic<int> delay_ms{0};
  std::atomic<int> score_calls{0};
  std::atomic<int> label_calls{0};
  // When set, LabelExplanation and a Score for all actions (the second-stage
  // call) both fail with INTERNAL, each waiting (up to 1 s) until the
  // other has arrived, so their answers reach the orchestrator together.
  std::atomic<bool> fail_second_stage{false};

  grpc::Status Score(grpc::ServerContext* context, const grace::v1::ScoreRequest* req,
                     grace::v1::ScoreResponse* resp) override {
    ++score_calls;
    if (delay_ms > 0) SlowDown(context, delay_ms);
    if (fail_second_stage && req->actions_size() == 0) return FailTogether("score");
    for (const auto& scene : req->scenes()) {
      auto* out = resp->add_results();
      out->set_scene_id(scene.scene_id());
      std::vector<int> actions(req->actions().begin(), req->actions().end());
      if (actions.empty()) {
        auto parsed = api::SceneFromProtoUnvalidated(scene, "scene");
        if (parsed.ok()) {
          for (auto a : core::SceneActions(core::KindOf(*parsed), parsed->using_circle())) {
            actions.push_back(static_cast<int>(a));
          }
        }
      }
      for (int a : actions) {
        auto* s = out->add_scores();
        s->set_action(static_cast<grace::v1::Action>(a));
        s->set_expected_score(FakeLlmScore(scene, a));
        auto* top = s->add_top_k();
        top->set_token("C");
        top->set_probability(1.0);
        s->set_cache_tier(grace::v1::CACHE_TIER_L1);
      }
    }
    resp->set_backend("fake");
    resp->set_model_id("fake-llm");
    return grpc::Status::OK;
  }
  grpc::Status LabelExplanation(grpc::ServerContext*, const grace::v1::LabelExplanationRequest* req,
                                grace::v1::LabelExplanationResponse* resp) override {
    ++label_calls;
    if (fail_second_stage) return FailTogether("label");
    if (req->text().find("close") != std::string::npos) {
      auto* l = resp->mutable_explanation()->add_labels();
      l->set_category(grace::v1::EXPLANATION_CATEGORY_ROBOT_PROXIMITY);
      l->set_value(0.0);
      l->set_pole(grace::v1::POLE_NEGATIVE);
      l->set_probability(0.8);
    }
    return grpc::Status::OK;
  }
  grpc::Status GetModelInfo(grpc::ServerContext*, const grace::v1::GetModelInfoRequest*,
                            grace::v1::ModelInfo* info) override {
    info->set_service("llm");
    info->set_model_id("fake-llm");
    return grpc::Status::OK;
  }

 private:
  grpc::Status FailTogether(const std::string& which) {
    const int arrived = ++second_stage_arrivals_;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    const int pair = (arrived + 1) / 2 * 2;  // the arrival count that completes this pair
    while (second_stage_arrivals_ < pair && std::chrono::steady_clock::now() < until) std::this_thread::yield();
    // INTERNAL: not retried by the channel (UNAVAILABLE would be).
    return grpc::Status(grpc::StatusCode::INTERNAL,
                        "fake llm " + which + " call failed on purpose with a message long enough to be heap "
                        "allocated, so that two threads writing it at once corrupt it");
  }
  std::atomic<int> second_stage_arrivals_{0};
};

// A plain gRPC server on a free loopback port.
struct LoopbackServer {
  std::unique_ptr<grpc::Server> server;
  int port = 0;
  grpc::Service* service;
  explicit LoopbackServer(grpc::Service* s) : service(s) {
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    builder.RegisterService(service);
    rpc::HandOverToHandlers(service);  // as rpc::Server::Start does (TSan, handover_reactor.h)
    server = builder.BuildAndStart();
  }
  ~LoopbackServer() {
    server->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(100));
    rpc::TakeOverAfterShutdown(service);  // the handlers have finished (TSan)
  }
  std::string target() const { return "127.0.0.1:" + std::to_string(port); }
};

}  // namespace grace::testing
