// Support for the integration tests: real service processes on ephemeral
// loopback ports (through the same launcher `grace up` uses), a fixture of
// tiny artifacts shared by every test process, and an in-process stand-in
// for grace-llm whose answers can be made slow.
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "common/core/status.h"
#include "grace/v1/llm.grpc.pb.h"
#include "grace/v1/orchestrator.grpc.pb.h"
#include "tools/grace/client/stack.h"

namespace grace::itest {

std::string BinDir();
std::string GraceBinary();
// Names of service binaries ("gate", "llm", "autoencoder", "orchestrator")
// and `grace` that are not built; empty when all are there.
std::string MissingBinaries(const std::vector<std::string>& services);

// Tiny artifacts trained once (under a lock) into
// <build>/tests/integration/fixture and reused by every test process until
// the `grace` binary changes.
struct Fixture {
  std::string dir;
  std::string data;        // the annotation file the models were trained on
  std::string gate_model;  // svm
  std::string gate_model_alt;  // logistic regression: a different model id, for hot reload
  std::string autoencoder_model;
};
StatusOr<Fixture> SharedFixture();

// A fresh directory under the build tree for one test's logs and port files.
std::string TestDir(const std::string& name);

// Starts gate(s), llm(s) (sim backend), ae(s) and the orchestrator.
struct StackSpec {
  int replicas = 1;
  std::vector<std::string> llm_args;           // default: sim backend
  std::vector<std::string> orchestrator_args;  // extra
  std::string log_level = "info";              // every service's --log-level
  std::vector<int> cpus;                       // every service's CPUs (empty: all)
};
StatusOr<std::unique_ptr<client::Stack>> StartStack(const Fixture& f, const std::string& dir, const StackSpec& spec = {});

// A stand-in LlmService in this process: every action of every scene gets
// score 3 after `delay`. Counts calls.
class FakeLlm final : public grace::v1::LlmService::Service {
 public:
  explicit FakeLlm(std::chrono::milliseconds delay);
  ~FakeLlm() override;
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  int calls() const { return calls_; }

  grpc::Status Score(grpc::ServerContext* ctx, const grace::v1::ScoreRequest* req,
                     grace::v1::ScoreResponse* resp) override;
  grpc::Status LabelExplanation(grpc::ServerContext* ctx, const grace::v1::LabelExplanationRequest* req,
                                grace::v1::LabelExplanationResponse* resp) override;
  grpc::Status GetModelInfo(grpc::ServerContext* ctx, const grace::v1::GetModelInfoRequest* req,
                            grace::v1::ModelInfo* resp) override;

 private:
  std::chrono::milliseconds delay_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  std::atomic<int> calls_{0};
};

// Scenes from the fixture's data as requests without explanations.
std::vector<grace::v1::AssessRequest> FixtureScenes(const Fixture& f, size_t max = 0);

std::unique_ptr<grace::v1::OrchestratorService::Stub> OrchestratorStub(const std::string& address);

// /metrics of a process, "" when unreachable.
std::string Metrics(client::ServiceProcess& p);

}  // namespace grace::itest

// Skips the test when a binary or a `grace` command it needs is not built
// yet (saying which); fails when the fixture cannot be trained.
#define GRACE_REQUIRE_STACK(fixture_var)                                                      \
  do {                                                                                        \
    const std::string missing_ = ::grace::itest::MissingBinaries(                             \
        {"gate", "llm", "autoencoder", "orchestrator"});                                      \
    if (!missing_.empty()) GTEST_SKIP() << "not built yet: " << missing_;                     \
  } while (0);                                                                                \
  auto fixture_or_ = ::grace::itest::SharedFixture();                                         \
  if (!fixture_or_.ok() && fixture_or_.status().code() == ::grace::StatusCode::kFailedPrecondition)      \
    GTEST_SKIP() << "not built yet: " << fixture_or_.status().ToString();                    \
  ASSERT_TRUE(fixture_or_.ok()) << fixture_or_.status().ToString();                           \
  const ::grace::itest::Fixture& fixture_var = *fixture_or_
