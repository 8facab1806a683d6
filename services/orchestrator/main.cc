// grace-orchestrator: routes scenes through gate, llm and autoencoder.
#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/rpc/server.h"
#include "services/orchestrator/interaction_flags.h"
#include "services/orchestrator/orchestrator_service.h"

int main(int argc, char** argv) {
  grace::rpc::BlockServerSignals();
  CLI::App app{
      "grace-orchestrator: the robots' API (grace.v1.OrchestratorService). Assess / AssessBatch / AssessStream "
      "route each scene: gate certain -> LLM scores; uncertain with an explanation -> autoencoder correction; "
      "uncertain without -> provisional LLM scores and a request for an explanation. Explain returns explanations "
      "for human scores. Backends are comma-separated host:port lists or dns:/// names, balanced round_robin, "
      "retried on UNAVAILABLE within the deadline. SIGTERM drains in-flight calls."};
  grace::rpc::ServerOptions options;
  grace::rpc::AddServerFlags(app, options, 7100, 9100);
  grace::services::orchestrator::BackendTargets targets;
  grace::services::orchestrator::AssessOptions assess;
  app.add_option("--gate", targets.gate, "grace-gate address(es): host:port[,host:port...] or dns:///name:port")
      ->envname("GRACE_GATE")
      ->capture_default_str();
  app.add_option("--llm", targets.llm, "grace-llm address(es)")->envname("GRACE_LLM")->capture_default_str();
  app.add_option("--autoencoder", targets.autoencoder, "grace-autoencoder address(es)")->envname("GRACE_AUTOENCODER")->capture_default_str();
  // The orchestrator's client side towards the backends.
  grace::rpc::AddChannelSecurityFlags(app, targets.security);
  int backend_timeout_ms = static_cast<int>(assess.backend_timeout.count());
  app.add_option("--backend-timeout-ms", backend_timeout_ms,
                 "Deadline of backend calls when the client sets none (a client deadline always wins)")
      ->envname("GRACE_BACKEND_TIMEOUT_MS")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-batch", assess.max_batch, "Scenes per backend call in AssessBatch")
      ->envname("GRACE_MAX_BATCH")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--batch-parallelism", assess.batch_parallelism,
                 "Chunks of one AssessBatch call sent to the backends at once")
      ->envname("GRACE_BATCH_PARALLELISM")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--stream-window", assess.stream_window,
                 "Requests of one AssessStream assessed at once (reading pauses beyond)")
      ->envname("GRACE_STREAM_WINDOW")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--stream-window-bytes", assess.stream_window_bytes,
                 "Bytes of requests of one AssessStream read and not yet answered (reading pauses beyond)")
      ->envname("GRACE_STREAM_WINDOW_BYTES")
      ->check(CLI::Range(int64_t{1024}, int64_t{1} << 34))
      ->capture_default_str();
  app.add_option("--max-scene-id-bytes", assess.item_limits.max_scene_id_bytes,
                 "Longest scene_id accepted (bytes); longer is INVALID_ARGUMENT before any backend call")
      ->envname("GRACE_MAX_SCENE_ID_BYTES")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  app.add_option("--max-explanation-chars", assess.item_limits.max_explanation_chars,
                 "Longest explanation text accepted (characters); longer is INVALID_ARGUMENT")
      ->envname("GRACE_MAX_EXPLANATION_CHARS")
      ->check(CLI::Range(1, 1 << 20))
      ->capture_default_str();
  app.add_option("--ask-rate", assess.ask_rate,
                 "Share of scenes (0..1) that ask a person: the p_uncertain threshold is the gate artifact's "
                 "out-of-fold quantile reached by that share (unset: the gate's label, the paper's rule)")
      ->envname("GRACE_ASK_RATE")
      ->check(CLI::Range(0.0, 1.0));
  grace::rpc::ClientRateOptions client_rate;
  grace::rpc::AddClientRateFlags(app, client_rate);
  grace::services::orchestrator::InteractionOptions interaction_options;
  grace::services::orchestrator::AddInteractionFlags(app, interaction_options);
  CLI11_PARSE(app, argc, argv);
  assess.backend_timeout = std::chrono::milliseconds(backend_timeout_ms);
  assess.max_batch_items = options.limits.max_batch_items;
  grace::rpc::SetupLogging("grace-orchestrator", options.log_level);

  grace::rpc::Server server("orchestrator", options);
  auto backends = grace::services::orchestrator::Backends::Create(targets, server.metrics().registry().get());
  if (!backends.ok()) {
    spdlog::critical("{}", backends.status().message());
    return 2;
  }
  auto interaction = grace::services::orchestrator::Interaction::Create(backends->get(), interaction_options,
                                                                       server.metrics().registry().get());
  if (!interaction.ok()) {
    spdlog::critical("{}", interaction.status().message());
    return 2;
  }
  grace::services::orchestrator::OrchestratorService service(std::move(*backends), assess,
                                                             server.metrics().registry().get(),
                                                             std::move(*interaction));
  service.SetInflightLimiter(&server.inflight());
  grace::rpc::ClientRateLimiter client_rate_limiter(client_rate);
  service.SetClientRateLimiter(&client_rate_limiter);
  server.AddService(&service);
  if (auto s = server.Start(); !s.ok()) {
    spdlog::critical("{}", s.message());
    return 1;
  }
  spdlog::info("backends: --gate {} --llm {} --autoencoder {} (backend timeout {} ms)", targets.gate, targets.llm,
               targets.autoencoder, backend_timeout_ms);
  if (client_rate_limiter.enabled()) {
    spdlog::info("per-client rate: {:g} scenes/s, burst {:g} (--client-rate, --client-burst), {} clients tracked",
                 client_rate.rate, client_rate.effective_burst(), client_rate.max_tracked_clients);
  }
  server.OnReload([] { spdlog::info("SIGHUP: the orchestrator has no model to reload"); });
  // No model of its own: ready once listening. Backend health is each
  // backend's own (a call to a missing one fails with UNAVAILABLE naming it).
  server.SetServing(true);
  server.Wait();
  return 0;
}
