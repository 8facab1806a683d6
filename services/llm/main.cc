// grace-llm: LLM scores and explanation labels (grace.v1.LlmService).
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/llm/scorer.h"
#include "common/rpc/server.h"
#include "services/llm/flags.h"
#include "services/llm/llm_service.h"

int main(int argc, char** argv) {
  grace::rpc::BlockServerSignals();
  CLI::App app{
      "grace-llm: asks an LLM how appropriate each action is (top-5 answer letters -> expected score), cached "
      "in L1 (LRU) and L2 (SQLite file or Redis), and labels free-text explanations. Runs with no flags on the "
      "simulated LLM (SYNTHETIC) and a SQLite cache. Exit code 2: the backend or cache cannot be opened."};
  grace::rpc::ServerOptions options;
  grace::rpc::AddServerFlags(app, options, 7102, 9102);
  grace::llm::ScorerConfig config;
  grace::services::llm::LlmServiceOptions service_options;
  grace::services::llm::AddLlmFlags(app, config, service_options);
  CLI11_PARSE(app, argc, argv);
  grace::rpc::SetupLogging("grace-llm", options.log_level);

  grace::rpc::Server server("llm", options);
  auto scorer = grace::llm::LlmScorer::Create(config, server.metrics().registry());
  if (!scorer.ok()) {
    spdlog::critical("cannot serve: {}", scorer.status().ToString());
    return 2;
  }
  const auto model = (*scorer)->Describe();
  spdlog::info("backend {} model {} template {}{} cache L2 {}", model.backend, model.model_id, model.template_key,
               model.simulated ? " (SIMULATED)" : "", model.details.at("cache_l2"));
  server.metrics().SetModelInfo(model.model_id);
  grace::services::llm::LlmService service(scorer->get(), service_options, server.metrics().registry());
  spdlog::info("worker pool: {} threads (--worker-threads), up to {} calls queued (--max-queued-calls)",
               service.pool().threads(), service_options.max_queued_calls);
  service.SetLimits(server.call_limits());
  server.AddService(&service);
  if (auto s = server.Start(); !s.ok()) {
    spdlog::critical("{}", s.message());
    return 1;
  }
  server.SetServing(true);
  server.Wait();
  return 0;
}
