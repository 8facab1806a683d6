// Cached Score calls through the real gRPC service (loopback channel, sim
// backend, warm L1): actions per second, batch sizes 1 and 100 scenes.
// Side by side in one run: the prompt-key memo off (every action's prompt
// built and hashed, the reference) and on, and replies with and without
// top_k (ScoreRequest.omit_top_k, the orchestrator's form).
#include <thread>

#include <benchmark/benchmark.h>
#include <grpcpp/grpcpp.h>

#include "common/api/convert.h"
#include "common/data/twin.h"
#include "common/llm/scorer.h"
#include "services/llm/llm_service.h"

namespace grace::services::llm {
namespace {

struct Stack {
  std::unique_ptr<grace::llm::LlmScorer> scorer;
  std::unique_ptr<LlmService> service;
  std::unique_ptr<grpc::Server> server;
  std::shared_ptr<grpc::Channel> channel;
  std::vector<core::Scene> scenes;
};

Stack* MakeStack(bool memo) {
    auto* st = new Stack();
    grace::llm::ScorerConfig c;
    c.backend.kind = "sim";
    c.l2 = "none";
    c.key_memo_scenes = memo ? -1 : 0;
    st->scorer = grace::llm::LlmScorer::Create(c).value();
    st->service = std::make_unique<LlmService>(st->scorer.get());
    grpc::ServerBuilder b;
    int port = 0;
    b.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
    b.RegisterService(st->service.get());
    st->server = b.BuildAndStart();
    st->channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials());
    for (int i = 0; i < 1000; ++i) st->scenes.push_back(data::GenerateScene(i, "s" + std::to_string(i), core::Robot::kUnspecified));
    // Warm L1 with every scene's 8 actions.
    auto r = st->scorer->Score(st->scenes, {});
    if (!r.ok()) std::abort();
    return st;
}

Stack& Shared(bool memo) {
  static Stack* with_memo = MakeStack(true);
  static Stack* without_memo = MakeStack(false);
  return memo ? *with_memo : *without_memo;
}

// Args: scenes per call, memo (0/1), omit_top_k (0/1).
void BM_ScoreCachedGrpc(benchmark::State& state) {
  Stack& st = Shared(state.range(1) != 0);
  auto stub = grace::v1::LlmService::NewStub(st.channel);
  const int batch = static_cast<int>(state.range(0));
  std::vector<grace::v1::ScoreRequest> requests;
  for (int r = 0; r < 10; ++r) {
    grace::v1::ScoreRequest req;
    req.set_omit_top_k(state.range(2) != 0);
    for (int i = 0; i < batch; ++i) api::SceneToProto(st.scenes[(r * batch + i) % st.scenes.size()], req.add_scenes());
    requests.push_back(std::move(req));
  }
  int64_t actions = 0;
  size_t r = state.thread_index();
  for (auto _ : state) {
    grpc::ClientContext ctx;
    grace::v1::ScoreResponse resp;
    auto s = stub->Score(&ctx, requests[r++ % requests.size()], &resp);
    if (!s.ok()) state.SkipWithError(s.error_message().c_str());
    actions += batch * 8;
  }
  state.SetItemsProcessed(actions);
  state.counters["actions_per_s"] = benchmark::Counter(static_cast<double>(actions), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ScoreCachedGrpc)
    ->ArgNames({"scenes", "memo", "omit_top_k"})
    ->Args({1, 0, 0})
    ->Args({1, 1, 1})
    ->Args({100, 0, 0})
    ->Args({100, 1, 0})
    ->Args({100, 1, 1})
    ->Threads(1)
    ->Threads(4)
    ->UseRealTime();

// Arg: memo (0/1).
void BM_ScoreCachedInProcess(benchmark::State& state) {
  Stack& st = Shared(state.range(0) != 0);
  const std::span<const core::Scene> batch(st.scenes.data(), 100);
  for (auto _ : state) {
    auto r = st.scorer->Score(batch, {}, {.top_k = false});
    benchmark::DoNotOptimize(r);
  }
  state.SetItemsProcessed(state.iterations() * 800);
}
BENCHMARK(BM_ScoreCachedInProcess)->ArgName("memo")->Arg(0)->Arg(1)->UseRealTime();

}  // namespace
}  // namespace grace::services::llm

BENCHMARK_MAIN();
