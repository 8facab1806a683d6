// TLS, mTLS and bearer tokens on real sockets, with certificates made by the
// project's own CA: who gets through, with which status, and rotation of
// certificates and tokens on disk without a restart.
#include "common/rpc/transport_security.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/health_check_service_interface.h>

#include "common/security/certificates.h"
#include "common/security/client_table.h"
#include "grace/v1/gate.grpc.pb.h"
#include "grace/v1/orchestrator.grpc.pb.h"
#include "tests/services/common/loopback.h"

namespace grace::rpc {
namespace {

using namespace std::chrono_literals;
using security::CertificateAuthority;
using security::PermissionSet;
using ::testing::HasSubstr;

void Write(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
  }
  std::filesystem::rename(tmp, path);  // atomic, as a certificate manager does it
}

// Echoes the caller's identity so tests see what the server established.
class WhoAmIGate final : public grace::v1::GateService::Service {
 public:
  grpc::Status Classify(grpc::ServerContext* context, const grace::v1::ClassifyRequest*,
                        grace::v1::ClassifyResponse* response) override {
    const Caller caller = CallerOf(*context);
    auto* r = response->add_results();
    r->set_scene_id(caller.client_id);
    response->set_model_id(caller.permissions.ToString());
    // How many auth properties this call sees: constant from call to call
    // unless something accumulates them on the connection.
    int properties = 0;
    for (auto it = context->auth_context()->begin(); it != context->auth_context()->end(); ++it) ++properties;
    r->set_p_uncertain(properties);
    // The token was consumed by the auth layer: handlers never see it.
    if (context->client_metadata().count("authorization") != 0) return grpc::Status(grpc::StatusCode::INTERNAL, "token seen");
    return grpc::Status::OK;
  }
};

struct Pki {
  std::string dir;
  std::string ca, server_cert, server_key, client_cert, client_key, orchestrator_cert, orchestrator_key;
  std::string foreign_ca, foreign_cert, foreign_key;
  std::string tokens;
};

Pki MakePki() {
  Pki p;
  p.dir = testing::TempDir("grace-tls");
  auto file = [&](const std::string& name) { return p.dir + "/" + name; };
  auto ca = CertificateAuthority::Create("test CA", 2);
  auto foreign = CertificateAuthority::Create("foreign CA", 2);
  auto server = ca->Issue({.common_name = "grace-gate", .dns_names = {"localhost", "grace-gate"},
                           .ip_addresses = {"127.0.0.1"}, .server = true, .days = 2});
  auto client = ca->Issue({.common_name = "robot", .dns_names = {"robot"}, .client = true, .days = 2});
  auto orchestrator = ca->Issue({.common_name = "grace-orchestrator", .dns_names = {"grace-orchestrator"},
                                 .client = true, .days = 2});
  auto stranger = foreign->Issue({.common_name = "robot", .dns_names = {"robot"}, .client = true, .days = 2});
  EXPECT_TRUE(server.ok() && client.ok() && orchestrator.ok() && stranger.ok());
  Write(p.ca = file("ca.crt"), ca->pem().certificate);
  Write(p.server_cert = file("server.crt"), server->certificate);
  Write(p.server_key = file("server.key"), server->private_key);
  Write(p.client_cert = file("client.crt"), client->certificate);
  Write(p.client_key = file("client.key"), client->private_key);
  Write(p.orchestrator_cert = file("orchestrator.crt"), orchestrator->certificate);
  Write(p.orchestrator_key = file("orchestrator.key"), orchestrator->private_key);
  Write(p.foreign_ca = file("foreign-ca.crt"), foreign->pem().certificate);
  Write(p.foreign_cert = file("foreign.crt"), stranger->certificate);
  Write(p.foreign_key = file("foreign.key"), stranger->private_key);
  Write(file("robot.token"), "robot-secret-token\n");
  Write(file("ops.token"), "ops-secret-token");
  Write(file("wrong.token"), "not-a-known-token");
  Write(p.tokens = file("tokens.txt"),
        security::TokenLine("robot", "robot-secret-token", *PermissionSet::Parse("assess")) +
            security::TokenLine("ops", "ops-secret-token", *PermissionSet::Parse("admin")) +
            security::SanLine("orchestrator", "grace-orchestrator", *PermissionSet::Parse("internal")));
  return p;
}

class TlsServer {
 public:
  explicit TlsServer(const ServerSecurityOptions& options) {
    grpc::EnableDefaultHealthCheckService(true);
    auto credentials = MakeServerCredentials(options, nullptr);
    EXPECT_TRUE(credentials.ok()) << credentials.status().ToString();
    grpc::ServerBuilder builder;
    builder.AddListeningPort("127.0.0.1:0", *credentials, &port_);
    builder.RegisterService(&gate_);
    server_ = builder.BuildAndStart();
  }
  ~TlsServer() { server_->Shutdown(std::chrono::system_clock::now() + 1s); }
  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }

 private:
  WhoAmIGate gate_;
  int port_ = 0;
  std::unique_ptr<grpc::Server> server_;
};

struct Answer {
  grpc::StatusCode code;
  std::string message, client_id, permissions;
};

std::shared_ptr<grpc::Channel> Channel(const std::string& address, const ChannelSecurityOptions& o) {
  auto credentials = MakeChannelCredentials(o);
  EXPECT_TRUE(credentials.ok()) << credentials.status().ToString();
  grpc::ChannelArguments args;
  AddChannelSecurityArgs(o, &args);
  // A fresh connection per channel (no subchannel sharing), so each test
  // call does its own handshake.
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(address, *credentials, args);
}

Answer Classify(const std::string& address, const ChannelSecurityOptions& o) {
  auto stub = grace::v1::GateService::NewStub(Channel(address, o));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + 3s);
  grace::v1::ClassifyRequest request;
  grace::v1::ClassifyResponse response;
  const grpc::Status status = stub->Classify(&context, request, &response);
  Answer a{status.error_code(), status.error_message(), "", ""};
  if (status.ok() && response.results_size() == 1) {
    a.client_id = response.results(0).scene_id();
    a.permissions = response.model_id();
  }
  return a;
}

grpc::StatusCode Health(const std::string& address, const ChannelSecurityOptions& o) {
  auto channel = Channel(address, o);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + 3s);
  // An empty HealthCheckRequest is an empty message (one empty slice).
  grpc::Slice empty("");
  grpc::ByteBuffer request(&empty, 1), response;
  grpc::GenericStub stub(channel);
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  grpc::Status status;
  stub.UnaryCall(&context, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                 [&](grpc::Status s) {
                   std::lock_guard<std::mutex> lock(mu);
                   status = s;
                   done = true;
                   cv.notify_one();
                 });
  std::unique_lock<std::mutex> lock(mu);
  cv.wait(lock, [&] { return done; });
  return status.error_code();
}

TEST(TransportSecurity, PlaintextClientOfTlsServerFails) {
  const Pki pki = MakePki();
  TlsServer server({.tls_cert = pki.server_cert, .tls_key = pki.server_key});
  EXPECT_EQ(Classify(server.address(), {}).code, grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(Classify(server.address(), {.tls_ca = pki.ca}).code, grpc::StatusCode::OK);
  // A client that trusts another CA does not accept this server.
  EXPECT_EQ(Classify(server.address(), {.tls_ca = pki.foreign_ca}).code, grpc::StatusCode::UNAVAILABLE);
}

TEST(TransportSecurity, MutualTlsRefusesMissingAndForeignClientCertificates) {
  const Pki pki = MakePki();
  TlsServer server({.tls_cert = pki.server_cert, .tls_key = pki.server_key, .tls_client_ca = pki.ca});
  EXPECT_EQ(Classify(server.address(), {.tls_ca = pki.ca}).code, grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(Classify(server.address(),
                     {.tls_ca = pki.ca, .tls_client_cert = pki.foreign_cert, .tls_client_key = pki.foreign_key})
                .code,
            grpc::StatusCode::UNAVAILABLE);
  const Answer ok =
      Classify(server.address(), {.tls_ca = pki.ca, .tls_client_cert = pki.client_cert, .tls_client_key = pki.client_key});
  EXPECT_EQ(ok.code, grpc::StatusCode::OK) << ok.message;
  EXPECT_EQ(ok.client_id, "robot");  // the certificate's name, without a token table
}

TEST(TransportSecurity, TokensAuthenticateAndPermissionsAuthorize) {
  const Pki pki = MakePki();
  TlsServer server({.tls_cert = pki.server_cert, .tls_key = pki.server_key, .tls_client_ca = pki.ca,
                    .auth_tokens = pki.tokens});
  const ChannelSecurityOptions tls{.tls_ca = pki.ca, .tls_client_cert = pki.client_cert, .tls_client_key = pki.client_key};
  auto with_token = [&](const std::string& name) {
    ChannelSecurityOptions o = tls;
    o.token_file = pki.dir + "/" + name;
    return o;
  };
  // The robot's certificate is not in the table and no token: unauthenticated.
  const Answer none = Classify(server.address(), tls);
  EXPECT_EQ(none.code, grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_THAT(none.message, HasSubstr("no credentials"));
  const Answer wrong = Classify(server.address(), with_token("wrong.token"));
  EXPECT_EQ(wrong.code, grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(wrong.message.find("not-a-known-token"), std::string::npos);
  // A known client without `internal` calling the gate.
  const Answer robot = Classify(server.address(), with_token("robot.token"));
  EXPECT_EQ(robot.code, grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_THAT(robot.message, HasSubstr("client 'robot' may not call /grace.v1.GateService/Classify"));
  EXPECT_THAT(robot.message, HasSubstr("needs permission internal"));
  // The orchestrator's certificate name stands for a token.
  const Answer orchestrator = Classify(
      server.address(), {.tls_ca = pki.ca, .tls_client_cert = pki.orchestrator_cert, .tls_client_key = pki.orchestrator_key});
  EXPECT_EQ(orchestrator.code, grpc::StatusCode::OK) << orchestrator.message;
  EXPECT_EQ(orchestrator.client_id, "orchestrator");
  EXPECT_EQ(orchestrator.permissions, "internal");
  // Health checks stay open to probes without credentials.
  EXPECT_EQ(Health(server.address(), tls), grpc::StatusCode::OK);
  // The robot may Assess: the call gets past authorization to the (absent)
  // handler; Explain it may not.
  auto call_orchestrator = [&](bool explain) {
    auto stub = grace::v1::OrchestratorService::NewStub(Channel(server.address(), with_token("robot.token")));
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + 3s);
    if (explain) {
      grace::v1::ExplainScoresRequest request;
      grace::v1::ExplainScoresResponse response;
      return stub->Explain(&context, request, &response).error_code();
    }
    grace::v1::AssessRequest request;
    grace::v1::AssessResponse response;
    return stub->Assess(&context, request, &response).error_code();
  };
  EXPECT_EQ(call_orchestrator(false), grpc::StatusCode::UNIMPLEMENTED);
  EXPECT_EQ(call_orchestrator(true), grpc::StatusCode::PERMISSION_DENIED);
}

// Every call on one connection sees the same identity and the same number
// of auth properties: what the auth layer adds belongs to the call, not to
// the connection (else lookups slow down call after call, and a second
// client on a shared connection would read the first one's identity).
TEST(TransportSecurity, AuthPropertiesDoNotAccumulateOnAConnection) {
  const Pki pki = MakePki();
  TlsServer server({.tls_cert = pki.server_cert, .tls_key = pki.server_key, .tls_client_ca = pki.ca,
                    .auth_tokens = pki.tokens});
  auto stub = grace::v1::GateService::NewStub(Channel(
      server.address(), {.tls_ca = pki.ca, .tls_client_cert = pki.orchestrator_cert, .tls_client_key = pki.orchestrator_key}));
  std::vector<double> counts;
  for (int i = 0; i < 20; ++i) {
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + 3s);
    grace::v1::ClassifyRequest request;
    grace::v1::ClassifyResponse response;
    ASSERT_TRUE(stub->Classify(&context, request, &response).ok());
    ASSERT_EQ(response.results_size(), 1);
    EXPECT_EQ(response.results(0).scene_id(), "orchestrator");
    counts.push_back(response.results(0).p_uncertain());
  }
  EXPECT_EQ(counts.front(), counts.back()) << "auth properties grew from " << counts.front() << " to " << counts.back();
}

TEST(TransportSecurity, RotatedCertificatesAndTokensApplyWithoutRestart) {
  const Pki pki = MakePki();
  TlsServer server({.tls_cert = pki.server_cert, .tls_key = pki.server_key, .auth_tokens = pki.tokens,
                    .tls_refresh_s = 1});
  ChannelSecurityOptions ops{.tls_ca = pki.ca, .token_file = pki.dir + "/ops.token"};
  ASSERT_EQ(Classify(server.address(), ops).code, grpc::StatusCode::PERMISSION_DENIED);  // admin, not internal

  // New token table: ops gains internal.
  Write(pki.tokens, security::TokenLine("ops", "ops-secret-token", *PermissionSet::Parse("admin,internal")));
  // New server certificate from another CA: clients trusting only it see it.
  auto next_ca = CertificateAuthority::Create("next CA", 2);
  auto next = next_ca->Issue({.common_name = "grace-gate", .ip_addresses = {"127.0.0.1"}, .server = true, .days = 2});
  ASSERT_TRUE(next.ok());
  const std::string next_ca_file = pki.dir + "/next-ca.crt";
  Write(next_ca_file, next_ca->pem().certificate);
  ChannelSecurityOptions next_ops = ops;
  next_ops.tls_ca = next_ca_file;
  EXPECT_EQ(Classify(server.address(), next_ops).code, grpc::StatusCode::UNAVAILABLE);
  Write(pki.server_key, next->private_key);
  Write(pki.server_cert, next->certificate);

  Answer seen{};
  for (int i = 0; i < 50; ++i) {
    std::this_thread::sleep_for(200ms);
    seen = Classify(server.address(), next_ops);
    if (seen.code == grpc::StatusCode::OK) break;
  }
  EXPECT_EQ(seen.code, grpc::StatusCode::OK) << seen.message;
  EXPECT_EQ(seen.permissions, "admin,internal");
  EXPECT_EQ(Classify(server.address(), ops).code, grpc::StatusCode::UNAVAILABLE);  // old CA no longer matches
}

TEST(TransportSecurity, BadConfigurationsFailAtStartNamingTheFlag) {
  const Pki pki = MakePki();
  auto server_error = [](const ServerSecurityOptions& o) { return CheckServerSecurity(o).ToString(); };
  EXPECT_THAT(server_error({.auth_tokens = pki.tokens}), HasSubstr("--auth-tokens needs --tls-cert"));
  EXPECT_THAT(server_error({.tls_cert = pki.server_cert}), HasSubstr("--tls-cert and --tls-key go together"));
  EXPECT_THAT(server_error({.tls_cert = pki.server_cert, .tls_key = pki.client_key}), HasSubstr("does not belong"));
  EXPECT_THAT(server_error({.tls_cert = pki.server_cert, .tls_key = pki.server_key, .tls_client_ca = "/nope"}),
              HasSubstr("--tls-client-ca /nope"));
  EXPECT_TRUE(CheckServerSecurity({.tls_cert = pki.server_cert, .tls_key = pki.server_key}).ok());
  auto channel_error = [](const ChannelSecurityOptions& o) { return CheckChannelSecurity(o).ToString(); };
  EXPECT_THAT(channel_error({.token_file = pki.dir + "/robot.token"}), HasSubstr("--token-file needs --tls-ca"));
  EXPECT_THAT(channel_error({.tls_ca = pki.server_key}), HasSubstr("--tls-ca"));
  EXPECT_TRUE(CheckChannelSecurity({.tls_ca = pki.ca, .token_file = pki.dir + "/robot.token"}).ok());
}

}  // namespace
}  // namespace grace::rpc
