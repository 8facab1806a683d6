// The TSan canary for races inside gRPC's callbacks: a real server
// (rpc::Server, with the services' interceptor and health service) whose
// handler, or whose reactor's OnReadDone, increments one plain int without a
// lock, reached by two concurrent calls. The hand-over annotations are in
// place exactly as in the services (common/rpc/handover_reactor.h), so this
// shows that they order each call after its own hand-overs only, not one
// call after another, and that tsan.supp hides no race under gRPC's callback
// frames. Expected to die with "data race" naming PlantedHandlerRace
// (`canary_handler_race handler`: two unary calls), PlantedReactionRace
// (`reaction`: two streams) or PlantedClientRace (`client`: the completion
// callbacks of two client calls, started and taken over as the
// orchestrator's backend calls are), under the suite's own suppressions
// (check_canary.sh).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "common/rpc/handover_reactor.h"
#include "common/rpc/server.h"
#include "grace/v1/gate.grpc.pb.h"
#include "grace/v1/orchestrator.grpc.pb.h"

namespace {

using namespace std::chrono_literals;

int g_shared = 0;  // project data that the two calls race on
std::atomic<int> g_arrived{0};

// Lets both calls arrive before either writes, so the two writes run on two
// gRPC threads at about the same time. Relaxed on purpose: it must not order
// one call after the other for TSan (a real lock would, and hide the race).
void WaitForTheOtherCall() {
  g_arrived.fetch_add(1, std::memory_order_relaxed);
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (g_arrived.load(std::memory_order_relaxed) < 2 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(1ms);
  }
}

[[gnu::noinline]] void PlantedHandlerRace() { ++g_shared; }
[[gnu::noinline]] void PlantedReactionRace() { ++g_shared; }
[[gnu::noinline]] void PlantedClientRace() { ++g_shared; }

enum class Mode { kHandler, kReaction, kClient };
Mode g_mode = Mode::kHandler;  // set before the server starts

class RacyGate final : public grace::v1::GateService::CallbackService {
 public:
  grpc::ServerUnaryReactor* Classify(grpc::CallbackServerContext* context, const grace::v1::ClassifyRequest*,
                                     grace::v1::ClassifyResponse*) override {
    const grace::rpc::HandlerScope handler(this);
    if (g_mode == Mode::kHandler) {
      WaitForTheOtherCall();
      PlantedHandlerRace();
    }
    auto* reactor = context->DefaultReactor();
    reactor->Finish(grpc::Status::OK);
    return reactor;
  }
};

class RacyStream final : public grace::rpc::HandOverBidiReactor<grace::v1::AssessRequest, grace::v1::AssessResponse> {
 public:
  RacyStream() { StartRead(&request_); }
  void OnReadDone(bool ok) override {
    const grace::rpc::tsan::Reaction reaction(this, grace::rpc::tsan::Edge::kRead);
    if (ok) {
      WaitForTheOtherCall();
      PlantedReactionRace();
    }
    Finish(grpc::Status::OK);
  }
  void OnDone() override {
    grace::rpc::tsan::TakeOverAtDone(this);
    delete this;
  }

 private:
  grace::v1::AssessRequest request_;
};

class RacyOrchestrator final : public grace::v1::OrchestratorService::CallbackService {
 public:
  grpc::ServerBidiReactor<grace::v1::AssessRequest, grace::v1::AssessResponse>* AssessStream(
      grpc::CallbackServerContext*) override {
    const grace::rpc::HandlerScope handler(this);
    return grace::rpc::HandOverReactor(new RacyStream());
  }
};

void UnaryCall(grace::v1::GateService::Stub* stub) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + 30s);
  grace::v1::ClassifyRequest request;
  grace::v1::ClassifyResponse response;
  const grpc::Status status = stub->Classify(&context, request, &response);
  std::printf("unary call: %d %s\n", status.error_code(), status.error_message().c_str());
}

// Two calls on the callback API, as services/orchestrator/backend_call.h
// starts them: handed over before the start, taken over in the callback.
void ClientCallbacks(grace::v1::GateService::Stub* stub) {
  struct Call {
    grpc::ClientContext context;
    grace::v1::ClassifyRequest request;
    grace::v1::ClassifyResponse response;
  };
  std::mutex mu;
  std::condition_variable cv;
  int done = 0;
  Call calls[2];
  for (Call& call : calls) {
    call.context.set_deadline(std::chrono::system_clock::now() + 30s);
    grace::rpc::tsan::HandOver(&call, grace::rpc::tsan::Edge::kStart);
    stub->async()->Classify(&call.context, &call.request, &call.response, [&, c = &call](grpc::Status status) {
      grace::rpc::tsan::TakeOver(c, grace::rpc::tsan::Edge::kStart);
      WaitForTheOtherCall();
      PlantedClientRace();
      std::printf("client callback: %d\n", status.error_code());
      std::lock_guard<std::mutex> lock(mu);
      ++done;
      cv.notify_one();
    });
  }
  std::unique_lock<std::mutex> lock(mu);
  cv.wait(lock, [&] { return done == 2; });
}

void StreamCall(grace::v1::OrchestratorService::Stub* stub) {
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + 30s);
  auto stream = stub->AssessStream(&context);
  stream->Write(grace::v1::AssessRequest());
  stream->WritesDone();
  grace::v1::AssessResponse response;
  while (stream->Read(&response)) {
  }
  const grpc::Status status = stream->Finish();
  std::printf("stream call: %d %s\n", status.error_code(), status.error_message().c_str());
}

}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "handler";
  if (mode == "reaction") {
    g_mode = Mode::kReaction;
  } else if (mode == "client") {
    g_mode = Mode::kClient;
  } else if (mode != "handler") {
    std::fprintf(stderr, "usage: %s [handler|reaction|client]\n", argv[0]);
    return 2;
  }
  grace::rpc::ServerOptions options;
  options.listen = "127.0.0.1:0";
  options.metrics_listen = "127.0.0.1:0";
  grace::rpc::Server server("canary", options);
  RacyGate gate;
  RacyOrchestrator orchestrator;
  server.AddService(&gate);
  server.AddService(&orchestrator);
  if (!server.Start().ok()) {
    std::fprintf(stderr, "canary: the server did not start\n");
    return 2;
  }
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(server.grpc_port()),
                                     grpc::InsecureChannelCredentials());
  auto gate_stub = grace::v1::GateService::NewStub(channel);
  auto orchestrator_stub = grace::v1::OrchestratorService::NewStub(channel);
  if (g_mode == Mode::kClient) {
    ClientCallbacks(gate_stub.get());
    std::printf("shared %d\n", g_shared);
    return 0;
  }
  auto call = [&] { g_mode == Mode::kReaction ? StreamCall(orchestrator_stub.get()) : UnaryCall(gate_stub.get()); };
  std::thread a(call);
  std::thread b(call);
  a.join();
  b.join();
  std::printf("shared %d\n", g_shared);
  return 0;
}
