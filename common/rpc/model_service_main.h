// The whole main() of a service that serves one model artifact (gate,
// autoencoder): flags, logging, server start, NOT_SERVING until the model is
// loaded, SIGHUP reload, SIGTERM drain. Exit codes: 1 the ports cannot be
// bound, 2 the artifact cannot be loaded.
#pragma once

#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "common/rpc/metrics.h"
#include "common/rpc/server.h"

namespace grace::rpc {

struct ModelServiceSpec {
  std::string binary;       // "grace-gate": logger name
  std::string service;      // "gate": metrics label
  std::string description;  // --help text
  int default_port;
  int default_metrics_port;
  std::string model_help;   // --model help text
};

// Service must have Service(const std::string& model_path, Metrics*), Status Load(),
// SetLimits(CallLimits), and be a grpc::Service.
template <typename Service>
int RunModelService(int argc, char** argv, const ModelServiceSpec& spec) {
  BlockServerSignals();
  CLI::App app{spec.description};
  ServerOptions options;
  AddServerFlags(app, options, spec.default_port, spec.default_metrics_port);
  std::string model;
  app.add_option("--model", model, spec.model_help)->envname("GRACE_MODEL")->required();
  CLI11_PARSE(app, argc, argv);
  SetupLogging(spec.binary, options.log_level);

  Server server(spec.service, options);
  Service service(model, &server.metrics());
  service.SetLimits(server.call_limits());
  server.AddService(&service);
  if (auto s = server.Start(); !s.ok()) {
    spdlog::critical("{}", s.message());
    return 1;
  }
  if (auto s = service.Load(); !s.ok()) {
    spdlog::critical("cannot serve: {}", s.message());
    return 2;
  }
  server.OnReload([&service] { (void)service.Load(); });
  server.SetServing(true);
  server.Wait();
  return 0;
}

}  // namespace grace::rpc
