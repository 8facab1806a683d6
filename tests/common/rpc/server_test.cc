// The bootstrap on real sockets: health goes SERVING when told, every RPC is
// counted on /metrics, model info is exported, drain finishes in-flight calls.
#include "common/rpc/server.h"

#include <atomic>
#include <chrono>
#include <future>
#include <thread>

#include <gtest/gtest.h>

#include <fstream>

#include <grpcpp/generic/generic_stub.h>

#include "common/rpc/channel.h"
#include "common/rpc/health.h"
#include "common/security/client_table.h"
#include "common/security/stack_credentials.h"
#include "grace/v1/gate.grpc.pb.h"
#include "tests/services/common/loopback.h"

namespace grace::rpc {
namespace {

using namespace std::chrono_literals;
using grace::testing::HttpGet;
using grace::testing::LoopbackOptions;

// A gate whose Classify takes `delay` and echoes scene ids; `entered` is
// set once a call is inside the handler.
class SlowGate final : public grace::v1::GateService::Service {
 public:
  explicit SlowGate(std::chrono::milliseconds delay) : delay_(delay) {}
  grpc::Status Classify(grpc::ServerContext*, const grace::v1::ClassifyRequest* req,
                        grace::v1::ClassifyResponse* resp) override {
    entered.store(true);
    std::this_thread::sleep_for(delay_);
    if (req->scenes_size() == 0) return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "scenes is empty");
    for (const auto& s : req->scenes()) resp->add_results()->set_scene_id(s.scene_id());
    return grpc::Status::OK;
  }

  std::atomic<bool> entered{false};

 private:
  std::chrono::milliseconds delay_;
};

TEST(Server, HealthFollowsSetServingAndMetricsCountCalls) {
  SlowGate gate(0ms);
  Server server("gate", LoopbackOptions());
  server.AddService(&gate);
  ASSERT_TRUE(server.Start().ok());
  ASSERT_GT(server.grpc_port(), 0);
  ASSERT_GT(server.metrics_port(), 0);
  const std::string target = "127.0.0.1:" + std::to_string(server.grpc_port());
  auto channel = grpc::CreateChannel(target, grpc::InsecureChannelCredentials());
  EXPECT_EQ(CheckHealth(channel, "", 2s).value(), HealthState::kNotServing);
  server.SetServing(true);
  EXPECT_EQ(CheckHealth(channel, "", 2s).value(), HealthState::kServing);
  server.metrics().SetModelInfo("svm-abc123");

  auto stub = grace::v1::GateService::NewStub(channel);
  grace::v1::ClassifyRequest req;
  req.add_scenes()->set_scene_id("s1");
  grace::v1::ClassifyResponse resp;
  grpc::ClientContext ok_ctx;
  ASSERT_TRUE(stub->Classify(&ok_ctx, req, &resp).ok());
  grpc::ClientContext bad_ctx;
  grace::v1::ClassifyRequest empty;
  EXPECT_EQ(stub->Classify(&bad_ctx, empty, &resp).error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  const std::string metrics = HttpGet("http://127.0.0.1:" + std::to_string(server.metrics_port()) + "/metrics");
  EXPECT_NE(metrics.find(R"(grace_rpc_requests_total{code="OK",method="Classify",service="gate"} 1)"),
            std::string::npos)
      << metrics;
  EXPECT_NE(metrics.find(R"(grace_rpc_requests_total{code="INVALID_ARGUMENT",method="Classify",service="gate"} 1)"),
            std::string::npos);
  EXPECT_NE(metrics.find(R"(grace_model_info{model="svm-abc123",service="gate"} 1)"), std::string::npos);
  EXPECT_NE(metrics.find("grace_rpc_duration_seconds_bucket"), std::string::npos);

  server.metrics().SetModelInfo("svm-def456");
  const std::string after = HttpGet("http://127.0.0.1:" + std::to_string(server.metrics_port()) + "/metrics");
  EXPECT_EQ(after.find("svm-abc123"), std::string::npos) << "old model series must go on reload";
  server.RequestShutdown();
  server.Wait();
}

TEST(Server, DrainFinishesInFlightCalls) {
  SlowGate gate(400ms);
  Server server("gate", LoopbackOptions());
  server.AddService(&gate);
  ASSERT_TRUE(server.Start().ok());
  server.SetServing(true);
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(server.grpc_port()),
                                     grpc::InsecureChannelCredentials());
  auto stub = grace::v1::GateService::NewStub(channel);
  auto call = std::async(std::launch::async, [&] {
    grace::v1::ClassifyRequest req;
    req.add_scenes()->set_scene_id("in-flight");
    grace::v1::ClassifyResponse resp;
    grpc::ClientContext ctx;
    return stub->Classify(&ctx, req, &resp).error_code();
  });
  // Shut down only once the call is in the handler: a fixed sleep was too
  // short under ThreadSanitizer on a loaded machine (the call had not
  // arrived, so it got UNAVAILABLE instead of being drained).
  const auto give_up = std::chrono::steady_clock::now() + 30s;
  while (!gate.entered.load() && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(5ms);
  ASSERT_TRUE(gate.entered.load()) << "the call never reached the handler";
  server.RequestShutdown();
  server.Wait();
  EXPECT_EQ(call.get(), grpc::StatusCode::OK);
}

TEST(Server, BusyPortIsAClearError) {
  SlowGate gate(0ms);
  Server first("gate", LoopbackOptions());
  first.AddService(&gate);
  ASSERT_TRUE(first.Start().ok());
  ServerOptions o = LoopbackOptions();
  o.listen = "127.0.0.1:" + std::to_string(first.grpc_port());
  SlowGate gate2(0ms);
  Server second("gate", o);
  second.AddService(&gate2);
  Status st = second.Start();
  EXPECT_EQ(st.code(), StatusCode::kUnavailable);
  EXPECT_NE(st.message().find("--listen"), std::string::npos) << st.message();
}

TEST(Server, FlagsDefaultToLoopbackAndSecurityFlagsExist) {
  CLI::App app;
  ServerOptions o;
  AddServerFlags(app, o, 7101, 9101);
  const char* argv[] = {"grace-gate"};
  app.parse(1, argv);
  EXPECT_EQ(o.listen, "127.0.0.1:7101");
  EXPECT_EQ(o.metrics_listen, "127.0.0.1:9101");
  EXPECT_TRUE(o.security.reflection);
  const char* secure[] = {"grace-gate", "--tls-cert", "c.pem", "--tls-key", "k.pem", "--reflection=false",
                          "--listen", "0.0.0.0:7101"};
  app.parse(8, secure);
  EXPECT_EQ(o.security.tls_cert, "c.pem");
  EXPECT_FALSE(o.security.reflection);
  EXPECT_EQ(o.listen, "0.0.0.0:7101");
}

// One reflection request (list_services) as raw bytes: ServerReflectionRequest
// {list_services = 7: ""}; the answer is UNIMPLEMENTED when reflection is off.
grpc::StatusCode ReflectionCode(const std::string& target) {
  auto channel = grpc::CreateChannel(target, grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + 3s);
  grpc::CompletionQueue cq;
  auto call = stub.PrepareCall(&ctx, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", &cq);
  void* tag;
  bool ok;
  call->StartCall(reinterpret_cast<void*>(1));
  cq.Next(&tag, &ok);
  const std::string request("\x3a\x00", 2);
  grpc::Slice slice(request);
  grpc::ByteBuffer buffer(&slice, 1);
  call->Write(buffer, reinterpret_cast<void*>(2));
  cq.Next(&tag, &ok);
  call->WritesDone(reinterpret_cast<void*>(3));
  cq.Next(&tag, &ok);
  grpc::ByteBuffer response;
  call->Read(&response, reinterpret_cast<void*>(4));
  cq.Next(&tag, &ok);
  grpc::Status status;
  call->Finish(&status, reinterpret_cast<void*>(5));
  while (cq.Next(&tag, &ok) && tag != reinterpret_cast<void*>(5)) {
  }
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  return status.error_code();
}

TEST(Server, ReflectionCanBeTurnedOff) {
  for (bool reflection : {true, false}) {
    SlowGate gate(0ms);
    ServerOptions o = LoopbackOptions();
    o.security.reflection = reflection;
    Server server("gate", o);
    server.AddService(&gate);
    ASSERT_TRUE(server.Start().ok());
    EXPECT_EQ(ReflectionCode("127.0.0.1:" + std::to_string(server.grpc_port())),
              reflection ? grpc::StatusCode::OK : grpc::StatusCode::UNIMPLEMENTED)
        << "reflection " << reflection;
  }
}

// The bootstrap with the stack's credentials: health stays open without a
// token, other calls need one, and a plaintext client gets nowhere.
TEST(Server, ServesMutualTlsWithTokensAndOpenHealth) {
  const std::string dir = grace::testing::TempDir("grace-server-tls");
  auto paths = security::WriteStackCredentials({.dir = dir, .days = 2, .tokens = true});
  ASSERT_TRUE(paths.ok()) << paths.status().ToString();
  SlowGate gate(0ms);
  ServerOptions o = LoopbackOptions();
  o.security = {.tls_cert = paths->Cert("gate"), .tls_key = paths->Key("gate"), .tls_client_ca = paths->ca,
                .auth_tokens = paths->tokens};
  Server server("gate", o);
  server.AddService(&gate);
  ASSERT_TRUE(server.Start().ok());
  server.SetServing(true);
  const std::string target = "127.0.0.1:" + std::to_string(server.grpc_port());
  const ChannelSecurityOptions client{.tls_ca = paths->ca, .tls_client_cert = paths->client_cert,
                                      .tls_client_key = paths->client_key};
  // Returns as soon as the server answers; 30 s because a TLS handshake
  // under ThreadSanitizer on a loaded 2-core machine took more than 5 s.
  EXPECT_TRUE(WaitUntilServing(target, 30s, client).ok());
  EXPECT_FALSE(WaitUntilServing(target, 500ms).ok()) << "plaintext must not reach a TLS server";

  auto call = [&](const ChannelSecurityOptions& security) {
    auto channel = MakeChannel(target, "grace.v1.GateService", security);
    EXPECT_TRUE(channel.ok());
    auto stub = grace::v1::GateService::NewStub(*channel);
    grace::v1::ClassifyRequest req;
    req.add_scenes()->set_scene_id("s");
    grace::v1::ClassifyResponse resp;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 5s);
    return stub->Classify(&ctx, req, &resp).error_code();
  };
  EXPECT_EQ(call(client), grpc::StatusCode::UNAUTHENTICATED);
  ChannelSecurityOptions robot = client;
  robot.token_file = paths->client_token;
  EXPECT_EQ(call(robot), grpc::StatusCode::PERMISSION_DENIED) << "a client token on a backend";
  ChannelSecurityOptions orchestrator{.tls_ca = paths->ca, .tls_client_cert = paths->Cert("orchestrator"),
                                      .tls_client_key = paths->Key("orchestrator")};
  EXPECT_EQ(call(orchestrator), grpc::StatusCode::OK);

  // A bad security setting fails Start with the flag's name.
  ServerOptions bad = LoopbackOptions();
  bad.security.tls_cert = dir + "/missing.crt";
  bad.security.tls_key = paths->Key("gate");
  Server broken("gate", bad);
  const Status st = broken.Start();
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("--tls-cert"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace grace::rpc
